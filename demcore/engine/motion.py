"""Motion, MODEL.md §4: Newton-Euler leapfrog as YADE's NewtonIntegrator (YADE_SPEC §4).

Velocities live at half steps. Per grain, with F, T the contact force and torque:

.. math::
    a = F/m + g,\\quad a_k \\leftarrow a_k\\,(1 - \\lambda\\,\\mathrm{sgn}(a_k(v_k + a_k\\Delta t/2)))

    v \\leftarrow v + \\Delta t\\,a,\\quad \\omega \\leftarrow \\omega + \\Delta t\\,T/I
    \\ (\\text{damped alike}),\\quad x \\leftarrow x + \\Delta t\\,v

and the orientation is left-multiplied by the exact rotation of :math:`\\omega\\Delta t`.
Walls move kinematically, ``coord += vel dt``.
"""
import math

import numpy as np
from numba import prange

from demcore.engine.jit import njit
from demcore.engine.rotations import rotate_orientation


@njit
def accumulate(pi, pj, f_pair, t1_pair, t2_pair, f_wall, force, torque, w_force):
    """Add the pair forces and torques onto the grains (fixed order: bitwise reproducible).

    ``force``/``torque`` already hold the wall part; ``w_force`` (6, 3) [N] gets the sum of
    ``f_wall`` over grains.
    """
    for k in range(len(pi)):
        i, j = pi[k], pj[k]
        for c in range(3):
            force[i, c] += f_pair[k, c]
            force[j, c] -= f_pair[k, c]
            torque[i, c] += t1_pair[k, c]
            torque[j, c] += t2_pair[k, c]
    for w in range(6):
        for c in range(3):
            s = 0.0
            for g in range(f_wall.shape[0]):
                s += f_wall[g, w, c]
            w_force[w, c] = s


@njit(inline="always")
def _damp(a, v, damping, dt):
    """Non-viscous local damping of one component (sgn(0) = 0)."""
    t = a * (v + 0.5 * a * dt)
    return a * (1.0 - damping * ((t > 0.0) - (t < 0.0)))


@njit(parallel=True)
def newton(dt, gx, gy, gz, damping, pos, vel, angvel, ori, mass, inertia, force, torque,
           w_coord, w_vel, gravity, damped, rotate):
    """One leapfrog step of every grain and wall; returns the number of grains whose new
    position is not finite (the driver names them). ``gravity``, ``damped``, ``rotate`` (orientation
    tracking, needed by the moment law only) are compile-time constants of the caller.
    """
    bad = 0
    for g in prange(len(mass)):
        for c in range(3):
            a = force[g, c] / mass[g]
            if gravity:
                a += (gx, gy, gz)[c]
            if damped:
                a = _damp(a, vel[g, c], damping, dt)
            vel[g, c] += dt * a
            al = torque[g, c] / inertia[g]
            if damped:
                al = _damp(al, angvel[g, c], damping, dt)
            angvel[g, c] += dt * al
            pos[g, c] += dt * vel[g, c]
        if rotate:
            rotate_orientation(ori[g], angvel[g, 0], angvel[g, 1], angvel[g, 2], dt)
        if not (math.isfinite(pos[g, 0]) and math.isfinite(pos[g, 1])
                and math.isfinite(pos[g, 2])):
            bad += 1
    for w in range(6):
        w_coord[w] += dt * w_vel[w]
    return bad


def pwave_timestep(radius, mass, young) -> float:
    """YADE's ``PWaveTimeStep``: min over grains of R / sqrt(E/rho) [s], rho = m / (4/3 pi R^3)."""
    rho = mass / (4.0 / 3.0 * np.pi * radius**3)
    return float(np.min(radius / np.sqrt(young / rho)))


@njit(cache=True)
def critical_timestep(pi, pj, active, kn, ks, mass, w_active, w_kn, w_ks):
    """Critical leapfrog step [s] of the stiffest contact present, and its pair (i, j).

    A mass-spring oscillator is stable for :math:`\\omega\\Delta t < 2`; per contact
    :math:`\\omega^2 = \\max(k_n, 3.5\\,k_s)/m^*` with :math:`m^* = m_1m_2/(m_1+m_2)` (the
    factor 7/2 couples sliding and rolling of solid spheres, THEORY_ANCHORS §6.3). Walls are
    immobile: m* = m. Returns (inf, -1, -1) with no contact. Grains with several contacts are
    less stable than this bound: it is a necessary condition, not a sufficient one.
    """
    best, bi, bj = np.inf, -1, -1
    for k in range(len(pi)):
        if active[k]:
            i, j = pi[k], pj[k]
            m = mass[i] * mass[j] / (mass[i] + mass[j])
            t = 2.0 * math.sqrt(m / max(kn[k], 3.5 * ks[k]))
            if t < best:
                best, bi, bj = t, i, j
    for g in range(w_active.shape[0]):
        for w in range(6):
            if w_active[g, w]:
                t = 2.0 * math.sqrt(mass[g] / max(w_kn[g, w], 3.5 * w_ks[g, w]))
                if t < best:
                    best, bi, bj = t, g, -1 - w
    return best, bi, bj
