"""Contact law, MODEL.md §3 (type II contact: bond spring in parallel with the grain spring).

The law is YADE's ``Ig2_Sphere_Sphere_ScGeom6D`` + ``Ip2_CohFrictMat_CohFrictMat_CohFrictPhys``
+ ``Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True)`` (YADE_SPEC §1-§3),
evaluated per contact in the three stages of YADE's (and LAMMPS's) dispatch:

1. geometry (``Ig2``): normal, overlap, the transport of the stored shear force into the new
   tangent plane, the relative velocity (:func:`_transport_axes`, :func:`_transport`,
   :func:`_relative_velocity`);
2. physics at birth (``Ip2``): stiffnesses, friction and the reference orientations of a new
   contact (:func:`_pair_birth`, :func:`_wall_birth`);
3. the law (``Law2``): normal force and tension limit, incremental shear force and Coulomb
   limit, moments (:func:`_shear_increment`, :func:`_radial_return`, :func:`_moments`).

The stages are small functions of scalars inlined into one loop per table
(:func:`pair_contacts`, :func:`grains_walls`), which takes the arrays out of the tables' views
once; the stored shear force is read once and written once. Each contact writes its force
and torques into its own slot (no races, any thread count gives the same bits);
``motion.accumulate`` sums those of the real contacts onto the grains in a fixed order (the
slot of a pair that is not in contact is neither written nor read).

Sphere-sphere, for grains 1 = i, 2 = j (i < j), d = x2 - x1:

.. math::
    n = d/|d|,\\quad u_n = R_1 + R_2 - |d|,\\quad F_n = k_n u_n

    v_{rel} = \\frac{R_1+R_2}{|d|}(v_2 - v_1) - (R_2\\omega_2 + R_1\\omega_1)\\times n,\\quad
    \\Delta u_s = (v_{rel} - (n\\cdot v_{rel})n)\\,\\Delta t

    F_s \\leftarrow \\mathrm{rot}(F_s) - k_s\\,\\Delta u_s,\\quad
    |F_s| \\le \\max(0,\\ \\sigma_s A_b + F_n \\tan\\varphi)

A bond holds tension while :math:`-F_n \\le \\sigma_n A_b`; beyond it the contact is erased
(tensile breakage). Beyond the shear limit a bond breaks (shear) and the contact slides on
with :math:`|F_s| = \\max(0, F_n\\tan\\varphi)`. Bending and twisting moments
:math:`M_b = k_r\\theta_b`, :math:`M_t = k_{tw}\\theta_{tw}` act on every sphere-sphere
contact, bonded or not (YADE ``always_use_moment_law``). The force on grain 1 is
:math:`f = -F_n n - F_s`, on grain 2 :math:`-f`; torques :math:`-(R_i - u_n/2)\\, n\\times F_s`
on both, plus :math:`-M` on 1 and :math:`+M` on 2.
"""
import math

import numpy as np
from numba import prange

from demcore.engine.jit import chunks, njit
from demcore.engine.rotations import (cross, reference_orientation, relative_rotation, row3,
                                      row4)
from demcore.engine.state import BROKEN_SHEAR, BROKEN_TENSION


@njit(inline="always")
def pair_stiffness(r1, r2, young, ks_ratio, alpha_b, alpha_t):
    """Stiffnesses of a sphere-sphere contact of one material (YADE_SPEC §2.1).

    .. math::
        k_n = 2E\\frac{R_1R_2}{R_1+R_2},\\ k_s = \\nu k_n,\\ k_r = \\alpha_b k_s R_1R_2,\\
        k_{tw} = \\alpha_t k_s R_1R_2

    r1, r2 [m], young E [Pa], ks_ratio nu [-], alpha_b, alpha_t [-] ->
    kn, ks [N/m], kr, ktw [N m/rad].
    """
    kn = 2.0 * young * r1 * r2 / (r1 + r2)
    ks = ks_ratio * kn
    return kn, ks, alpha_b * ks * r1 * r2, alpha_t * ks * r1 * r2


