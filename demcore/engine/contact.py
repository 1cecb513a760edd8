"""Contact law, MODEL.md §3 (type II contact: bond spring in parallel with the grain spring).

The law is YADE's ``Ig2_Sphere_Sphere_ScGeom6D`` + ``Ip2_CohFrictMat_CohFrictMat_CohFrictPhys``
+ ``Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True)`` (YADE_SPEC §1-§3),
evaluated per contact table: geometry, physics at birth, law. Each kernel writes the force and
torques of every contact into its own slot (no races, any thread count gives the same bits);
``motion.accumulate`` sums them onto the grains in a fixed order.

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

from demcore.engine.jit import njit
from demcore.engine.rotations import cross, relative_rotation
from demcore.engine.state import BROKEN_SHEAR, BROKEN_TENSION


@njit(inline="always")
def pair_stiffness(r1, r2, young, ks_ratio, alpha_r, alpha_t):
    """Stiffnesses of a sphere-sphere contact of one material (YADE_SPEC §2.1).

    .. math::
        k_n = 2E\\frac{R_1R_2}{R_1+R_2},\\ k_s = \\nu k_n,\\ k_r = \\alpha_b k_s R_1R_2,\\
        k_{tw} = \\alpha_t k_s R_1R_2

    r1, r2 [m], young E [Pa], ks_ratio nu [-], alpha_r, alpha_t [-] ->
    kn, ks [N/m], kr, ktw [N m/rad].
    """
    kn = 2.0 * young * r1 * r2 / (r1 + r2)
    ks = ks_ratio * kn
    return kn, ks, alpha_r * ks * r1 * r2, alpha_t * ks * r1 * r2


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
def _transport_shear(f, k, ax, ay, az, tx, ty, tz):
    """Carry the stored shear force into the new tangent plane (YADE_SPEC §1.4, first order).

    F <- F - F x a_perp, then F <- F - F x a_tw; no re-projection (as YADE).
    """
    c = cross(f[k, 0], f[k, 1], f[k, 2], ax, ay, az)
    f0, f1, f2 = f[k, 0] - c[0], f[k, 1] - c[1], f[k, 2] - c[2]
    c = cross(f0, f1, f2, tx, ty, tz)
    f[k, 0], f[k, 1], f[k, 2] = f0 - c[0], f1 - c[1], f2 - c[2]


@njit(inline="always")
def _coulomb(fs, k, fn, adhesion, tan_phi):
    """Radial return of the shear force onto max(0, adhesion + F_n tan phi); True if it slid."""
    fmax = max(0.0, adhesion + fn * tan_phi)
    norm = math.sqrt(fs[k, 0] ** 2 + fs[k, 1] ** 2 + fs[k, 2] ** 2)
    if norm <= fmax:
        return False, fmax
    return True, fmax


@njit(parallel=True)
def sphere_sphere_forces(step, dt, young, ks_ratio, alpha_r, alpha_t, tan_phi_new, sigma_n,
                         sigma_s, pos, vel, angvel, ori, radius,
                         pi, pj, active, born, normal, un, fn, fs, kn, ks, kr, ktw, tan_phi,
                         q1_0, q2_0, twist, bending, bond,
                         b_area, b_mode, b_step, f_out, t1_out, t2_out, moments, bonds):
    """Advance every sphere-sphere pair by one step and write its force and torques.

    Pairs not in contact are tested (|d| <= R1 + R2 creates a contact, with stiffnesses from
    the grains' current ``young`` [Pa] and friction ``tan_phi_new``); real contacts are
    updated without distance test, as YADE. ``moments`` and ``bonds`` are compile-time
    constants of the caller. Returns (created, broken in tension, broken in shear, erased).
    """
    n_new = 0
    n_tension = 0
    n_shear = 0
    n_erased = 0
    for k in prange(len(pi)):
        i, j = pi[k], pj[k]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        dist2 = dx * dx + dy * dy + dz * dz
        r1, r2 = radius[i], radius[j]
        rsum = r1 + r2
        f_out[k, 0] = f_out[k, 1] = f_out[k, 2] = 0.0
        t1_out[k, 0] = t1_out[k, 1] = t1_out[k, 2] = 0.0
        t2_out[k, 0] = t2_out[k, 1] = t2_out[k, 2] = 0.0
        new = False
        if active[k] == 0:
            if dist2 > rsum * rsum:
                continue
            new = True
            n_new += 1
            active[k] = 1
            born[k] = step
            kn[k], ks[k], kr[k], ktw[k] = pair_stiffness(r1, r2, young, ks_ratio, alpha_r,
                                                         alpha_t)
            tan_phi[k] = tan_phi_new
            for c in range(4):
                q1_0[k, c] = ori[i, c]
                q2_0[k, c] = ori[j, c]
            fs[k, 0] = fs[k, 1] = fs[k, 2] = 0.0
            bond[k] = -1
        dist = math.sqrt(dist2)
        nx, ny, nz = dx / dist, dy / dist, dz / dist
        u = rsum - dist
        # transport axes from the old normal (zero for a new geometry)
        if new:
            ax = ay = az = tx = ty = tz = 0.0
        else:
            ox, oy, oz = normal[k, 0], normal[k, 1], normal[k, 2]
            ax, ay, az = cross(ox, oy, oz, nx, ny, nz)
            spin = 0.5 * dt * (ox * (angvel[i, 0] + angvel[j, 0])
                               + oy * (angvel[i, 1] + angvel[j, 1])
                               + oz * (angvel[i, 2] + angvel[j, 2]))
            tx, ty, tz = spin * ox, spin * oy, spin * oz
        normal[k, 0], normal[k, 1], normal[k, 2] = nx, ny, nz
        # relative velocity of 2 with respect to 1, YADE's ratcheting-free form
        alpha = rsum / dist
        rw = cross(r2 * angvel[j, 0] + r1 * angvel[i, 0], r2 * angvel[j, 1] + r1 * angvel[i, 1],
                   r2 * angvel[j, 2] + r1 * angvel[i, 2], nx, ny, nz)
        vx = alpha * (vel[j, 0] - vel[i, 0]) - rw[0]
        vy = alpha * (vel[j, 1] - vel[i, 1]) - rw[1]
        vz = alpha * (vel[j, 2] - vel[i, 2]) - rw[2]
        vn = vx * nx + vy * ny + vz * nz
        # law: normal force, tension limit (erases the contact)
        f_n = kn[k] * u
        b = bond[k] if bonds else -1
        if -f_n > (sigma_n * b_area[b] if b >= 0 else 0.0):
            active[k] = 0
            n_erased += 1
            if b >= 0:
                b_mode[b] = BROKEN_TENSION
                b_step[b] = step
                n_tension += 1
                bond[k] = -1
            fn[k] = 0.0
            un[k] = u
            fs[k, 0] = fs[k, 1] = fs[k, 2] = 0.0
            continue
        _transport_shear(fs, k, ax, ay, az, tx, ty, tz)
        fs[k, 0] -= ks[k] * (vx - vn * nx) * dt
        fs[k, 1] -= ks[k] * (vy - vn * ny) * dt
        fs[k, 2] -= ks[k] * (vz - vn * nz) * dt
        slid, fmax = _coulomb(fs, k, f_n, sigma_s * b_area[b] if b >= 0 else 0.0, tan_phi[k])
        if slid:
            if b >= 0:
                b_mode[b] = BROKEN_SHEAR
                b_step[b] = step
                n_shear += 1
                bond[k] = -1
                fmax = max(0.0, f_n * tan_phi[k])
            scale = fmax / math.sqrt(fs[k, 0] ** 2 + fs[k, 1] ** 2 + fs[k, 2] ** 2)
            fs[k, 0] *= scale
            fs[k, 1] *= scale
            fs[k, 2] *= scale
            if f_n < 0.0:
                f_n = 0.0
        fn[k] = f_n
        un[k] = u
        f_out[k, 0] = -f_n * nx - fs[k, 0]
        f_out[k, 1] = -f_n * ny - fs[k, 1]
        f_out[k, 2] = -f_n * nz - fs[k, 2]
        c = cross(nx, ny, nz, fs[k, 0], fs[k, 1], fs[k, 2])
        arm1, arm2 = -(r1 - 0.5 * u), -(r2 - 0.5 * u)
        mx = my = mz = 0.0
        if moments:
            th = relative_rotation(ori[i], ori[j], q1_0[k], q2_0[k])
            tw = th[0] * nx + th[1] * ny + th[2] * nz
            twist[k] = tw
            bending[k, 0] = th[0] - tw * nx
            bending[k, 1] = th[1] - tw * ny
            bending[k, 2] = th[2] - tw * nz
            mx = ktw[k] * tw * nx + kr[k] * bending[k, 0]
            my = ktw[k] * tw * ny + kr[k] * bending[k, 1]
            mz = ktw[k] * tw * nz + kr[k] * bending[k, 2]
        t1_out[k, 0] = arm1 * c[0] - mx
        t1_out[k, 1] = arm1 * c[1] - my
        t1_out[k, 2] = arm1 * c[2] - mz
        t2_out[k, 0] = arm2 * c[0] + mx
        t2_out[k, 1] = arm2 * c[1] + my
        t2_out[k, 2] = arm2 * c[2] + mz
    return n_new, n_tension, n_shear, n_erased


@njit(parallel=True)
def sphere_wall_forces(dt, young, ks_ratio, tan_phi_grain, pos, vel, angvel, radius,
                       w_coord, w_vel, w_young, w_ks_ratio, w_tan_phi,
                       active, sign, un, fn, fs, kn, ks, tan_phi, f_wall, force, torque):
    """Sphere-wall contacts (YADE ``Ig2_Box_Sphere_ScGeom6D``, zero-thickness walls).

    Body 1 is the wall, body 2 the grain; n = sign * e_axis points from the wall plane to the
    grain centre, u_n = R - |x_axis - wall|. The relative velocity uses the contact-point arm
    R - u_n/2 and the wall's velocity; no moments. Writes the force on each wall from each
    grain (f_wall, (N, 6, 3)) and *sets* the grains' force and torque to their wall part.
    """
    for g in prange(len(radius)):
        r = radius[g]
        fx = fy = fz = 0.0
        mx = my = mz = 0.0
        for w in range(6):
            f_wall[g, w, 0] = f_wall[g, w, 1] = f_wall[g, w, 2] = 0.0
            axis = w // 2
            gap = pos[g, axis] - w_coord[w]
            u = r - abs(gap)
            if active[g, w] == 0:
                if u < 0.0:
                    continue
                active[g, w] = 1
                kn[g, w], ks[g, w] = wall_stiffness(r, young, ks_ratio, w_young[w],
                                                    w_ks_ratio[w])
                tan_phi[g, w] = min(tan_phi_grain, w_tan_phi[w])
                fs[g, w, 0] = fs[g, w, 1] = fs[g, w, 2] = 0.0
                old = 0.0
            else:
                old = float(sign[g, w])
            s = 1.0 if gap > 0.0 else -1.0
            sign[g, w] = np.int8(s)
            f_n = kn[g, w] * u
            if f_n < 0.0:
                active[g, w] = 0
                fn[g, w] = 0.0
                un[g, w] = u
                continue
            # twist transport about the old normal (a_perp = n_old x n vanishes for planes)
            e = (1.0 if axis == 0 else 0.0, 1.0 if axis == 1 else 0.0, 1.0 if axis == 2 else 0.0)
            spin = 0.5 * dt * old * angvel[g, axis]
            _transport_shear(fs[g], w, 0.0, 0.0, 0.0, spin * old * e[0], spin * old * e[1],
                             spin * old * e[2])
            arm = r - 0.5 * u
            rw = cross(angvel[g, 0], angvel[g, 1], angvel[g, 2], s * e[0], s * e[1], s * e[2])
            vx = vel[g, 0] - arm * rw[0] - w_vel[w] * e[0]
            vy = vel[g, 1] - arm * rw[1] - w_vel[w] * e[1]
            vz = vel[g, 2] - arm * rw[2] - w_vel[w] * e[2]
            v_ax = vx * e[0] + vy * e[1] + vz * e[2]
            fs[g, w, 0] -= ks[g, w] * (vx - v_ax * e[0]) * dt
            fs[g, w, 1] -= ks[g, w] * (vy - v_ax * e[1]) * dt
            fs[g, w, 2] -= ks[g, w] * (vz - v_ax * e[2]) * dt
            slid, fmax = _coulomb(fs[g], w, f_n, 0.0, tan_phi[g, w])
            if slid:
                scale = fmax / math.sqrt(fs[g, w, 0] ** 2 + fs[g, w, 1] ** 2 + fs[g, w, 2] ** 2)
                fs[g, w, 0] *= scale
                fs[g, w, 1] *= scale
                fs[g, w, 2] *= scale
            fn[g, w] = f_n
            un[g, w] = u
            # force on the wall f = -F_n n - F_s; the grain gets -f
            f0 = -f_n * s * e[0] - fs[g, w, 0]
            f1 = -f_n * s * e[1] - fs[g, w, 1]
            f2 = -f_n * s * e[2] - fs[g, w, 2]
            f_wall[g, w, 0], f_wall[g, w, 1], f_wall[g, w, 2] = f0, f1, f2
            fx -= f0
            fy -= f1
            fz -= f2
            c = cross(s * e[0], s * e[1], s * e[2], fs[g, w, 0], fs[g, w, 1], fs[g, w, 2])
            mx -= arm * c[0]
            my -= arm * c[1]
            mz -= arm * c[2]
        force[g, 0], force[g, 1], force[g, 2] = fx, fy, fz
        torque[g, 0], torque[g, 1], torque[g, 2] = mx, my, mz
