"""Walls, MODEL.md §2: the proportional stress servo that drives the top and lateral walls.

.. math::
    v = \\mathrm{sgn}(\\Delta F)\\,\\min(|k_p\\,\\Delta F|/\\Delta t,\\ v_{max}),\\quad
    \\Delta F = F_{wall} - P_{target} A_{wall}

along the wall's outward normal: a wall that carries too much force moves away from the
sample. ``F_wall`` is the compressive force the grains exert on it, ``A_wall`` its current
area (the product of the two other box extents). kp [m/N], dt [s], v_max [m/s].
"""
import math

from .jit import njit


@njit
def servo(w_coord, w_vel, w_force, w_servo, w_target, w_vmax, kp, dt):
    """Set the velocity [m/s] of every servo-driven wall from its last-step force."""
    for w in range(6):
        if not w_servo[w]:
            continue
        axis = w // 2
        out = 1.0 if w % 2 else -1.0
        a0 = w_coord[1] - w_coord[0]
        a1 = w_coord[3] - w_coord[2]
        a2 = w_coord[5] - w_coord[4]
        area = (a1 * a2, a0 * a2, a0 * a1)[axis]
        df = out * w_force[w, axis] - w_target[w] * area
        v = min(abs(kp * df) / dt, w_vmax[w])
        w_vel[w] = out * math.copysign(v, df) if df != 0.0 else 0.0
