"""Isotropic compression of polydisperse spheres for the jamming checks (THEORY_ANCHORS §5).

A helper of ``validation/test_jamming.py``. Units: R (mean radius), E, rho below; all results
are dimensionless (kappa, phi, Z, <h>/d).

Scene: grains of radii uniform in [0.75, 1.25] R placed by random sequential addition in a
cube at a low packing fraction, six frictionless walls, no gravity, no moments
(alpha_r = alpha_t = 0), local damping. The walls maxX, maxY, maxZ (indices 1, 3, 5) are
stress-servoed to the same target P; minX, minY, minZ are fixed. Linear contacts:
kn = 2 E R1 R2/(R1 + R2), i.e. kn = E R for two grains of the mean radius, so the stiffness
number of THEORY_ANCHORS §5 is kappa = kn/(d P) = E R/(2 R P) = E/(2 P).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from demcore.engine import Material, Simulation
from demcore.state import Grains, Walls
from demcore.trackers import unbalanced_force

R = 1e-3  # mean radius [m]
RHO = 2650.0  # [kg/m^3]
E = 1e8  # [Pa]; kn = E R for two mean grains
R_LO, R_HI = 0.75 * R, 1.25 * R
SERVO_WALLS = (1, 3, 5)
KN = E * R  # contact stiffness of two mean grains [N/m]
T0 = math.sqrt(4.0 / 3.0 * math.pi * R**3 * RHO / KN)  # sqrt(m/kn) of a mean grain [s]


def pressure(kappa: float) -> float:
    """Confining pressure [Pa] of stiffness number kappa = E/(2P)."""
    return E / (2.0 * kappa)


def rsa_positions(radius, edge, rng, max_tries=200_000):
    """Random sequential addition of spheres (largest first) in the cube [0, edge]^3, no
    overlap with each other or the walls."""
    order = np.argsort(-radius)
    pos = np.empty((len(radius), 3))
    placed = 0
    tries = 0
    for k in order:
        r = radius[k]
        while True:
            tries += 1
            if tries > max_tries:
                raise RuntimeError("RSA failed: lower the initial packing fraction")
            x = rng.uniform(r, edge - r, 3)
            if placed == 0:
                break
            d2 = np.sum((pos[order[:placed]] - x) ** 2, axis=1)
            if np.all(d2 > (radius[order[:placed]] + r) ** 2):
                break
        pos[k] = x
        placed += 1
    return pos


@dataclass
class Settings:
    """Integrator and servo settings of the compression.

    dt_factor: dt = dt_factor T0 with T0 = sqrt(m/kn) of a mean grain; the critical step of
    the softest-mass pair (two 0.75 R grains, m* = 0.21 m, kn = 0.75 E R) is 2 sqrt(0.28) T0
    = 1.06 T0. gain: per-step servo gain kp * K, where K = n_wall_contacts * kn is an upper
    bound of the stiffness the wall feels in one step (kp is set from it). vmax_factor: wall
    speed limit in R per T0.
    """

    damping: float = 0.3
    dt_factor: float = 0.3
    gain: float = 0.2
    vmax_factor: float = 2e-3
    phi0: float = 0.30


def make_scene(n: int, seed: int, mu: float = 0.0, settings: Settings | None = None,
               ks_ratio: float = 0.25) -> Simulation:
    """Grains at packing fraction ``settings.phi0`` in a cube, at rest; servo off."""
    s = settings or Settings()
    rng = np.random.default_rng(seed)
    radius = rng.uniform(R_LO, R_HI, n)
    edge = (np.sum(4.0 / 3.0 * np.pi * radius**3) / s.phi0) ** (1.0 / 3.0)
    pos = rsa_positions(radius, edge, rng)
    grains = Grains.from_positions(pos, radius, RHO)
    walls = Walls.box(np.zeros(3), np.full(3, edge), young=E, ks_ratio=ks_ratio, tan_phi=0.0)
    material = Material(young=E, ks_ratio=ks_ratio, alpha_r=0.0, alpha_t=0.0, tan_phi=mu)
    # wall contact stiffness E r <= 1.25 KN; a wall of edge L touches at most ~ (L/2R_LO)^2
    # grains: the one-step stiffness bound
    n_wall = (edge / (2 * R_LO)) ** 2
    kp = s.gain / (n_wall * 1.25 * KN)
    sim = Simulation(grains, walls, material, s.dt_factor * T0, damping=s.damping, kp=kp,
                     skin=0.3 * R)
    for w in SERVO_WALLS:
        sim.walls.servo[w] = True
        sim.walls.vmax[w] = s.vmax_factor * R / T0
    return sim


def set_target(sim: Simulation, p: float):
    for w in SERVO_WALLS:
        sim.walls.target[w] = p


def wall_error(sim: Simulation) -> float:
    """Largest relative deviation of the servoed wall stresses from their targets [-]."""
    w = sim.walls
    return max(abs(w.stress(k) / w.target[k] - 1.0) for k in SERVO_WALLS)


def equilibrate(sim: Simulation, p: float, *, unbalanced=1e-3, stress_tol=0.01,
                chunk=500, max_steps=200_000, min_steps=0):
    """Servo to pressure p [Pa] and run until unbalanced force < ``unbalanced`` and every
    servoed wall stress is within ``stress_tol`` of p. Returns (steps, converged)."""
    set_target(sim, p)
    start = sim.step
    while sim.step - start < max_steps:
        sim.run(chunk)
        if (sim.step - start >= min_steps and unbalanced_force(sim) < unbalanced
                and wall_error(sim) < stress_tol):
            return sim.step - start, True
    return sim.step - start, False


def bulk_mask(sim: Simulation, margin) -> np.ndarray:
    """Grains whose centre is inside the box shrunk by ``margin`` (3,) [m] on every face."""
    w = sim.walls
    lo = w.coord[0::2] + margin
    hi = w.coord[1::2] - margin
    x = sim.grains.pos
    return np.all((x > lo) & (x < hi), axis=1)


def rattlers(sim: Simulation, min_contacts: int) -> np.ndarray:
    """Mask of rattlers: grains left with fewer than ``min_contacts`` contacts (sphere-sphere
    with non-rattlers, plus wall contacts) after iterative removal."""
    g, p, c = sim.grains, sim.pairs, sim.wall_contacts
    on = p.active != 0
    i, j = p.i[on], p.j[on]
    n_wall = np.count_nonzero(c.active, axis=1)
    rat = np.zeros(g.n, bool)
    while True:
        keep = ~rat[i] & ~rat[j]
        cnt = n_wall + np.bincount(i[keep], minlength=g.n) + np.bincount(j[keep], minlength=g.n)
        new = ~rat & (cnt < min_contacts)
        if not new.any():
            return rat
        rat |= new


def solid_fraction(pos, radius, lo, hi, h):
    """Solid fraction of the box [lo, hi] (3,) [m]: the share of the nodes of a grid of
    spacing h [m] (cell centres) that lie inside at least one sphere. Exact for any
    arrangement up to the grid's resolution (overlaps counted once)."""
    n = np.maximum(np.round((hi - lo) / h).astype(int), 1)
    step = (hi - lo) / n
    inside = np.zeros(n, bool)
    axes = [lo[a] + step[a] * (np.arange(n[a]) + 0.5) for a in range(3)]
    for x, r in zip(pos, radius):
        sl, co = [], []
        for a in range(3):
            i0 = max(int(np.floor((x[a] - r - lo[a]) / step[a])), 0)
            i1 = min(int(np.ceil((x[a] + r - lo[a]) / step[a])) + 1, n[a])
            if i1 <= i0:
                break
            sl.append(slice(i0, i1))
            co.append(axes[a][i0:i1] - x[a])
        else:
            d2 = (co[0][:, None, None] ** 2 + co[1][None, :, None] ** 2
                  + co[2][None, None, :] ** 2)
            inside[sl[0], sl[1], sl[2]] |= d2 <= r * r
    return float(inside.mean())


