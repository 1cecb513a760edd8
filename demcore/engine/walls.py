"""Walls, MODEL.md §2: the proportional stress servo that drives the top and lateral walls.

.. math::
    v = \\mathrm{sgn}(\\Delta F)\\,\\min(|k_p\\,\\Delta F|/\\Delta t,\\ v_{max}),\\quad
    \\Delta F = F_{wall} - P_{target} A_{wall}

along the wall's outward normal: a wall that carries too much force moves away from the
sample. Where asked (``w_place``), a wall that feels no force is placed on the packing. ``F_wall`` is the compressive force the grains exert on it, ``A_wall`` its current
area (the product of the two other box extents). kp [m/N], dt [s], v_max [m/s].
"""
import math

from demcore.engine.jit import njit


@njit
def servo(w_coord, w_vel, w_force, w_servo, w_target, w_vmax, w_place, kp, dt, pos, radius):
    """Set the velocity [m/s] of every servo-driven wall from its last-step force; a wall
    with ``w_place`` that feels no force is put on the packing instead (its outermost grain's
    centre plus 0.99 of its radius, at rest), as the authors' script does."""
    for w in range(6):
        if not w_servo[w]:
            continue
        axis = w // 2
        out = 1.0 if w % 2 else -1.0
        if w_place[w] and w_force[w, axis] == 0.0:
            edge = -math.inf
            for k in range(len(radius)):
                edge = max(edge, out * pos[k, axis] + 0.99 * radius[k])
            w_coord[w] = out * edge
            w_vel[w] = 0.0
            continue
        a0 = w_coord[1] - w_coord[0]
        a1 = w_coord[3] - w_coord[2]
        a2 = w_coord[5] - w_coord[4]
        area = (a1 * a2, a0 * a2, a0 * a1)[axis]
        df = out * w_force[w, axis] - w_target[w] * area
        v = min(abs(kp * df) / dt, w_vmax[w])
        w_vel[w] = out * math.copysign(v, df) if df != 0.0 else 0.0
