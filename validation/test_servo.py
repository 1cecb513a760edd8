"""The servo's two gain laws (``engine.walls.Gain``) on scenes whose response is known exactly.

A wall pressed on grains that cannot move in a few steps (their mass ~1e20 kg: a step moves
them by F dt^2 / m ~ 1e-30 m) feels the force F = K u of its contacts, K the sum of their
normal stiffnesses and u the wall's travel into them. A servo step moves the wall by
kp (P A - F), so the force error e = P A - F shrinks by the factor 1 - kp K per step: the
constant law (kp fixed) at 1 - kp K, the stiffness law (kp = alpha / K) at 1 - alpha,
whatever the grains' stiffness.

The periodic cell's face stiffness K_a = dF_a / dL_a is checked against the FCC lattice of
normal springs (``theory.lattice``, k_s = 0): sigma_zz = C33 eps_zz with C33 = sqrt(2) k_n /
d_0, so K_z = C33 Lx Ly / Lz; the servo's first step gives K back as alpha |dF| / (|v| dt).

Tolerance 1e-9 relative: the forces come from overlaps of 1e-3 R, differences of lengths
~R, so each carries ~1e-16 / 1e-3 = 1e-13 relative round-off; a stiffness summed over one
contact of three, or a gain read the other way, is off by O(1).
"""
import numpy as np
import pytest

from demcore.engine.cell import stress
from demcore.engine.simulation import Simulation
from demcore.engine.state import Cell, Grains, Material, Walls
from theory.lattice import fcc_constants
from validation.scenes import fcc_lattice

R = 2.0**-13  # [m]
E = 1e8  # [Pa]
TOP = 5  # wall maxZ
DT = 1e-8  # [s]


def pressed(law_alpha, kp=0.0, radii=(R, 0.8 * R, 1.2 * R), overlap=1e-3):
    """Grains of the given radii side by side under the top wall, which touches each by
    ``overlap`` of its radius and servos to twice the force of those overlaps."""
    n = len(radii)
    radius = np.array(radii)
    edge = 10 * R * n
    pos = np.array([[(3 * k + 2) * R, edge / 2, 0.0] for k in range(n)])
    top = 0.6 * edge
    pos[:, 2] = top - radius * (1 - overlap)
    grains = Grains.from_positions(pos, radius, 1e32)
    walls = Walls.box((0, 0, 0), (edge, edge, top), young=E)
    sim = Simulation(grains, walls, Material(young=E, ks_ratio=0.25, mu=0.0), DT,
                     kp=kp, servo_alpha=law_alpha, servo_k_floor=1.0)
    kn = 2 * E * E * radius / (E + E)  # the sphere-wall stiffness (contact.wall_stiffness)
    area = edge * edge
    sim.walls.servo[TOP] = True
    sim.walls.target[TOP] = 2 * float(np.sum(kn * overlap * radius)) / area
    sim.walls.vmax[TOP] = 1e6  # [m/s]: never reached here
    return sim, float(kn.sum()), sim.walls.target[TOP] * area


def errors(sim, target_force, steps=8):
    out = []
    for _ in range(steps):
        sim.run(1)
        out.append(target_force - sim.walls.force[TOP, 2])
    return np.array(out)


@pytest.mark.parametrize("alpha", [0.1, 0.5, 1.0])
def test_the_stiffness_law_cancels_the_fraction_alpha_of_the_error_per_step(alpha):
    sim, _, target = pressed(alpha)
    e = errors(sim, target)
    assert np.all(e[:-1] > 0) or alpha == 1.0
    if alpha == 1.0:  # one step cancels the whole error
        assert abs(e[1]) <= 1e-9 * e[0]
    else:
        assert e[1:] / e[:-1] == pytest.approx(np.full(len(e) - 1, 1 - alpha), rel=1e-9)


def test_the_constant_law_shrinks_the_error_by_kp_times_the_stiffness():
    kp = 0.3 / pressed(0.0)[1]
    sim, k_sum, target = pressed(0.0, kp=kp)
    e = errors(sim, target)
    assert e[1:] / e[:-1] == pytest.approx(np.full(len(e) - 1, 1 - kp * k_sum), rel=1e-9)


def test_a_wall_without_contact_closes_in_at_its_speed_limit():
    sim, _, _ = pressed(0.5)
    sim.walls.coord[TOP] += 0.5 * R  # clear of every grain
    sim.walls.vmax[TOP] = 1e-3 * R / DT
    sim.run(1)
    assert sim.walls.vel[TOP] == -sim.walls.vmax[TOP]


def test_the_cell_face_stiffness_is_the_lattice_modulus():
    """An FCC lattice of normal springs (k_s = 0) in a periodic cell, its z face servoed by
    the stiffness law: the first step's gradient gives K_z = alpha |dF| / (|v| dt) =
    C33 Lx Ly / Lz."""
    pos, length = fcc_lattice(3, R)
    grains = Grains.from_positions(pos, np.full(len(pos), R), 2650.0)
    sim = Simulation(grains, Walls.box((0, 0, 0), (length,) * 3, young=E),
                     Material(young=E, ks_ratio=0.0), DT, cell=Cell.box((length,) * 3),
                     servo_alpha=0.5, servo_k_floor=1.0)
    sim.run(1)
    assert sim.pairs.active.sum() == 6 * sim.grains.n
    sim.cell.servo[2] = True
    sim.cell.target[2] = 1e4  # [Pa]
    sim.cell.vmax[2] = 1e6  # [m/s]: not reached
    sim.run(1)
    size = sim.cell.size
    force = sim.cell.virial[2] / size[2]
    assert force == pytest.approx(stress(sim.pairs, sim.grains.radius, sim.cell)[2, 2]
                                  * size[0] * size[1], rel=1e-12)
    df = force - sim.cell.target[2] * size[0] * size[1]
    speed = sim.cell.vel_grad[2] * size[2]
    assert speed < 0  # the face closes in on a sample below its target
    k_face = 0.5 * abs(df) / (abs(speed) * DT)
    c33 = fcc_constants(E * R, 0.0, 2 * R)[0]  # kn = 2E R1R2/(R1+R2), d0 = 2R
    assert k_face == pytest.approx(c33 * size[0] * size[1] / size[2], rel=1e-9)