@njit(inline="always")
def wall_stiffness(r, young, ks_ratio, young_w, ks_ratio_w):
    """Stiffness of a sphere-wall contact: YADE uses the sphere radius for both bodies.

    Works on scalars (in kernels) and arrays (stiffness updates).

    .. math:: k_n = \\frac{2E_wE_s r}{E_w+E_s},\\quad
        k_s = \\frac{2E_w\\nu_wE_s\\nu_s r}{E_w\\nu_w+E_s\\nu_s}
    """
    kn = 2.0 * young_w * young * r / (young_w + young)
    a, b = young_w * ks_ratio_w, young * ks_ratio
    return kn, 2.0 * a * b * r / (a + b)


@njit(inline="always")
def _transport(f0, f1, f2, ax, ay, az, tx, ty, tz):
    """Carry a shear force into the new tangent plane (YADE_SPEC §1.4, first order):
    F <- F - F x a_perp, then F <- F - F x a_tw; no re-projection (as YADE)."""
    c = cross(f0, f1, f2, ax, ay, az)
    f0, f1, f2 = f0 - c[0], f1 - c[1], f2 - c[2]
    c = cross(f0, f1, f2, tx, ty, tz)
    return f0 - c[0], f1 - c[1], f2 - c[2]


@njit(inline="always")
def _shear_increment(f0, f1, f2, ks, vx, vy, vz, nx, ny, nz, dt):
    """F_s <- F_s - k_s (v - (v.n) n) dt: the tangential part of the relative velocity."""
    vn = vx * nx + vy * ny + vz * nz
    return (f0 - ks * (vx - vn * nx) * dt, f1 - ks * (vy - vn * ny) * dt,
            f2 - ks * (vz - vn * nz) * dt)


@njit(inline="always")
def _radial_return(f0, f1, f2, norm, fmax):
    """The shear force of norm ``norm`` > fmax scaled back onto the Coulomb limit fmax."""
    scale = fmax / norm
    return f0 * scale, f1 * scale, f2 * scale


@njit(inline="always")
def _pair_birth(k, i, j, step, m, g, p):
    """Ip2 of a new sphere-sphere contact: stiffnesses from the grains' current modulus,
    the friction of new contacts, the orientations the rotations are counted from."""
    p.active[k] = 1
    p.born[k] = step
    p.kn[k], p.ks[k], p.kr[k], p.ktw[k] = pair_stiffness(g.radius[i], g.radius[j], m.young,
                                                         m.ks_ratio, m.alpha_b, m.alpha_t)
    p.tan_phi[k] = m.mu
    q = reference_orientation(row4(g.ori, i), row4(g.ori, j))
    for c in range(4):
        p.q_ref[k, c] = q[c]
    p.bond[k] = -1


@njit(inline="always")
def _transport_axes(o0, o1, o2, n0, n1, n2, w1, w2, dt):
    """Axes of the shear force's transport from the old normal o to the new n (YADE_SPEC
    §1.4): a_perp = o x n and a_tw = (dt/2) (o . (w_1 + w_2)) o, w_1, w_2 the grains' spins."""
    ax, ay, az = cross(o0, o1, o2, n0, n1, n2)
    spin = 0.5 * dt * (o0 * (w1[0] + w2[0]) + o1 * (w1[1] + w2[1]) + o2 * (w1[2] + w2[2]))
    return ax, ay, az, spin * o0, spin * o1, spin * o2


@njit(inline="always")
def _relative_velocity(n0, n1, n2, alpha, r1, r2, v1, v2, w1, w2):
    """Velocity of grain 2 relative to grain 1 at the contact, YADE's ratcheting-free form
    alpha (v_2 - v_1) - (R_2 w_2 + R_1 w_1) x n, alpha = (R_1+R_2)/|d| (v, w: 3-tuples
    [m/s], [rad/s])."""
    rw = cross(r2 * w2[0] + r1 * w1[0], r2 * w2[1] + r1 * w1[1], r2 * w2[2] + r1 * w1[2],
               n0, n1, n2)
    return (alpha * (v2[0] - v1[0]) - rw[0], alpha * (v2[1] - v1[1]) - rw[1],
            alpha * (v2[2] - v1[2]) - rw[2])


@njit(inline="always")
def _moments(th, n0, n1, n2, ktw, kr):
    """Twist theta_tw = Theta.n, bending theta_b = Theta - theta_tw n of the relative rotation
    Theta [rad], and the moment M = k_tw theta_tw n + k_r theta_b [N m]."""
    tw = th[0] * n0 + th[1] * n1 + th[2] * n2
    b0, b1, b2 = th[0] - tw * n0, th[1] - tw * n1, th[2] - tw * n2
    return tw, b0, b1, b2, ktw * tw * n0 + kr * b0, ktw * tw * n1 + kr * b1, ktw * tw * n2 + kr * b2


