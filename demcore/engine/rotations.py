"""Quaternions and small vector kernels (Hamilton product, w x y z order), as YADE/Eigen.

Used by the moment law (relative rotation of two grains, YADE_SPEC §1.5) and the integrator
(orientation update, YADE_SPEC §4).
"""
import math

from demcore.engine.jit import njit


@njit(inline="always")
def cross(a0, a1, a2, b0, b1, b2):
    """a x b for vectors given by components."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(inline="always")
def row3(a, k):
    """Row k of an (n, 3) array as a tuple (a vector by value: no array view)."""
    return a[k, 0], a[k, 1], a[k, 2]


@njit(inline="always")
def row4(a, k):
    """Row k of an (n, 4) array as a tuple (a quaternion by value: no array view)."""
    return a[k, 0], a[k, 1], a[k, 2], a[k, 3]


@njit(inline="always")
def qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product a b of quaternions (w, x, y, z)."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@njit(inline="always")
def relative_rotation(q1, q2, q1_0, q2_0):
    """Rotation vector Theta [rad] of delta = normalize[(q1 q1_0*)(q2_0 q2*)] (YADE_SPEC §1.5).

    Quaternions are 4-tuples or rows. Axis-angle as Eigen 3.4: angle = 2 atan2(|v|, |w|) in
    [0, pi], axis = sign(w) v/|v| (w = 0 counts as positive); zero when |v| = 0. To first
    order Theta is the rotation of grain 1 minus that of grain 2 since the contact was made.
    """
    a = qmul(q1[0], q1[1], q1[2], q1[3], q1_0[0], -q1_0[1], -q1_0[2], -q1_0[3])
    b = qmul(q2_0[0], q2_0[1], q2_0[2], q2_0[3], q2[0], -q2[1], -q2[2], -q2[3])
    w, x, y, z = qmul(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3])
    qn = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / qn, x / qn, y / qn, z / qn
    vn = math.sqrt(x * x + y * y + z * z)
    if vn == 0.0:
        return 0.0, 0.0, 0.0
    angle = 2.0 * math.atan2(vn, abs(w))
    s = angle / vn if w >= 0.0 else -angle / vn
    return s * x, s * y, s * z


@njit(inline="always")
def rotate_orientation(ori, k, wx, wy, wz, dt):
    """Left-multiply row k of ori (n, 4) by the exact rotation of angle |w| dt about w, then
    normalise it (in place)."""
    q0, q1, q2, q3 = ori[k, 0], ori[k, 1], ori[k, 2], ori[k, 3]
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wn > 0.0:
        half = 0.5 * wn * dt
        s = math.sin(half) / wn
        q0, q1, q2, q3 = qmul(math.cos(half), s * wx, s * wy, s * wz, q0, q1, q2, q3)
    qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    ori[k, 0], ori[k, 1], ori[k, 2], ori[k, 3] = q0 / qn, q1 / qn, q2 / qn, q3 / qn