def measure(sim: Simulation, margin, min_contacts: int, grid=0.1 * R) -> dict:
    """Bulk quantities of the current state.

    phi: centre-counting packing fraction of the bulk box (volumes of the grains whose centres
    lie in it over its volume); z: contacts per bulk non-rattler grain with non-rattlers;
    z_all: sphere-sphere contacts per bulk grain, rattlers included; overlap: mean u_n/d over
    the contacts of bulk grains, d = 2R; rattler_fraction: of the bulk grains.
    """
    g, p, w = sim.grains, sim.pairs, sim.walls
    bulk = bulk_mask(sim, margin)
    lo = w.coord[0::2] + margin
    hi = w.coord[1::2] - margin
    vol = 4.0 / 3.0 * np.pi * g.radius**3
    phi = float(vol[bulk].sum() / np.prod(hi - lo))
    phi_grid = solid_fraction(g.pos, g.radius, lo, hi, grid) if grid else float("nan")
    rat = rattlers(sim, min_contacts)
    on = p.active != 0
    i, j = p.i[on], p.j[on]
    keep = ~rat[i] & ~rat[j]
    cnt = np.bincount(i[keep], minlength=g.n) + np.bincount(j[keep], minlength=g.n)
    cnt_all = np.bincount(i, minlength=g.n) + np.bincount(j, minlength=g.n)
    sel = bulk & ~rat
    # contacts with at least one bulk grain, each counted once
    touch = bulk[i] | bulk[j]
    return dict(phi=phi, phi_grid=phi_grid, z=float(cnt[sel].mean()), z_all=float(cnt_all[bulk].mean()),
                overlap=float(p.un[on][touch].mean() / (2 * R)),
                rattler_fraction=float(rat[bulk].mean()), n_bulk=int(bulk.sum()),
                stress=float(np.mean([w.stress(k) for k in SERVO_WALLS])),
                unbalanced=unbalanced_force(sim))