@njit
def pair_contacts(lo, hi, step, dt, m, g, p, b, out, moments, bonds, scatter):
    """One step of sphere-sphere pairs lo..hi-1: geometry, birth, law; writes each real
    contact's force and torques into ``out`` and returns the counts (created, broken in
    tension, broken in shear, erased). With ``scatter`` (one thread, the whole table) it
    adds them onto the grains' force and torque instead, in the table's order: the sums of
    ``motion.accumulate``, bit for bit, without the slots' round trip through memory.

    m: the material (:class:`~demcore.engine.state.Material` view); g, p, b: views of the
    grains, pairs and bonds; out: the scratch slots (``force``, ``torque1``, ``torque2``,
    (M, 3)). A pair not in contact is tested (|d| <= R1 + R2 creates a contact, with
    stiffnesses from the grains' current ``young`` [Pa] and friction ``mu``); a real contact
    is updated without distance test, as YADE. The tables' arrays are taken out of their
    views once, here: a view handed to a helper inside the loop costs numba a reference
    count per array and call (measured: twice the time of the whole step).
    """
    pos, vel, angvel, ori, radius = g.pos, g.vel, g.angvel, g.ori, g.radius
    force, torque = g.force, g.torque
    pi, pj, active, normal, fs, kn, ks = p.i, p.j, p.active, p.normal, p.fs, p.kn, p.ks
    n_new = n_tension = n_shear = n_erased = 0
    for k in range(lo, hi):
        i, j = pi[k], pj[k]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        dist2 = dx * dx + dy * dy + dz * dz
        r1, r2 = radius[i], radius[j]
        rsum = r1 + r2
        new = False
        if active[k] == 0:
            if dist2 > rsum * rsum:
                continue
            new = True
            n_new += 1
            _pair_birth(k, i, j, step, m, g, p)
        # geometry
        dist = math.sqrt(dist2)
        inv_dist = 1.0 / dist
        u = rsum - dist
        n0, n1, n2 = dx * inv_dist, dy * inv_dist, dz * inv_dist
        w1, w2 = row3(angvel, i), row3(angvel, j)
        if new:
            f0 = f1 = f2 = 0.0
        else:
            ax, ay, az, tx, ty, tz = _transport_axes(normal[k, 0], normal[k, 1], normal[k, 2],
                                                     n0, n1, n2, w1, w2, dt)
            f0, f1, f2 = _transport(fs[k, 0], fs[k, 1], fs[k, 2], ax, ay, az, tx, ty, tz)
        normal[k, 0], normal[k, 1], normal[k, 2] = n0, n1, n2
        vx, vy, vz = _relative_velocity(n0, n1, n2, rsum * inv_dist, r1, r2, row3(vel, i),
                                        row3(vel, j), w1, w2)
        # law: normal force, tension limit (erases the contact)
        f_n = kn[k] * u
        bk = p.bond[k] if bonds else -1
        area = b.area[bk] if bk >= 0 else 0.0
        if -f_n > m.sigma_n * area:
            active[k] = 0
            n_erased += 1
            if bk >= 0:
                b.mode[bk] = BROKEN_TENSION
                b.step[bk] = step
                n_tension += 1
                p.bond[k] = -1
            p.fn[k] = 0.0
            p.un[k] = u
            fs[k, 0] = fs[k, 1] = fs[k, 2] = 0.0
            continue
        f0, f1, f2 = _shear_increment(f0, f1, f2, ks[k], vx, vy, vz, n0, n1, n2, dt)
        mu = p.tan_phi[k]
        fmax = max(0.0, m.sigma_s * area + f_n * mu)
        norm = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        if norm > fmax:
            if bk >= 0:  # the bond breaks in shear; the contact slides on unbonded
                b.mode[bk] = BROKEN_SHEAR
                b.step[bk] = step
                n_shear += 1
                p.bond[k] = -1
                fmax = max(0.0, f_n * mu)
            f0, f1, f2 = _radial_return(f0, f1, f2, norm, fmax)
            if f_n < 0.0:
                f_n = 0.0
        fs[k, 0], fs[k, 1], fs[k, 2] = f0, f1, f2
        p.fn[k] = f_n
        p.un[k] = u
        fx, fy, fz = -f_n * n0 - f0, -f_n * n1 - f1, -f_n * n2 - f2
        c = cross(n0, n1, n2, f0, f1, f2)
        arm1, arm2 = -(r1 - 0.5 * u), -(r2 - 0.5 * u)
        mx = my = mz = 0.0
        if moments:
            th = relative_rotation(row4(ori, i), row4(ori, j), row4(p.q_ref, k))
            tw, b0, b1, b2, mx, my, mz = _moments(th, n0, n1, n2, p.ktw[k], p.kr[k])
            p.twist[k] = tw
            p.bending[k, 0], p.bending[k, 1], p.bending[k, 2] = b0, b1, b2
        t1 = arm1 * c[0] - mx, arm1 * c[1] - my, arm1 * c[2] - mz
        t2 = arm2 * c[0] + mx, arm2 * c[1] + my, arm2 * c[2] + mz
        if scatter:
            force[i, 0] += fx
            force[i, 1] += fy
            force[i, 2] += fz
            force[j, 0] -= fx
            force[j, 1] -= fy
            force[j, 2] -= fz
            for a in range(3):
                torque[i, a] += t1[a]
                torque[j, a] += t2[a]
        else:
            out.force[k, 0], out.force[k, 1], out.force[k, 2] = fx, fy, fz
            for a in range(3):
                out.torque1[k, a] = t1[a]
                out.torque2[k, a] = t2[a]
    return n_new, n_tension, n_shear, n_erased


