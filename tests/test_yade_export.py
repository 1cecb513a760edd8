"""benchmarks/yade_export.py without YADE: a stand-in for YADE's ``O`` built from a recorded
scene (the 60-grain sample after step h of ``validation/data``, as the driver wrote it) is
exported, and the file is the recorded one (every array, the physical meta), names the case,
and is taken by ``--from-yade`` for that case; the export refuses what debond would
misread, and runs in a Python without numba or xarray."""
import dataclasses
import importlib.util
import json
import shlex
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace as Obj

import numpy as np
import pytest

from debond import cli
from demcore.protocol.params import CaseParams, make_case
from demcore.protocol.stages import SAMPLE
from demcore.yade.cases import check_yade_state, oedometer_from_yade
from demcore.yade.states import load_fixture

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "validation" / "data" / "yade_after_h_60.npz"
SCRIPT = ROOT / "benchmarks" / "yade_export.py"


def _module():
    spec = importlib.util.spec_from_file_location("yade_export", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


yade_export = _module()


class Sphere(Obj):  # YADE's shape classes, told apart by their names
    pass


class Box(Obj):
    pass


class NewtonIntegrator(Obj):
    pass


def _quat(wxyz):
    """A fixture's (w, x, y, z) as minieigen's Quaternion indexes it: x, y, z, w."""
    return (wxyz[1], wxyz[2], wxyz[3], wxyz[0])


def grain_material(meta):
    """The grains' YADE material of a recorded state's ``meta``."""
    return Obj(young=meta["young"], poisson=meta["poisson"], density=meta["density"],
               frictionAngle=float(np.radians(meta["friction_deg"])), alphaKr=meta["alpha_kr"],
               alphaKtw=meta["alpha_ktw"], normalCohesion=meta["sigma_n"],
               shearCohesion=meta["sigma_s"])


def real_contacts(st):
    """The real interactions of a recorded state ``st`` as YADE's O holds them (with their
    reference radii and image shift where the state has them: a periodic record)."""
    rows = []
    for k, (i, j) in enumerate(st["c_ids"]):
        c = {name[2:]: value[k] for name, value in st.items() if name.startswith("c_")}
        phys = Obj(cohesionBroken=not c["bonded"], normalForce=tuple(c["normalForce"]),
                   shearForce=tuple(c["shearForce"]), moment_twist=tuple(c["moment_twist"]),
                   moment_bending=tuple(c["moment_bending"]),
                   **{n: c[n] for n in ("normalAdhesion", "shearAdhesion", "kn", "ks", "kr",
                                        "ktw", "tangensOfFrictionAngle")})
        refs = dict(refR1=c["refR"][0], refR2=c["refR"][1]) if "refR" in c else {}
        geom = Obj(penetrationDepth=c["penetrationDepth"], normal=tuple(c["normal"]),
                   twist=c["twist"], bending=tuple(c["bending"]), **refs,
                   initialOrientation1=_quat(c["initialOrientation1"]),
                   initialOrientation2=_quat(c["initialOrientation2"]))
        image = ({"cellDist": tuple(int(x) for x in c["cellDist"])} if "cellDist" in c
                 else {})
        rows.append(Obj(isReal=True, id1=int(i), id2=int(j), phys=phys, geom=geom, **image))
    return rows


def fake_omega(path=SCENE):
    """YADE's O as the export reads it, holding the recorded state of ``path``."""
    meta, states = load_fixture(path)
    st = states[max(states)]
    grains = grain_material(meta)
    walls = Obj(young=meta["wall_young"])
    vel = np.zeros((len(st["radius"]), 3))
    vel[:] = st["vel"]
    for w, v in enumerate(meta["wall_vel"]):
        vel[w, w // 2] = v
    bodies = [Obj(id=i, shape=Sphere(radius=st["radius"][i]) if i >= 6 else Box(),
                  material=grains if i >= 6 else walls,
                  state=Obj(pos=tuple(st["pos"][i]), vel=tuple(vel[i]),
                            angVel=tuple(st["angvel"][i]), ori=_quat(st["ori"][i]),
                            mass=st["mass"][i], inertia=tuple(st["inertia"][i])))
              for i in range(len(st["radius"]))]
    rows = real_contacts(st)
    rows.append(Obj(isReal=False, id1=6, id2=7))  # a virtual one: not exported
    forces = Obj(f=lambda i: tuple(st["force"][i]), t=lambda i: tuple(st["torque"][i]))
    return Obj(bodies=bodies, interactions=rows, forces=forces, dt=meta["dt"], iter=meta["step"],
               engines=[Obj(), NewtonIntegrator(gravity=tuple(meta["gravity"]),
                                                damping=meta["damping"])]), meta


def case_text(params):
    """'13MB,1e6,0.7,preset=fast,NAME=VALUE...': the case, every value that differs from
    its preset written out."""
    base = make_case(params.cementation, params.pressure, params.k0_init, preset=params.preset)
    extra = [f"{f.name}={getattr(params, f.name)}" for f in dataclasses.fields(CaseParams)
             if getattr(params, f.name) != getattr(base, f.name) and f.name != "grains"]
    return ",".join([params.cementation, f"{params.pressure:g}", f"{params.k0_init:g}",
                     f"preset={params.preset}", *extra])


@pytest.fixture(scope="module")
def recorded():
    omega, meta = fake_omega()
    return omega, meta, CaseParams.from_attrs(meta["params"])


def exported(omega, out, params, meta, want):
    """Export ``omega`` (a fake YADE scene of the case ``params``, its recorded ``meta``) to
    ``out`` and check every array against the recorded state file ``want``, bit for bit.
    Returns (the command the exporter printed, the exported file's meta)."""
    command = yade_export.export(omega, out, case_text(params), n_bond_f=meta["n_bond_f"],
                                 a_ref=meta["a_ref"])
    with np.load(out) as got, np.load(want) as recorded:
        assert set(got.files) == set(recorded.files)
        for name in recorded.files:
            if name != "meta":
                np.testing.assert_array_equal(got[name], recorded[name], err_msg=name)
        return command, json.loads(str(got["meta"]))


def test_the_export_is_the_recorded_scene_and_names_its_case(tmp_path, recorded):
    omega, meta, params = recorded
    out = tmp_path / "scene.npz"
    command, mine = exported(omega, out, params, meta, SCENE)
    for key in ("N", "seed", "young", "wall_young", "poisson", "density", "alpha_kr",
                "alpha_ktw", "sigma_n", "sigma_s", "gravity", "damping", "dt", "step",
                "wall_vel", "n_bond_f", "a_ref"):
        assert mine[key] == pytest.approx(meta[key], rel=1e-12), key
    assert mine["friction_deg"] == pytest.approx(meta["friction_deg"], rel=1e-12)
    assert mine["box"] == pytest.approx(meta["box"], rel=1e-12)
    assert CaseParams.from_attrs(mine["params"]) == params
    # --from-yade takes it for the case of the printed command, and loads the same sample
    args = cli.parser().parse_args(shlex.split(command)[1:])
    asked = cli._case_from_args(args)
    assert SAMPLE.first_difference(asked, params.to_attrs()) is None
    assert args.from_yade == str(out)
    check_yade_state(out, asked)
    ours, record = oedometer_from_yade(out, asked)
    theirs, _ = oedometer_from_yade(SCENE, asked)
    np.testing.assert_array_equal(ours.sim.grains.pos, theirs.sim.grains.pos)
    assert ours.sim.bonds.count(0) == theirs.sim.bonds.count(0) == record["n_bond_after_h"]
    assert ours.sim.pairs.m == theirs.sim.pairs.m


def test_bond_counts_default_to_the_scene(tmp_path, recorded):
    """Without n_bond_f and a_ref: the intact bonds now, and their mean surface over the
    contacts now (within 10 % of the driver's a_ref at cementation, one bond of 105 broken
    since)."""
    omega, meta, params = recorded
    out = tmp_path / "scene.npz"
    yade_export.export(omega, out, case_text(params))
    mine = json.loads(str(np.load(out)["meta"]))
    assert mine["n_bond_f"] == meta["record"]["n_bond_after_h"]
    assert mine["a_ref"] == pytest.approx(meta["a_ref"], rel=0.1)
    with pytest.raises(ValueError, match="below the 104 intact bonds"):
        yade_export.export(omega, out, case_text(params), n_bond_f=10)


def test_what_debond_would_misread_is_refused(tmp_path, recorded):
    omega, meta, params = recorded
    out = tmp_path / "scene.npz"
    text = case_text(params)
    with pytest.raises(ValueError, match="grains = 61, the scene has 60 spheres"):
        yade_export.export(omega, out, text + ",grains=61")
    with pytest.raises(ValueError, match="expected CEMENTATION,PRESSURE,K0"):
        yade_export.export(omega, out, "13MB,1e6")
    mat = omega.bodies[6].material
    mat.poisson = 0.3
    try:
        with pytest.raises(ValueError, match="add ks_ratio=0.3 to --case"):
            yade_export.export(omega, out, text)
    finally:
        mat.poisson = meta["poisson"]
    first = omega.bodies[0].shape
    omega.bodies[0].shape = Sphere(radius=1e-4)
    try:
        with pytest.raises(ValueError, match="bodies 0-5 must be the box's six walls"):
            yade_export.export(omega, out, text)
    finally:
        omega.bodies[0].shape = first
    assert not out.exists()


def test_the_case_is_made_without_numba_or_xarray():
    """YADE's Python may lack debond's dependencies: the case comes from params.py alone."""
    code = (
        "import sys, importlib.util\n"
        "sys.modules.update(numba=None, xarray=None, scipy=None)\n"
        f"spec = importlib.util.spec_from_file_location('yade_export', {str(SCRIPT)!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "p = m.parse_case('2T,1e5,0.2,preset=fast,seed=3', 60)\n"
        "assert 'demcore.experiment' not in sys.modules\n"
        "print(p.cementation, p.grains, p.seed, p.servo_kp)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd="/", timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["2T", "60", "3", str(make_case("2T", 1e5, 0.2,
                                                                  preset="fast").servo_kp)]
