# -*- coding: utf-8 -*-
"""debond's procedure in YADE (docs/model.md §5-§6), a reference engine.  Run INSIDE yade:

    yade -n -x -j1 benchmarks/yade_driver.py CASE.json OUTDIR [--trace=1,10,100,1000]
                   [--cell-servo=debond|peritriax]
                   [--probe=active,triaxial [--probe-servo=debond,peritriax]]

``CASE.json`` is a debond case, every parameter resolved (``demcore.yade.cases.case_json``, or
``benchmarks/yade_compare.py``, which writes it and runs this): the same procedure, presets and
seed as ``debond run``. Grains, radii and bond surfaces come from numpy's generator seeded
like debond's (``default_rng(seed)``, drawn in the same order), so a case starts from the same
random positions in both codes; the states then differ by round-off and chaos.

Steps a-h, then the dissolution (global, local or constant stiffness model) with debond's
servo, equilibrium test (unbalanced force and servo error, every check_interval steps,
min_checks in dissolution), dA schedule and servo_scaling (the gain in dissolution follows the
mean contact modulus where asked). The switches of the authors' script
(``demcore.protocol.params``: ``wall_approach``, ``equilibrium_cap``, ``area_sampling``) are
read from the case and act here as in debond.

The boundary is the case's ``boundary``:

- ``walls``: six zero-thickness walls (``aabbWalls``, planes larger than the box), gravity in
  d and after; the top (maxZ) and lateral (maxX) walls servoed;
- ``periodic``: a periodic cell (``O.periodic``, orthorhombic, YADE's default homoDeform 2),
  no walls, no gravity, grains drawn in the whole cell; the cell's z and x faces servoed
  (docs/periodic.md: d, e, g drive Lz, h drives Lx too, the dissolution Lz; Ly never moves).

The servo runs in every step between the interaction loop and Newton (a PyRunner), where
debond's step runs it, on that step's forces. debond's law (``engine.walls.servo_speed``):
the face moves along its outward normal at v = sgn(dF) min(|kp dF|/dt, v_max), dF its force
minus the target stress times its area, v_max = vmax_top or vmax_lateral times r_mean/dt. A
wall takes v as its velocity; a face of the cell takes the velocity gradient v / L_a
(``engine.cell.servo``) from the face force W_a / L_a, W_a = -getStress()_aa V the contacts'
virial of the step (compression positive); ``O.cell.velGrad`` is installed by Newton in the
same step (docs/yade_periodic.md §1), so the grains and, from the next step on, the cell move
with it as in debond. The gain kp (``servo_law``): ``constant``, servo_kp (servo_kp_d in d,
servo_kp E_cem / E_m in the dissolution with servo_scaling ``modulus``); ``stiffness``,
servo_alpha / max(K, E_cem r_mean) with K the face's stiffness of the step: the sum of kn over
a wall's contacts, or the cell's K_a = sum kn n_a^4 l^2 / L_a^2 over the contacts
(``engine.cell.servo``; a Python loop over the contacts every step, most of YADE's time at
500 grains in the servoed phases, which are short: ~30 000 of ~90 000 steps).

``--cell-servo`` (a periodic case only) names the law of the cell's faces:

- ``debond`` (default): the law above, debond's own, so that YADE's run and debond's from
  YADE's sample follow one procedure state for state;
- ``peritriax``: YADE's ``PeriTriaxController`` (docs/yade_periodic.md §6) between the
  interaction loop and the PyRunners, stressMask and goal from the servoed faces (goal -target,
  compression negative; a fixed face strain-controlled at its length), maxStrainRate
  v_max / L_a, ``globUpdate = 1``. Not the default: its law is not debond's (a rate
  (goal - stress) A / (dt stiff), filtered 0.75 r + 0.8 r_prev, and between updates a
  predicted stress), so a comparison with debond from YADE's sample would compare two servos.
  With its default globUpdate = 5 it held sigma_z 4.4 % below its goal for 60 000 steps on a
  500-grain sample (the bang-bang of docs/yade_periodic.md §6: the stress of 4 steps in 5 a
  wrong-scale prediction); with globUpdate = 1 it reached it.

``--probe=PATHS`` (some of active, passive, triaxial) runs, instead of the dissolution, the
strength probes' paths from the state after h (xi = 0, the state ``after_h.npz`` holds), each
from that same state (``O.saveTmp`` / ``O.loadTmp``), with ``demcore.protocol.probes.drive``'s
rules: the strain rate eps' = I / (d sqrt(rho / p)) of the inertial number ``probe_inertial``,
d = 2 r_mean, p the mean of the branch's three stresses (at least tol_pressure P); the driven
faces at eps' (a wall at eps' L0 [m/s], its ``state.vel``; a cell face at the velocity gradient
eps'), the held faces on the servo with a speed limit of at least FOLLOW eps' L0 (the maxY
wall, or the cell's y face, is the third face: the active path drives x and y, the triaxial
holds them at the branch's sigma_x); a record every round(probe_window / (20 eps' dt))
steps, and the peak rule and end of ``drive``. Each path's record goes to
``probe_PATH.json`` (``probe_PATH_SERVO.json`` in the cell): its curves (driven strain,
sigma_x, sigma_y, sigma_z [Pa], eps_v), the peak and the settings
(``validation/data/README.md``). debond's cell takes the gradient set before the first step
in that step's motion of the cell; YADE defers the setter to Newton, so the driver installs
it as ``velGrad`` itself (``O.cell.updateAttrs``) and the cell moves with it in the first
prologue, as debond's. ``--probe-servo`` (the cell only; default ``--cell-servo``'s) names
the held faces' law: ``debond`` (its servo, the same-sample reference), ``peritriax``
(``PeriTriaxController`` put in after the interaction loop: the held axes stress-controlled
at -sigma_branch, the driven ones strain-controlled at a log-strain goal 1 beyond where they
stand, so that their rate sits at maxStrainRate = eps'; the held axes' maxStrainRate their
speed limit over their length, renewed with the time step; globUpdate 1, prevGrow the
gradient at the branch); both, comma-separated, one after the other.

In the cell, the lateral face stops at the end of h by the velocity-gradient setter, which
YADE defers to Newton: the cell of the next step would still move by the last gradient. The
driver therefore runs one step more with x fixed (the top servo on) before it writes the
state after h, so that the state holds velGrad_xx = Newton's prevVelGrad_xx = 0 and YADE's
next step keeps Lx, as debond's reading of the state does (``demcore.yade.cases``).

Writes in OUTDIR (plain files; ``debond import-yade OUTDIR`` makes the netCDF):

- ``after_h.npz``: the state after h in the fixtures' format (``validation/data/README.md``;
  the cell's ``cell_hSize``, ``cell_velGrad``, ``newton_prevVelGrad`` and per contact
  ``c_cellDist`` in a periodic case, ``meta['periodic']``: ``benchmarks/yade_export.py``'s
  ``scene_arrays``) with ``meta`` holding the case (``params``), ``n_bond_f``, ``a_ref`` and
  the record of the preparation; ``debond run --from-yade OUTDIR/after_h.npz`` (with
  ``--set boundary=periodic`` for a cell) dissolves it in debond;
- ``snap_NNNN.npz``: the state at each snapshot of the dissolution (0: after h), same format;
- ``snapshots.jsonl``: per snapshot the counts only YADE's loop knows (bonds dissolved and
  broken by loading, dissolved surface, wall time) and YADE's own stresses of the last step
  (``sigma_x``, ``sigma_z`` [Pa], compression positive, and ``k0``: the walls' forces over
  their areas, or the cell's getStress);
- ``done``: written last, once every bond is gone;
- with ``--probe``: ``after_h.npz`` and the paths' ``probe_*.json`` only.
"""
import json
import math
import os
import sys
import time