@njit(parallel=True)
def sphere_sphere_forces(step, dt, m, g, p, b, out, moments, bonds):
    """Advance every sphere-sphere pair by one step; ``moments`` and ``bonds`` are
    compile-time constants of the caller. Returns the step's counts (created, broken in
    tension, broken in shear, erased).

    The pairs are cut into :func:`~demcore.engine.jit.chunks` (their number depends on the
    table's length only), each run by :func:`pair_contacts`, a function of its own: numba
    (0.68.1, issues #5872, #7135, #10338) loses writes made through a NamedTuple's arrays in
    a parallel loop body, and one call per chunk costs nothing per contact.
    """
    n = len(p.i)
    nc = chunks(n)
    n_new = n_tension = n_shear = n_erased = 0
    for c in prange(nc):
        new, tension, shear, erased = pair_contacts(c * n // nc, (c + 1) * n // nc, step, dt,
                                                    m, g, p, b, out, moments, bonds, False)
        n_new += new
        n_tension += tension
        n_shear += shear
        n_erased += erased
    return n_new, n_tension, n_shear, n_erased


@njit(inline="always")
def _wall_birth(gi, wi, r, m, w, c):
    """Ip2 of a new sphere-wall contact: the harmonic stiffnesses of wall_stiffness, the
    smaller of the two frictions."""
    c.active[gi, wi] = 1
    c.kn[gi, wi], c.ks[gi, wi] = wall_stiffness(r, m.young, m.ks_ratio, w.young[wi],
                                                w.ks_ratio[wi])
    c.tan_phi[gi, wi] = min(m.mu, w.tan_phi[wi])


