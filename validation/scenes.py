"""Scenes shared by the validation and unit tests: a few grains in a large box, a bonded pair.

Test modules import these from here, not from one another.
"""
import math

import numpy as np

from demcore.engine.simulation import Simulation
from demcore.engine.state import Material
from demcore.engine.state import Grains, Walls

R = 1e-4  # [m]
RHO = 2650.0  # [kg/m^3]
E = 1e9  # [Pa]
HEAVY = 1e12  # mass factor that makes a grain kinematic (its velocity is imposed)


def scene(pos, radius, *, box=1.0, young=E, mu=0.364, alpha=0.5, dt=None, heavy=()):
    """Grains in a large box (walls far away unless `box` is small)."""
    g = Grains.from_positions(np.array(pos, float), np.array(radius, float), RHO)
    for k in heavy:
        g.mass[k] *= HEAVY
        g.inertia[k] *= HEAVY
    w = Walls.box(np.full(3, -box), np.full(3, box), young=young)
    mat = Material(young=young, mu=mu, alpha_b=alpha, alpha_t=alpha)
    if dt is None:
        dt = 0.6 * R / math.sqrt(young / RHO)
    return Simulation(g, w, mat, dt, skin=0.5 * R)


def bonded_pair(overlap, area, **kw):
    """Two kinematic grains overlapping by `overlap` [m], bonded with surface `area` [m^2]."""
    sim = scene([[0, 0, 0], [2 * R - overlap, 0, 0]], [R, R], heavy=(0, 1), **kw)
    sim.run(1)
    sim.make_bonds(np.flatnonzero(sim.pairs.active), [area])
    return sim


QUICK = dict(grains=200, preset="fast")
"""The small case of the experiment validations: 200 grains, the fast preset."""


def fcc_lattice(ncell, radius, shrink=1e-12):
    """Positions (n, 3) [m] of a face-centred cubic lattice of ncell^3 conventional cells of
    spheres of ``radius`` [m], neighbours at 2 radius (1 - shrink) (a tiny overlap, so that
    every contact exists at the first step), and the lattice's edge [m] (a periodic cell's
    length)."""
    a = 2 * np.sqrt(2) * radius * (1 - shrink)
    basis = np.array([(0, 0, 0), (0.5, 0.5, 0), (0.5, 0, 0.5), (0, 0.5, 0.5)])
    idx = np.array([(i, j, k) for i in range(ncell) for j in range(ncell) for k in range(ncell)],
                   float)
    return ((idx[:, None, :] + basis[None]) * a).reshape(-1, 3) + 0.25 * a, a * ncell
