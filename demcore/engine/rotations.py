"""Quaternions and small vector kernels (Hamilton product, w x y z order), as YADE/Eigen.

Used by the moment law (relative rotation of two grains, docs/yade.md §1.5) and the integrator
(orientation update, docs/yade.md §4).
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
def reference_orientation(q1_0, q2_0):
    """q_ref = q1_0* q2_0, the relative orientation of a contact's grains at its creation
    (q1_0, q2_0: their orientations then, 4-tuples, or columns of arrays)."""
    return qmul(q1_0[0], -q1_0[1], -q1_0[2], -q1_0[3], q2_0[0], q2_0[1], q2_0[2], q2_0[3])


@njit(inline="always")
def relative_rotation(q1, q2, q_ref):
    r"""Rotation vector Theta [rad] of delta = (q1 q1_0*)(q2_0 q2*) (docs/yade.md §1.5), evaluated
    as q1 q_ref q2* with q_ref = q1_0* q2_0 (:func:`reference_orientation`, stored at the
    contact's creation): two quaternion products per step instead of YADE's three, the same
    value to round-off.

    Quaternions are 4-tuples or rows. Axis-angle as Eigen 3.4: angle = 2 atan2(|v|, |w|) in
    [0, pi], axis = sign(w) v/|v| (w = 0 counts as positive); zero when |v| = 0. To first
    order Theta is the rotation of grain 1 minus that of grain 2 since the contact was made.

    Theta = 2 atan2(|v|, |w|) sign(w) v/|v| does not change when delta is scaled, so delta is
    not normalised (Eigen normalises it first: the same value, to round-off). For the small
    angles of a contact's life, t = |v|/|w| <= 0.01, atan(t)/t is its series to t^6:

    .. math:: \Theta = \frac{2v}{w}\left(1 - \frac{t^2}{3} + \frac{t^4}{5}
        - \frac{t^6}{7}\right)

    (left out: t^8/9 < 1.2e-17 relative, below round-off), with no square root and no atan2,
    which took most of the moment law's time.
    """
    a = qmul(q1[0], q1[1], q1[2], q1[3], q_ref[0], q_ref[1], q_ref[2], q_ref[3])
    w, x, y, z = qmul(a[0], a[1], a[2], a[3], q2[0], -q2[1], -q2[2], -q2[3])
    v2 = x * x + y * y + z * z
    if v2 <= 1e-4 * (w * w):
        inv_w = 1.0 / w
        t2 = v2 * inv_w * inv_w
        s = 2.0 * inv_w * (1.0 + t2 * (-1.0 / 3.0 + t2 * (0.2 + t2 * (-1.0 / 7.0))))
        return s * x, s * y, s * z
    vn = math.sqrt(v2)
    if vn == 0.0:
        return 0.0, 0.0, 0.0
    angle = 2.0 * math.atan2(vn, abs(w))
    s = angle / vn if w >= 0.0 else -angle / vn
    return s * x, s * y, s * z


@njit(inline="always")
def rotate_orientation(ori, k, wx, wy, wz, dt):
    r"""Left-multiply row k of ori (n, 4) by the exact rotation of angle |w| dt about w, then
    normalise it (in place).

    The rotation is (cos h, sin(h) w/|w|) with h = |w| dt / 2. For h <= 0.01 (every grain of a
    quasi-static run) cos h and sin(h)/|w| are their series in h^2 to h^6, with no square
    root, sine or cosine (the terms left out are below 3e-21 relative):

    .. math:: \cos h = 1 - \frac{h^2}{2} + \frac{h^4}{24} - \frac{h^6}{720},\quad
        \frac{\sin h}{|w|} = \frac{\Delta t}{2}\left(1 - \frac{h^2}{6} + \frac{h^4}{120}
        - \frac{h^6}{5040}\right)
    """
    q0, q1, q2, q3 = ori[k, 0], ori[k, 1], ori[k, 2], ori[k, 3]
    w2 = wx * wx + wy * wy + wz * wz
    h2 = 0.25 * w2 * dt * dt
    if h2 <= 1e-4:
        c = 1.0 + h2 * (-0.5 + h2 * (1.0 / 24.0 + h2 * (-1.0 / 720.0)))
        s = 0.5 * dt * (1.0 + h2 * (-1.0 / 6.0 + h2 * (1.0 / 120.0 + h2 * (-1.0 / 5040.0))))
        q0, q1, q2, q3 = qmul(c, s * wx, s * wy, s * wz, q0, q1, q2, q3)
    else:
        wn = math.sqrt(w2)
        half = 0.5 * wn * dt
        s = math.sin(half) / wn
        q0, q1, q2, q3 = qmul(math.cos(half), s * wx, s * wy, s * wz, q0, q1, q2, q3)
    inv = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    ori[k, 0], ori[k, 1], ori[k, 2], ori[k, 3] = q0 * inv, q1 * inv, q2 * inv, q3 * inv