@njit
def grains_walls(lo, hi, dt, m, g, w, c, f_wall, scatter):
    """The six wall contacts of each grain lo..hi-1 (YADE ``Ig2_Box_Sphere_ScGeom6D``,
    zero-thickness walls): writes the force on each wall (f_wall[gi], (6, 3) [N]) and *sets*
    the grain's force and torque to their wall part. With ``scatter`` (one thread, every
    grain) it adds the force on each wall onto ``w.force`` instead, in grain order: the sum
    of ``motion.accumulate``, bit for bit (where a grain touches no wall it adds nothing;
    accumulate adds its +0.0, which leaves a sum as it is).

    Body 1 is the wall, body 2 the grain; n = s e, e = e_(wi // 2), s = +-1, points from the
    wall plane to the grain centre, u_n = R - |x_axis - wall|. The stored shear force is
    turned by the twist about the old normal (a_perp = n_old x n vanishes for planes); the
    relative velocity v - (R - u_n/2) w x n - v_wall e uses the contact-point arm and the
    wall's velocity; no moments. m, g, w, c: views of the material, grains, walls and wall
    contacts (their arrays taken out once, as in :func:`pair_contacts`).
    """
    pos, vel, angvel, radius, force, torque = g.pos, g.vel, g.angvel, g.radius, g.force, g.torque
    coord, w_vel, w_force = w.coord, w.vel, w.force
    active, sign, fs, kn = c.active, c.sign, c.fs, c.kn
    for gi in range(lo, hi):
        r = radius[gi]
        fx = fy = fz = 0.0
        mx = my = mz = 0.0
        for wi in range(6):
            if not scatter:
                f_wall[gi, wi, 0] = f_wall[gi, wi, 1] = f_wall[gi, wi, 2] = 0.0
            axis = wi // 2
            gap = pos[gi, axis] - coord[wi]
            u = r - abs(gap)
            new = False
            if active[gi, wi] == 0:
                if u < 0.0:
                    continue
                new = True
                _wall_birth(gi, wi, r, m, w, c)
            s = 1.0 if gap > 0.0 else -1.0
            e0, e1, e2 = (1.0 if axis == 0 else 0.0, 1.0 if axis == 1 else 0.0,
                          1.0 if axis == 2 else 0.0)
            if new:
                f0 = f1 = f2 = 0.0
            else:
                old = float(sign[gi, wi])
                spin = 0.5 * dt * old * angvel[gi, axis]
                f0, f1, f2 = _transport(fs[gi, wi, 0], fs[gi, wi, 1], fs[gi, wi, 2], 0.0, 0.0,
                                        0.0, spin * old * e0, spin * old * e1, spin * old * e2)
            sign[gi, wi] = np.int8(s)
            arm = r - 0.5 * u
            rw = cross(angvel[gi, 0], angvel[gi, 1], angvel[gi, 2], s * e0, s * e1, s * e2)
            vx = vel[gi, 0] - arm * rw[0] - w_vel[wi] * e0
            vy = vel[gi, 1] - arm * rw[1] - w_vel[wi] * e1
            vz = vel[gi, 2] - arm * rw[2] - w_vel[wi] * e2
            f_n = kn[gi, wi] * u
            if f_n < 0.0:
                active[gi, wi] = 0
                c.fn[gi, wi] = 0.0
                c.un[gi, wi] = u
                continue
            f0, f1, f2 = _shear_increment(f0, f1, f2, c.ks[gi, wi], vx, vy, vz, e0, e1, e2, dt)
            fmax = max(0.0, f_n * c.tan_phi[gi, wi])
            norm = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
            if norm > fmax:
                f0, f1, f2 = _radial_return(f0, f1, f2, norm, fmax)
            fs[gi, wi, 0], fs[gi, wi, 1], fs[gi, wi, 2] = f0, f1, f2
            c.fn[gi, wi] = f_n
            c.un[gi, wi] = u
            # force on the wall f = -F_n n - F_s; the grain gets -f
            w0 = -f_n * s * e0 - f0
            w1 = -f_n * s * e1 - f1
            w2 = -f_n * s * e2 - f2
            if scatter:
                w_force[wi, 0] += w0
                w_force[wi, 1] += w1
                w_force[wi, 2] += w2
            else:
                f_wall[gi, wi, 0], f_wall[gi, wi, 1], f_wall[gi, wi, 2] = w0, w1, w2
            fx -= w0
            fy -= w1
            fz -= w2
            t = cross(s * e0, s * e1, s * e2, f0, f1, f2)
            mx -= arm * t[0]
            my -= arm * t[1]
            mz -= arm * t[2]
        force[gi, 0], force[gi, 1], force[gi, 2] = fx, fy, fz
        torque[gi, 0], torque[gi, 1], torque[gi, 2] = mx, my, mz


@njit(parallel=True)
def sphere_wall_forces(dt, m, g, w, c, f_wall):
    """Every grain's wall contacts (:func:`grains_walls`), in chunks as
    :func:`sphere_sphere_forces`."""
    n = len(g.radius)
    nc = chunks(n)
    for k in prange(nc):
        grains_walls(k * n // nc, (k + 1) * n // nc, dt, m, g, w, c, f_wall, False)
