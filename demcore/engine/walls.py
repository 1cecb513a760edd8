"""Walls, docs/model.md §2: the proportional stress servo that drives the top and lateral walls
(and, with the same law, the faces of the periodic cell, ``engine.cell.servo``).

.. math::
    v = \\mathrm{sgn}(\\Delta F)\\,\\min(|k_p\\,\\Delta F|/\\Delta t,\\ v_{max}),\\quad
    \\Delta F = F_{wall} - P_{target} A_{wall}

along the wall's outward normal: a wall that carries too much force moves away from the
sample. Where asked (``Walls.place``), a wall that feels no force is placed on the packing.
``F_wall`` is the compressive force the grains exert on it, ``A_wall`` its current area (the
product of the two other box extents). kp [m/N], dt [s], v_max [m/s].

The gain (:class:`Gain`) is a constant kp, or follows the stiffness K [N/m] of what the wall
pushes on (YADE's ``TriaxialStressController``, PFC's servo): :math:`k_p = \\alpha / \\max(K,
K_{floor})`, K the sum of the normal stiffnesses of the wall's contacts, so the wall moves
in one step the fraction alpha of the travel that would cancel dF if the sample were as stiff
as its contacts with the wall (it is softer: the contacts are in series with the packing):
fast through a loose packing, carefully on a stiff one, whatever the target.
"""
import math
from typing import NamedTuple

from demcore.engine.jit import njit


class Gain(NamedTuple):
    """The servo's gain: ``kp`` [m/N] of the constant law, or, with ``alpha`` > 0, the
    stiffness law's factor alpha [-] and the floor ``k_floor`` [N/m] put under the
    stiffness of a face with no contact."""

    kp: float
    alpha: float = 0.0
    k_floor: float = 0.0


@njit(inline="always")
def gain_kp(gain, stiffness):
    """kp [m/N] of a face whose contacts' stiffness is ``stiffness`` K [N/m]: the constant
    law's kp, or alpha / max(K, K_floor)."""
    if gain.alpha > 0.0:
        return gain.alpha / max(stiffness, gain.k_floor)
    return gain.kp


@njit
def servo(w, c, gain, dt, g, near):
    """Set the velocity [m/s] of every servo-driven wall (view w) from its last-step force,
    with the :class:`Gain` ``gain`` (the stiffness law sums the normal stiffness of the
    wall's contacts, view c, among the grain-wall candidates ``near``, entries 6 g + w of
    ``neighbours.wall_candidates``); a wall with ``place`` that feels no force is put on the
    packing instead (its outermost grain's centre plus 0.99 of its radius, at rest), as the
    authors' script does."""
    w_coord, w_vel, w_force, pos, radius = w.coord, w.vel, w.force, g.pos, g.radius
    active, kn = c.active, c.kn
    for wi in range(6):
        if not w.servo[wi]:
            continue
        axis = wi // 2
        out = 1.0 if wi % 2 else -1.0
        if w.place[wi] and w_force[wi, axis] == 0.0:
            edge = -math.inf
            for k in range(len(radius)):
                edge = max(edge, out * pos[k, axis] + 0.99 * radius[k])
            w_coord[wi] = out * edge
            w_vel[wi] = 0.0
            continue
        a0 = w_coord[1] - w_coord[0]
        a1 = w_coord[3] - w_coord[2]
        a2 = w_coord[5] - w_coord[4]
        area = (a1 * a2, a0 * a2, a0 * a1)[axis]
        df = out * w_force[wi, axis] - w.target[wi] * area
        stiffness = 0.0
        if gain.alpha > 0.0:
            for e in range(len(near)):
                k = near[e] // 6
                if near[e] % 6 == wi and active[k, wi]:
                    stiffness += kn[k, wi]
        w_vel[wi] = out * servo_speed(df, gain_kp(gain, stiffness), dt, w.vmax[wi])


@njit(inline="always")
def servo_speed(df, kp, dt, vmax):
    """The servo's law: the speed sgn(dF) min(|kp dF| / dt, v_max) [m/s] along the outward
    normal of a face whose force exceeds its target by dF [N] (kp [m/N], dt [s])."""
    if df == 0.0:
        return 0.0
    return math.copysign(min(abs(kp * df) / dt, vmax), df)