import numpy as np

AS_SCRIPT = __name__ == "__main__"  # before the star import, which sets __name__ to 'yade'
from yade import *  # noqa: E402,F401,F403  (O, utils and the engines; harmless when imported)
from yade.config import version
from yade.minieigenHP import Matrix3, Vector3  # the script's globals have them, an importer's not

sys.path.insert(0, os.path.dirname(os.path.abspath(
    sys.argv[0] if AS_SCRIPT and sys.argv and sys.argv[0].endswith(".py") else __file__)))
from yade_export import scene_arrays  # noqa: E402  (the fixtures' format, walls or cell)

TOP, LATERAL, SIDE = 5, 1, 3  # maxZ, maxX, maxY in aabbWalls order; the cell's faces alike
FACES = (TOP, LATERAL, SIDE)
AXIS = {TOP: 2, LATERAL: 0, SIDE: 1}
FACE = {a: face for face, a in AXIS.items()}  # the face of each axis
FACTOR = {TOP: "vmax_top", LATERAL: "vmax_lateral", SIDE: "vmax_lateral"}
U = 1e-12               # m^2 per um^2
CELL_SERVOS = ("debond", "peritriax")
GLOB_UPDATE = 1         # PeriTriaxController's globUpdate under --cell-servo=peritriax
PROBE_PATHS = ("active", "passive", "triaxial")
# demcore.protocol.probes' constants (YADE's Python lacks numba: not imported; the driver
# writes them with each path's record and validation/test_yade_probes.py checks them)
RECORDS_PER_WINDOW = 20  # records of a path per probe_window of strain
FOLLOW = 4.0             # a held face's speed limit over the driven strain rate times its length


def load_case(path):
    with open(path) as fh:
        return json.load(fh)


def servo_speed(df, kp, dt, vmax):
    """debond's law (engine.walls.servo_speed): sgn(dF) min(|kp dF| / dt, v_max) [m/s]."""
    if df == 0:
        return 0.0
    return math.copysign(min(abs(kp * df) / dt, vmax), df)


def diag(v):
    return Matrix3(v[0], 0, 0, 0, v[1], 0, 0, 0, v[2])


class Driver:
    def __init__(self, case, out, cell_servo="debond"):
        self.c, self.out = case, out
        self.p = case["params"]
        self.periodic = self.p.get("boundary", "walls") == "periodic"
        if cell_servo not in CELL_SERVOS:
            raise ValueError("--cell-servo=%s: one of %s" % (cell_servo, ", ".join(CELL_SERVOS)))
        self.cell_servo = cell_servo
        self.rng = np.random.default_rng(int(self.p["seed"]))
        self.record = {"phases": []}
        if self.periodic:
            self.record["cell_servo"] = cell_servo
        self.n_bond_f, self.a_ref = 0, 0.0
        self.cemented = False
        self.kp = float(self.p["servo_kp"])  # servo_scaling 'modulus': follows E_m in dissolution
        self.servo_on = {face: False for face in FACES}
        self.target = {face: 0.0 for face in FACES}
        self.min_vmax = [0.0, 0.0, 0.0]  # a probe's least speed limit per axis [m/s]
        self.driven_rate = {}  # a probe's driven axes under PeriTriaxController: |rate| [1/s]
        self.sigma = [0.0, 0.0, 0.0]      # the cell's stresses of the last step [Pa], compr. +
        self.vel_grad = [0.0, 0.0, 0.0]   # the cell's velocity gradient the driver set [1/s]
        self.triax = None
        self.t0 = time.perf_counter()

    # --- a, b -------------------------------------------------------------------------------
    def build(self):
        p, c = self.p, self.c
        edge = c["box_edge"]
        lo, hi = p["r_mean"] * (1 - p["r_spread"]), p["r_mean"] * (1 + p["r_spread"])
        radius = self.rng.uniform(lo, hi, p["grains"])
        margin = 0.0 if self.periodic else hi / p["n_ic"]  # as prepare.initial_sample
        pos = self.rng.uniform(margin, edge - margin, (p["grains"], 3))
        e = c["young_cemented"]
        if self.periodic:
            O.periodic = True
            O.cell.setBox(edge, edge, edge)
        else:
            wall_e = e if p["wall_young"] == "none" else p["wall_young"]
            O.materials.append(CohFrictMat(young=wall_e, poisson=p["ks_ratio"], frictionAngle=0,
                                           density=p["density"], isCohesive=False,
                                           momentRotationLaw=False, label="walls"))
        O.materials.append(CohFrictMat(young=e, poisson=p["ks_ratio"],
                                       frictionAngle=math.atan(p["mu_ic"]), density=p["density"],
                                       isCohesive=True, normalCohesion=p["sigma_n"],
                                       shearCohesion=p["sigma_s"], momentRotationLaw=True,
                                       alphaKr=0, alphaKtw=0, label="grains"))
        if not self.periodic:
            O.bodies.append(aabbWalls([Vector3(0, 0, 0), Vector3(edge, edge, edge)],
                                      thickness=0., oversizeFactor=1, material="walls"))
            for w in range(6):  # planes larger than the box: debond's walls are infinite planes
                ext = [1.5 * edge / 2] * 3
                ext[w // 2] = 0
                O.bodies[w].shape.extents = Vector3(*ext)
        self.radius = radius
        for r, x in zip(radius, pos):
            O.bodies.append(sphere(center=tuple(x), radius=r / p["n_ic"], material="grains"))
        self.newton = NewtonIntegrator(gravity=(0, 0, 0), damping=p["damping_ic"])
        walls = not self.periodic
        controller = []
        if self.periodic and self.cell_servo == "peritriax":
            self.triax = PeriTriaxController(stressMask=0, goal=(0, 0, 0), globUpdate=GLOB_UPDATE,
                                             label="triax")
            controller = [self.triax]
        O.engines = [
            ForceResetter(),
            InsertionSortCollider([Bo1_Sphere_Aabb()] + [Bo1_Box_Aabb()] * walls),
            InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D()] + [Ig2_Box_Sphere_ScGeom6D()] * walls,
                            [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()],
                            [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(
                                always_use_moment_law=True)]),
            *controller,
            PyRunner(command="driver.servo()", iterPeriod=1),
            PyRunner(command="driver.update_moduli()", iterPeriod=int(p["stiffness_interval"])),
            self.newton,
        ]
        self.set_dt()

    # --- helpers ----------------------------------------------------------------------------
    def set_dt(self):
        O.dt = self.p["dt_factor"] * PWaveTimeStep()
        if self.triax is not None:
            self.triax_limits()

    def vmax(self, face):
        """The face's speed limit [m/s]: factor r_mean / dt, at least ``min_vmax`` of its axis
        (Oedometer._set_vmax)."""
        return max(self.p[FACTOR[face]] * self.p["r_mean"] / O.dt, self.min_vmax[AXIS[face]])

    def extent(self):
        """The box [m]: between opposite walls, or the cell's lengths (hSize's diagonal)."""
        if self.periodic:
            h = O.cell.hSize
            return h[0, 0], h[1, 1], h[2, 2]
        w = [O.bodies[k].state.pos[k // 2] for k in range(6)]
        return w[1] - w[0], w[3] - w[2], w[5] - w[4]

    def area(self, face):
        dx, dy, dz = self.extent()
        return {LATERAL: dy * dz, SIDE: dx * dz, TOP: dx * dy}[face]

    def stress(self, face):
        """Compressive stress [Pa] on the face of the last step: the wall's force over its
        area, or the cell's -getStress()_aa of the step (boundary.stress)."""
        if self.periodic:
            return self.sigma[AXIS[face]]
        return O.forces.f(face)[face // 2] / self.area(face)

    def gain(self, face, stiffness=None):
        """kp [m/N] (engine.walls.gain_kp): servo_kp, or with servo_law 'stiffness'
        servo_alpha / max(K, E_cem r_mean), K [N/m] the face's ``stiffness`` (a wall's:
        the sum of kn over its contacts, when not given)."""
        p = self.p
        if p.get("servo_law", "constant") != "stiffness":
            return self.kp
        if stiffness is None:
            stiffness = sum(i.phys.kn for i in O.bodies[face].intrs() if i.isReal)
        return p["servo_alpha"] / max(stiffness, self.c["young_cemented"] * p["r_mean"])

    def servo(self):
        """debond's servo, once a step before Newton: the walls' (walls.servo), with the
        script's placement of a wall that feels no force on the packing where the case asks
        for it; or the cell's faces (cell.servo)."""
        if self.periodic:
            return self.cell_servo_step()
        p = self.p
        for wall in FACES:
            if not self.servo_on[wall]:
                continue
            body = O.bodies[wall]
            force = O.forces.f(wall)[wall // 2]
            if force == 0 and p["wall_approach"] == "place":
                axis = wall // 2
                body.state.pos = body.state.pos + Vector3(*[
                    (max(b.state.pos[axis] + 0.99 * b.shape.radius for b in O.bodies
                         if isinstance(b.shape, Sphere)) - body.state.pos[axis])
                    if k == axis else 0 for k in range(3)])
                body.state.vel = Vector3(0, 0, 0)
                continue
            df = force - self.target[wall] * self.area(wall)
            vel = [0.0, 0.0, 0.0]
            vel[wall // 2] = servo_speed(df, self.gain(wall), O.dt, self.vmax(wall))
            body.state.vel = Vector3(*vel)

    def cell_servo_step(self):
        """The cell's stresses of this step (getStress: positions, cell and forces of the
        step, as debond's virial); with ``--cell-servo=debond`` each servoed face's velocity
        gradient from debond's law, set for Newton of this step."""
        s = getStress()
        self.sigma = [-s[a, a] for a in range(3)]
        if self.triax is not None or not any(self.servo_on.values()):
            return
        size = self.extent()
        volume = size[0] * size[1] * size[2]
        stiffness = self.cell_stiffness(size) if self.p.get("servo_law") == "stiffness" else None
        for face in FACES:
            if not self.servo_on[face]:
                continue
            a = AXIS[face]
            df = self.sigma[a] * volume / size[a] - self.target[face] * self.area(face)
            kp = self.gain(face, None if stiffness is None else stiffness[a])
            self.vel_grad[a] = servo_speed(df, kp, O.dt, self.vmax(face)) / size[a]
        O.cell.velGrad = diag(self.vel_grad)

    def cell_stiffness(self, size):
        """The cell faces' stiffnesses K_a = sum kn n_a^4 l^2 / L_a^2 [N/m] over the real
        contacts, l = R1 + R2 - u_n (engine.cell.add_sums)."""
        k = [0.0, 0.0, 0.0]
        for i in O.interactions:
            if not i.isReal:
                continue
            g = i.geom
            n = g.normal
            l = g.refR1 + g.refR2 - g.penetrationDepth
            kl2 = i.phys.kn * l * l
            for a in range(3):
                k[a] += kl2 * (n[a] * n[a]) * (n[a] * n[a])
        return [k[a] / (size[a] * size[a]) for a in range(3)]

    def set_servo(self, face, target):
        self.servo_on[face] = target is not None
        self.target[face] = target or 0.0
        if not self.periodic:
            if target is None:
                O.bodies[face].state.vel = Vector3(0, 0, 0)
            return
        if self.triax is not None:
            self.triax_mask(face)
        elif target is None:
            self.vel_grad[AXIS[face]] = 0.0
            O.cell.velGrad = diag(self.vel_grad)  # installed by the next step's Newton

    def triax_mask(self, face):
        """PeriTriaxController's stressMask and goal from the servoed faces: a servoed face
        stress-controlled at -target, a face turned off strain-controlled at the strain its
        cell will have after the next prologue, with no memory of its last rate, so that it
        stays there."""
        t, a = self.triax, AXIS[face]
        goal, grow = list(t.goal), list(t.prevGrow)
        mask = t.stressMask
        if self.servo_on[face]:
            mask |= 1 << a
            goal[a] = -self.target[face]
        else:
            mask &= ~(1 << a)
            goal[a] = math.log(O.cell.trsf[a, a] * (1 + O.dt * O.cell.velGrad[a, a]))
            grow[a] = 0.0
        t.stressMask, t.goal, t.prevGrow = mask, Vector3(*goal), Vector3(*grow)
        self.triax_limits()

    def triax_limits(self):
        """maxStrainRate: each face's speed limit over its length, or a probe's driven rate
        on its driven axes (``driven_rate``), as the time step changes."""
        size = self.extent()
        self.triax.maxStrainRate = Vector3(*[
            self.driven_rate.get(a, self.vmax(FACE[a]) / size[a]) for a in range(3)])

    def balanced(self, tol):
        unb = unbalancedForce()
        err = max([abs(self.stress(w) / self.target[w] - 1) for w in (TOP, LATERAL)
                   if self.servo_on[w]] or [0.0])
        return (unb < tol) and err < self.p["tol_pressure"], unb

    def equilibrate(self, phase, min_checks=1, cap=0):
        p = self.p
        start, t0 = O.iter, time.perf_counter()
        checks = 0
        while True:
            O.run(int(p["check_interval"]), True)
            checks += 1
            ok, unb = self.balanced(p["tol_unbalanced"])
            if (ok and checks >= min_checks) or (cap and checks >= cap):
                break
            if O.iter - start > 2_500_000:
                raise RuntimeError("phase %s found no equilibrium in %d steps"
                                   % (phase, O.iter - start))
        rec = dict(phase=phase, steps=O.iter - start, wall_time=time.perf_counter() - t0,
                   unbalanced=unb, sigma_z=self.stress(TOP), sigma_x=self.stress(LATERAL))
        return rec

    def sphere_contacts(self):
        return [i for i in O.interactions if i.isReal
                and isinstance(O.bodies[i.id1].shape, Sphere)
                and isinstance(O.bodies[i.id2].shape, Sphere)]

    def n_bond(self):
        return sum(1 for i in self.sphere_contacts() if not i.phys.cohesionBroken)

    # --- the stiffness model (docs/model.md §6) ---------------------------------------------------
    def update_moduli(self):
        """The stiffness model on every contact and wall; returns E_m [Pa], the mean contact
        modulus (debond's Oedometer.moduli()[2])."""
        p, c = self.p, self.c
        e_cem, e_u = c["young_cemented"], p["young_untreated"]
        if not self.cemented or p["model"] == "constant":
            return e_cem
        nu, ab, at = p["ks_ratio"], p["alpha_b"], p["alpha_t"]
        contacts = self.sphere_contacts()
        if p["model"] == "global":
            xi_f = 1.0 - self.n_bond() / self.n_bond_f if self.n_bond_f else 1.0
            e_pair = {None: (e_cem - e_u) * (1 - xi_f) + e_u}
            e_new = e_wall = e_pair[None]
        else:
            e_pair = {}
            for i in contacts:
                area = 0.0 if i.phys.cohesionBroken else i.phys.normalAdhesion / p["sigma_n"]
                e_pair[(i.id1, i.id2)] = (e_cem - e_u) * area / self.a_ref + e_u
            e_new = e_u
            e_wall = sum(e_pair.values()) / len(e_pair) if e_pair else e_u
        for i in contacts:
            e = e_pair.get((i.id1, i.id2), e_pair.get(None))
            r1, r2 = O.bodies[i.id1].shape.radius, O.bodies[i.id2].shape.radius
            kn = 2 * e * r1 * r2 / (r1 + r2)
            i.phys.kn, i.phys.ks = kn, nu * kn
            i.phys.kr, i.phys.ktw = ab * nu * kn * r1 * r2, at * nu * kn * r1 * r2
        for i in O.interactions:  # a wall contact as a new one would be: grain side e_new
            if i.isReal and not isinstance(O.bodies[i.id1].shape, Sphere):
                r = O.bodies[i.id2].shape.radius
                kn = 2 * e_wall * e_new * r / (e_wall + e_new)
                i.phys.kn, i.phys.ks = kn, nu * kn
        for m in O.materials:
            m.young = e_new if m.label == "grains" else e_wall
        self.set_dt()
        return e_wall

    # --- a-h --------------------------------------------------------------------------------
    def prepare(self):
        p, c = self.p, self.c
        self.build()
        t0, start, k = time.perf_counter(), O.iter, 1
        # c: the collider's Verlet distance 0, so the bounds follow the growing radii every
        # step. With YADE's default (-0.5 of the smallest radius) the bounds are made once and
        # renewed only when a grain moves out of them: grains at rest that only grow keep the
        # bounds of r/n_ic, no contact is ever found (unbalancedForce NaN, so every round
        # grows), and at d the grains meet at full size, overlapping, and burst through the
        # walls (108-135 of 500 grains outside the box after h in 4 of 6 seeds)
        collider = O.engines[1]
        collider.verletDist = 0.0
        while k < p["n_ic"]:  # c
            O.run(int(p["growth_interval"]), True)
            if not unbalancedForce() > p["growth_unbalanced"]:  # NaN (no contact) grows too
                k += 1
                for b, r in zip([b for b in O.bodies if isinstance(b.shape, Sphere)], self.radius):
                    growParticle(b.id, k / p["n_ic"] * r / b.shape.radius)
                self.set_dt()
        self.record["phases"].append(dict(phase="c", steps=O.iter - start,
                                          wall_time=time.perf_counter() - t0))
        collider.verletDist = -0.5  # YADE's default again, now that the radii are final
        if not self.periodic:  # d (a cell has no floor: no gravity, docs/periodic.md)
            self.newton.gravity = (0, 0, -p["gravity"])
        self.set_servo(TOP, c["p_cementation"])
        if p.get("servo_kp_d") not in (None, "none"):  # d's own gain of the constant law
            self.kp = float(p["servo_kp_d"])
        self.record["phases"].append(self.equilibrate("d"))
        self.kp = float(p["servo_kp"])
        grains = [m for m in O.materials if m.label == "grains"][0]  # e
        grains.frictionAngle = math.atan(p["mu"])
        grains.alphaKr, grains.alphaKtw = p["alpha_b"], p["alpha_t"]
        O.interactions.clear()
        for b in O.bodies:
            if isinstance(b.shape, Sphere):
                b.state.vel, b.state.angVel = Vector3(0, 0, 0), Vector3(0, 0, 0)
        self.newton.damping = p["damping"]
        self.record["phases"].append(self.equilibrate("e"))
        contacts = sorted(self.sphere_contacts(), key=lambda i: (i.id1, i.id2))  # f
        chosen = [i for i, u in zip(contacts, self.rng.random(len(contacts))) if u < c["p_c"]]
        areas = self.bond_areas(len(chosen))
        for i, a in zip(chosen, areas):
            i.phys.cohesionBroken = False
            i.phys.normalAdhesion, i.phys.shearAdhesion = p["sigma_n"] * a, p["sigma_s"] * a
        for i in contacts:
            if i not in chosen:
                i.phys.cohesionBroken = True
        self.n_bond_f = len(chosen)
        self.a_ref = float(sum(areas) / len(contacts)) if contacts else 0.0
        self.record["n_bond_cementation"] = self.n_bond_f
        self.cemented = True
        self.update_moduli()
        self.set_servo(TOP, p["pressure"])  # g
        self.record["phases"].append(self.equilibrate("g"))
        self.record["n_bond_after_g"] = self.n_bond()
        self.set_servo(LATERAL, p["k0_init"] * p["pressure"])  # h
        self.record["phases"].append(self.equilibrate("h"))
        self.set_servo(LATERAL, None)
        if self.periodic:  # Newton installs velGrad_xx = 0 (the module's docstring)
            O.run(1, True)
        self.record["n_bond_after_h"] = self.n_bond()

    def bond_areas(self, n):
        """debond's truncated lognormal or the script's grid (params.sample_bond_areas), same
        generator, same order."""
        m, s = self.c["m_log"], self.c["s_log"]
        lo, hi = self.p["area_min"] / U, self.p["area_max"] / U
        if self.p["area_sampling"] == "grid":
            a = np.linspace(lo, hi, self.c["area_grid_points"])
            pdf = np.exp(-(np.log(a) - m) ** 2 / (2 * s * s)) / (a * s * np.sqrt(2 * np.pi))
            return self.rng.choice(a, size=n, p=pdf / pdf.sum()) * U
        areas = self.rng.lognormal(m, s, n)
        out = (areas < lo) | (areas > hi)
        while out.any():
            areas[out] = self.rng.lognormal(m, s, int(out.sum()))
            out = (areas < lo) | (areas > hi)
        return areas * U

    # --- dissolution (docs/model.md §6) ----------------------------------------------------------
    def dissolve(self, trace=()):
        """The dissolution loop; with ``trace`` (step counts), only its first increment's dA
        and moduli, then the state after each of those steps of its equilibrium
        (``trace_NNNNNN.npz``), for a step-for-step comparison with debond
        (``benchmarks/yade_trace.py``)."""
        p, c = self.p, self.c
        n0 = self.n_bond()
        broken0 = self.n_bond_f - n0
        dissolved, surface, k = 0, 0.0, 0
        self.snapshot(0, dict(n_broken_dissolution=0, n_broken_loading=0, dissolved_surface=0.0))
        while self.n_bond() > 0 and k < int(p["max_snapshots"]):
            xi = 1.0 - self.n_bond() / n0 if n0 else 1.0
            da = (p["dA_early"] if xi < p["dA_switch"] else p["dA_late"]) * math.exp(c["m_log"]) * U
            for i in self.sphere_contacts():
                if i.phys.cohesionBroken:
                    continue
                a = i.phys.normalAdhesion / p["sigma_n"] - da
                if a <= 0:
                    i.phys.cohesionBroken = True
                    i.phys.normalAdhesion = i.phys.shearAdhesion = 0.0
                    dissolved += 1
                else:
                    i.phys.normalAdhesion, i.phys.shearAdhesion = p["sigma_n"] * a, p["sigma_s"] * a
            surface += da
            e_m = self.update_moduli()
            if p["servo_scaling"] == "modulus":
                self.kp = p["servo_kp"] * c["young_cemented"] / e_m
            if trace:
                start = O.iter
                for n in sorted(trace):
                    O.run(start + n - O.iter, True)
                    save_state(os.path.join(self.out, "trace_%06d.npz" % n), self.meta())
                return
            self.equilibrate("dissolution %d" % (k + 1), min_checks=int(p["min_checks"]),
                             cap=int(p["equilibrium_cap"]))
            k += 1
            loading = self.n_bond_f - self.n_bond() - broken0 - dissolved
            self.snapshot(k, dict(n_broken_dissolution=dissolved, n_broken_loading=loading,
                                  dissolved_surface=surface))

    # --- strength probes (demcore.protocol.probes, docs/strength.md) -------------------------
    def remember(self):
        """Keep the scene (``O.saveTmp``) and the driver's own state, for :meth:`recall`: each
        probe path starts from the same state after h."""
        O.saveTmp("probe_branch")
        self.kept = dict(servo_on=dict(self.servo_on), target=dict(self.target), kp=self.kp,
                         vel_grad=list(self.vel_grad), sigma=list(self.sigma),
                         min_vmax=list(self.min_vmax), driven_rate=dict(self.driven_rate),
                         branch=self.probe_stresses())

    def recall(self):
        """The scene and the driver's state of :meth:`remember` (the loaded scene's engines
        are new objects: Newton and the controller found again; its forces are not saved,
        so the branch's stresses are kept in ``branch``)."""
        O.loadTmp("probe_branch")
        for name, value in self.kept.items():
            setattr(self, name, type(value)(value))
        self.newton = [e for e in O.engines if isinstance(e, NewtonIntegrator)][0]
        triax = [e for e in O.engines if isinstance(e, PeriTriaxController)]
        self.triax = triax[0] if triax else None

    def probe_stresses(self):
        """(sigma_x, sigma_y, sigma_z) [Pa] of the last step, compression positive."""
        return [self.stress(FACE[a]) for a in range(3)]

    def probe(self, path, servo="debond"):
        """One strength path from the scene as it stands (``demcore.protocol.probes.drive``):
        the same rate, held-face servo and speed limits, records and peak rule; returns its
        record (curves and the peak). Between walls the driven walls move at rate L0 (their
        ``state.vel``), the held ones follow the driver's servo. In the cell the driven faces
        take the velocity gradient +-rate and the held ones debond's law (``servo``
        'debond'), or YADE's ``PeriTriaxController`` (``servo`` 'peritriax': a stress goal on
        the held axes, a strain goal out of reach on the driven ones, their maxStrainRate the
        rate, the held ones' the held faces' speed limit over their length; globUpdate 1).
        debond's cell moves in the first step with the gradient set before it: the gradient
        is installed as velGrad itself (not the setter, which YADE defers to Newton), so the
        cell moves with it in the prologue of the first step here too."""
        p = self.p
        if path not in PROBE_PATHS:
            raise ValueError("probe path %r: one of %s" % (path, ", ".join(PROBE_PATHS)))
        t0, iter0 = time.perf_counter(), O.iter
        bonds0 = self.n_bond()
        sigma0 = list(self.branch) if hasattr(self, "branch") else self.probe_stresses()
        pressure = max(sum(sigma0) / 3.0, p["tol_pressure"] * p["pressure"])
        rate = p["probe_inertial"] / (2.0 * p["r_mean"] * math.sqrt(p["density"] / pressure))
        box0 = list(self.extent())
        lateral = path in ("active", "passive")
        self.min_vmax = [FOLLOW * rate * box0[a] for a in range(3)]
        driven = {}  # face: its strain rate [1/s] (extension positive)
        if lateral:
            self.set_servo(TOP, sigma0[2])
            sign = 1.0 if path == "active" else -1.0
            for face in (LATERAL, SIDE):
                self.set_servo(face, None)
                driven[face] = sign * rate
        else:
            self.set_servo(TOP, None)
            for face in (LATERAL, SIDE):
                self.set_servo(face, sigma0[0])
            driven[TOP] = -rate
        for face, r in driven.items():
            if self.periodic:
                self.vel_grad[AXIS[face]] = r
            else:
                vel = [0.0, 0.0, 0.0]
                vel[AXIS[face]] = r * box0[AXIS[face]]
                O.bodies[face].state.vel = Vector3(*vel)
        if self.periodic:
            if servo == "peritriax":
                self.probe_triax(driven, rate, box0)
            elif self.triax is not None:  # prepared under the controller, probed under debond's law
                O.engines = [e for e in O.engines if not isinstance(e, PeriTriaxController)]
                self.triax = None
            O.cell.updateAttrs({"velGrad": diag(self.vel_grad)})  # installed, not deferred
        per_record = max(1, int(round(p["probe_window"] / RECORDS_PER_WINDOW / (rate * O.dt))))
        tol = p["tol_pressure"] * sigma0[2]
        names = ("strain", "sigma_x", "sigma_y", "sigma_z", "eps_v")
        c = {name: [] for name in names}
        steps = []
        best, outcome = None, None
        while True:
            O.run(per_record, True)
            box = self.extent()
            strain = [box[a] / box0[a] - 1.0 for a in range(3)]
            sig = self.probe_stresses()
            drive = abs(strain[0]) if lateral else -strain[2]
            c["strain"].append(drive)
            c["sigma_x"].append(sig[0])
            c["sigma_y"].append(sig[1])
            c["sigma_z"].append(sig[2])
            c["eps_v"].append(1.0 - float(np.prod([box[a] / box0[a] for a in range(3)])))
            steps.append(O.iter - iter0)
            k = len(c["strain"]) - 1
            if path == "active":
                if best is None or sig[0] < c["sigma_x"][best] - tol:
                    best = k
                if not self.periodic and sig[0] <= 0.0:
                    best, outcome = k, "unconfined"
            elif path == "passive":
                if best is None or sig[0] > c["sigma_x"][best] + tol:
                    best = k
            else:
                if best is None or sig[2] - sig[0] > c["sigma_z"][best] - c["sigma_x"][best]:
                    best = k
            best_at = c["strain"][best]
            if outcome:
                break
            if lateral and drive - best_at >= p["probe_window"]:
                outcome = "peak"
                break
            if drive >= p["probe_strain"]:
                outcome = ("peak" if path == "triaxial" and drive - best_at >= p["probe_window"]
                           else "no peak by eps = %g" % p["probe_strain"])
                break
        sx, sz = c["sigma_x"][best], c["sigma_z"][best]
        if outcome == "unconfined":
            sx = 0.0
        return dict(path=path, servo=servo if self.periodic else "walls", outcome=outcome,
                    ratio=sx / sz if path != "triaxial" else sz / sx, best=best,
                    q_peak=sz - c["sigma_x"][best], strain_peak=c["strain"][best],
                    eps_v_peak=c["eps_v"][best],
                    q_end=c["sigma_z"][-1] - c["sigma_x"][-1], steps=O.iter - iter0,
                    rate=rate, per_record=per_record, sigma0=sigma0, box0=box0,
                    bonds_broken=bonds0 - self.n_bond(), wall_time=time.perf_counter() - t0,
                    records_per_window=RECORDS_PER_WINDOW, follow=FOLLOW, iter0=iter0,
                    record_steps=steps, curves=c,
                    triax=self.triax_attrs() if self.triax is not None else None)

    def probe_triax(self, driven, rate, box0):
        """PeriTriaxController for a probe (:meth:`probe`): put between the interaction loop
        and the PyRunners if the scene has none; the held axes stress-controlled at -target
        (compression negative), the driven ones strain-controlled at a goal of 1 in log strain
        beyond where they stand (out of reach: the rate stays at its cap), maxStrainRate the
        driven rate, and the held face's speed limit over its length; prevGrow the velocity
        gradient now (the driven rate on the driven axes), so that the filter
        0.75 r + 0.8 prevGrow starts at the cap."""
        if self.triax is None:
            self.triax = PeriTriaxController(stressMask=0, goal=(0, 0, 0),
                                             globUpdate=GLOB_UPDATE, label="triax")
            engines = O.engines
            at = [k for k, e in enumerate(engines) if isinstance(e, InteractionLoop)][0] + 1
            O.engines = engines[:at] + [self.triax] + engines[at:]
        t = self.triax
        mask, goal = 0, [0.0, 0.0, 0.0]
        self.driven_rate = {AXIS[face]: abs(r) for face, r in driven.items()}
        for a in range(3):
            face = FACE[a]
            if face in driven:
                goal[a] = math.log(O.cell.trsf[a, a]) + math.copysign(1.0, driven[face])
            else:
                mask |= 1 << a
                goal[a] = -self.target[face]
            self.servo_on[face] = False  # the controller drives every face
        t.stressMask, t.goal, t.prevGrow = mask, Vector3(*goal), Vector3(*self.vel_grad)
        t.globUpdate = GLOB_UPDATE
        self.triax_limits()  # and again whenever the time step changes (set_dt)

    def triax_attrs(self):
        t = self.triax
        return dict(stressMask=t.stressMask, goal=list(t.goal), maxStrainRate=list(t.maxStrainRate),
                    globUpdate=t.globUpdate, growDamping=t.growDamping, dynCell=t.dynCell)

    def snapshot(self, k, counts):
        save_state(os.path.join(self.out, "snap_%04d.npz" % k), self.meta())
        sx, sz = self.stress(LATERAL), self.stress(TOP)
        with open(os.path.join(self.out, "snapshots.jsonl"), "a") as fh:
            fh.write(json.dumps(dict(snapshot=k, iterations=O.iter,
                                     wall_time=time.perf_counter() - self.t0,
                                     sigma_x=sx, sigma_z=sz, k0=sx / sz, **counts)) + "\n")

    def meta(self):
        p = self.p
        young = [m.young for m in O.materials if m.label == "grains"][0]
        meta = dict(N=p["grains"], seed=p["seed"], young=young,
                    poisson=p["ks_ratio"], density=p["density"],
                    friction_deg=math.degrees(math.atan(p["mu"])), alpha_kr=p["alpha_b"],
                    alpha_ktw=p["alpha_t"], sigma_n=p["sigma_n"], sigma_s=p["sigma_s"],
                    gravity=list(self.newton.gravity), damping=self.newton.damping, dt=O.dt,
                    box=list(self.extent()), step=O.iter,
                    params=p, n_bond_f=self.n_bond_f, a_ref=self.a_ref, record=self.record,
                    yade_version=version, notes="written by benchmarks/yade_driver.py")
        if self.periodic:
            meta.update(periodic=True, homoDeform=O.cell.homoDeform, wall_young=young)
        else:
            meta.update(wall_young=[m.young for m in O.materials if m.label == "walls"][0],
                        wall_vel=[O.bodies[w].state.vel[w // 2] for w in range(6)])
        return meta


def save_state(path, meta):
    """One state in the fixtures' format (step 0 only): ``yade_export.scene_arrays``."""
    np.savez(path, meta=np.array(json.dumps(meta)), **scene_arrays(O))


def main():
    global driver  # the PyRunners call driver.servo() and driver.update_moduli()
    opts = {a.split("=", 1)[0]: a.split("=", 1)[1] for a in sys.argv[1:]
            if a.startswith("--") and "=" in a}
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    unknown = set(opts) - {"--trace", "--cell-servo", "--probe", "--probe-servo"}
    if unknown or len(args) != 2:
        raise SystemExit("usage: yade -n -x -j1 benchmarks/yade_driver.py CASE.json OUTDIR "
                         "[--trace=1,10,100] [--cell-servo=debond|peritriax] "
                         "[--probe=active,triaxial [--probe-servo=debond|peritriax]]")
    trace = [int(n) for n in opts["--trace"].split(",")] if "--trace" in opts else []
    case_file, out_dir = args
    os.makedirs(out_dir, exist_ok=True)
    driver = Driver(load_case(case_file), out_dir, opts.get("--cell-servo", "debond"))
    driver.prepare()
    save_state(os.path.join(out_dir, "after_h.npz"), driver.meta())
    if "--probe" in opts:
        servos = opts.get("--probe-servo", driver.cell_servo).split(",")
        driver.remember()
        for servo in servos:
            for path in opts["--probe"].split(","):
                driver.recall()
                rec = driver.probe(path, servo)
                name = "probe_%s%s.json" % (path, "_" + servo if driver.periodic else "")
                with open(os.path.join(out_dir, name), "w") as fh:
                    json.dump(rec, fh)
                print("yade_driver: probe %s (%s) %s, ratio %.6g, q_peak %.6g Pa, %d steps"
                      % (path, servo, rec["outcome"], rec["ratio"], rec["q_peak"], rec["steps"]))
        return
    driver.dissolve(trace)
    if trace:
        return
    open(os.path.join(out_dir, "done"), "w").write("complete\n")
    print("yade_driver: done %s" % out_dir)


if AS_SCRIPT:
    main()
