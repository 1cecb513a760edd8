"""The YADE driver in the periodic cell (``benchmarks/yade_driver.py``, ``boundary =
'periodic'``) and the exporter's periodic scene (``benchmarks/yade_export.py``), checked on the
driver's recorded output without YADE.

The record (``validation/data/yade_periodic_after_h_500.npz``, ``..._dissolution_500.json``):
YADE 2023.02a ran debond's procedure a-h and the dissolution in a periodic cell (13MB, 1 MPa,
k0_init 0.7, 500 grains, seed 0, preset fast; the faces servoed with debond's law,
``--cell-servo=debond``): the state after h as the driver writes it (no wall bodies,
``cell_hSize``, ``cell_velGrad``, ``newton_prevVelGrad``, ``c_cellDist``, ``meta['periodic']``),
and per snapshot of YADE's own dissolution of it the step and YADE's stresses of the last step
(-getStress()). What is checked:

- the state is what ``--from-yade`` reads for the periodic case, its lateral face stopped
  (the driver's extra step: velGrad_xx = prevVelGrad_xx = 0, Ly the case's box edge);
- debond's reading measures YADE's own stresses (the cell's lag, the image shifts' sign);
- debond from the state follows YADE state for state through the first increments (within
  max(1e-12, 10 x the chaos floor of a 1e-12 R kick), the crosscheck harness's rule), with
  the same step count; a servo gain 1 % off is seen at the first snapshot;
- the whole dissolution ends at YADE's k0 within the issue's bar (1e-3) and twice the floor
  (measured when recorded: YADE 0.292412, debond 0.292376, floor 7.4e-5; the same step count
  at every snapshot);
- the exporter writes a periodic scene (a stand-in for YADE's ``O``) as that file, and
  refuses a cell debond would misread.

With ``yade`` on the PATH a last test exports a small periodic scene of YADE itself and reads
it back; it is skipped without YADE (CI).
"""
import json
import shlex
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace as Obj

import numpy as np
import pytest

from debond import cli
from demcore.protocol.dissolve import Dissolution
from demcore.protocol.params import CaseParams
from demcore.protocol.stages import SAMPLE
from demcore.yade.cases import check_yade_state, oedometer_from_yade
from demcore.yade.states import load_fixture
from test_yade_export import (NewtonIntegrator, Sphere, _quat, case_text, exported,
                              grain_material, real_contacts, yade_export)

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "validation" / "data"
STATE = DATA / "yade_periodic_after_h_500.npz"
YADE = json.loads((DATA / "yade_periodic_dissolution_500.json").read_text())
KICK = 1e-12
FIRST = 5  # increments followed state for state (the floor grows past 1e-10 by the 7th)


def params():
    meta, _ = load_fixture(STATE)
    return CaseParams.from_attrs(meta["params"])


def dissolve(kick=0.0, increments=None, plant=None):
    """debond from the recorded state (one grain kicked by ``kick`` R; ``plant`` a function
    of the oedometer applied first): (k0, DEM step) per snapshot, to the end or
    ``increments``."""
    oedo, _ = oedometer_from_yade(STATE, params())
    oedo.sim.kick(kick)
    if plant:
        plant(oedo)
    diss = Dissolution.start(oedo)
    k0, steps = [diss.snapshot(oedo)["k0"]], [oedo.sim.step]
    while not diss.done(oedo) and (increments is None or diss.increments < increments):
        k0.append(diss.increment(oedo)["k0"])
        steps.append(oedo.sim.step)
    return np.array(k0), np.array(steps)


def test_the_state_is_a_cell_after_h_as_from_yade_reads_it():
    meta, states = load_fixture(STATE)
    st = states[0]
    p = params()
    assert meta["periodic"] is True and meta["homoDeform"] == 2 and p.boundary == "periodic"
    assert np.all(st["radius"] > 0) and len(st["radius"]) == p.grains  # no wall bodies
    for name in ("cell_hSize", "cell_velGrad", "newton_prevVelGrad"):
        m = st[name]
        assert m.shape == (3, 3) and np.all(m[~np.eye(3, dtype=bool)] == 0), name
    # the lateral face stopped by the driver's extra step; y never moved; z on the servo
    assert st["cell_velGrad"][0, 0] == st["newton_prevVelGrad"][0, 0] == 0.0
    assert st["cell_velGrad"][1, 1] == 0.0 and st["cell_hSize"][1, 1] == p.box_edge
    assert st["cell_velGrad"][2, 2] == st["newton_prevVelGrad"][2, 2] != 0.0
    assert st["c_cellDist"].dtype.kind == "i" and st["c_cellDist"].shape == (len(st["c_ids"]), 3)
    assert np.count_nonzero(np.any(st["c_cellDist"] != 0, axis=1)) > 100  # across the faces
    assert meta["step"] == YADE["iterations"][0]
    check_yade_state(STATE, p)


def test_debond_measures_yades_own_stresses():
    """Snapshot 0 of debond's reading (the virial of the contacts' record over the cell of
    their step) is YADE's -getStress() of the state's last step: one sum in two orders
    (measured 1e-15 relative)."""
    oedo, _ = oedometer_from_yade(STATE, params())
    snap = Dissolution.start(oedo).snapshot(oedo)
    assert snap["sigma_z"] == pytest.approx(YADE["sigma_z"][0], rel=1e-12)
    assert snap["sigma_x"] == pytest.approx(YADE["sigma_x"][0], rel=1e-12)
    assert snap["k0"] == pytest.approx(YADE["k0"][0], rel=1e-12)


@pytest.fixture(scope="module")
def first():
    return dissolve(increments=FIRST), dissolve(KICK, increments=FIRST)


def test_debond_follows_yade_through_the_first_increments(first):
    """Measured: 9e-15 .. 1.7e-12 from YADE's k0 over snapshots 1-5, floor 3e-13 .. 2.6e-12."""
    (ours, steps), (kicked, _) = first
    yade = np.array(YADE["k0"][:FIRST + 1])
    np.testing.assert_array_equal(steps, YADE["iterations"][:FIRST + 1])
    bound = np.maximum(1e-12, 10 * np.abs(kicked - ours))
    assert np.all(np.abs(ours - yade) <= bound), (ours - yade, bound)


def test_a_servo_gain_one_percent_off_is_seen(first):
    """The comparison sees the servo's law: the gain alpha / K 1 % larger moves k0 at the
    first snapshot beyond the bound of the test above."""
    (ours, _), (kicked, _) = first

    def plant(oedo):
        oedo.sim.servo_alpha *= 1.01

    planted, _ = dissolve(increments=1, plant=plant)
    assert abs(planted[1] - YADE["k0"][1]) > max(1e-12, 10 * abs(kicked[1] - ours[1]))


def test_the_dissolution_ends_at_yades_k0():
    ours, steps = dissolve()
    up, _ = dissolve(KICK)
    down, _ = dissolve(-KICK)
    yade = np.array(YADE["k0"])
    assert len(ours) == len(yade) and steps[-1] == YADE["iterations"][-1]
    floor = max(abs(up[-1] - ours[-1]), abs(down[-1] - ours[-1]))
    assert floor > 0, "the kick did not reach k0: no floor to compare with"
    assert abs(ours[-1] - yade[-1]) <= min(1e-3, 2 * floor), (ours[-1], yade[-1], floor)


# --- the exporter's periodic scene ------------------------------------------------------------

def fake_cell_omega(path=STATE):
    """YADE's O of a periodic scene as the export reads it, holding the recorded state."""
    meta, states = load_fixture(path)
    st = states[0]
    grains = grain_material(meta)
    bodies = [Obj(id=i, shape=Sphere(radius=st["radius"][i]), material=grains,
                  state=Obj(pos=tuple(st["pos"][i]), vel=tuple(st["vel"][i]),
                            angVel=tuple(st["angvel"][i]), ori=_quat(st["ori"][i]),
                            mass=st["mass"][i], inertia=tuple(st["inertia"][i])))
              for i in range(len(st["radius"]))]
    rows = real_contacts(st)
    rows.append(Obj(isReal=False, id1=0, id2=1))  # a virtual one: not exported
    forces = Obj(f=lambda i: tuple(st["force"][i]), t=lambda i: tuple(st["torque"][i]))
    cell = Obj(hSize=st["cell_hSize"].copy(), velGrad=st["cell_velGrad"].copy(),
               nextVelGrad=np.zeros((3, 3)), homoDeform=meta["homoDeform"])
    newton = NewtonIntegrator(gravity=tuple(meta["gravity"]), damping=meta["damping"],
                              prevVelGrad=st["newton_prevVelGrad"].copy())
    return Obj(periodic=True, cell=cell, bodies=bodies, interactions=rows, forces=forces,
               dt=meta["dt"], iter=meta["step"], engines=[Obj(), newton]), meta


def test_the_export_of_a_cell_is_the_drivers_state(tmp_path):
    omega, meta = fake_cell_omega()
    p = params()
    out = tmp_path / "cell.npz"
    command, mine = exported(omega, out, p, meta, STATE)
    assert mine["periodic"] is True and mine["homoDeform"] == 2
    assert mine["box"] == pytest.approx(meta["box"], rel=1e-15)
    assert CaseParams.from_attrs(mine["params"]) == p
    assert "--set boundary=periodic" in command
    args = cli.parser().parse_args(shlex.split(command)[1:])
    asked = cli._case_from_args(args)
    assert SAMPLE.first_difference(asked, p.to_attrs()) is None
    ours, _ = oedometer_from_yade(out, asked)
    with np.load(STATE) as want:
        np.testing.assert_array_equal(ours.sim.cell.size, np.diag(want["s0_cell_hSize"]))


@pytest.mark.parametrize("spoil, message", [
    (lambda o: o.cell.hSize.__setitem__((0, 1), 1e-6), "hSize is not diagonal"),
    (lambda o: o.cell.velGrad.__setitem__((2, 0), 1.0), "velGrad is not diagonal"),
    (lambda o: setattr(o.cell, "homoDeform", 1), "homoDeform is 1"),
    (lambda o: o.cell.nextVelGrad.__setitem__((2, 2), -1.0), "not yet installed"),
    (lambda o: setattr(o.bodies[0], "shape", Obj()), "spheres only"),
])
def test_the_export_refuses_a_cell_debond_would_misread(tmp_path, spoil, message):
    omega, _ = fake_cell_omega()
    spoil(omega)
    with pytest.raises(ValueError, match=message):
        yade_export.export(omega, tmp_path / "x.npz", case_text(params()))


def test_a_cell_exported_as_a_box_is_refused(tmp_path):
    omega, _ = fake_cell_omega()
    with pytest.raises(ValueError, match="boundary = walls, the scene is a periodic cell"):
        yade_export.export(omega, tmp_path / "x.npz", case_text(params()) + ",boundary=walls")


SCENE = """
import sys, json
sys.path.insert(0, {bench!r})
from yade import *
from yade_export import export
import numpy as np
O.periodic = True
O.cell.setBox(0.9e-3, 0.9e-3, 0.8e-3)
O.materials.append(CohFrictMat(young=1e9, poisson=0.25, frictionAngle=np.radians(20),
                               density=2650, isCohesive=True, normalCohesion=2.75e6,
                               shearCohesion=6.6e6, momentRotationLaw=True, alphaKr=0.5,
                               alphaKtw=0.5))
k, a = 4, 0.9e-3 / 4
for i in range(k):
    for j in range(k):
        for l in range(4):
            O.bodies.append(sphere((a * (i + 0.5), a * (j + 0.5), 0.8e-3 / 4 * (l + 0.5)),
                                   0.53 * a if (i + j + l) % 2 else 0.49 * a))
stress = []  # getStress of each step before its motion: the step's positions, cell, forces
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D()],
                             [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()],
                             [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(
                                 always_use_moment_law=True)]),
             PyRunner(command="stress.append(getStress())", iterPeriod=1),
             NewtonIntegrator(damping=0.2)]
O.dt = 0.6 * PWaveTimeStep()
O.cell.velGrad = Matrix3(0, 0, 0, 0, 0, 0, 0, 0, -10.0)
O.run(20, True)
export(O, {out!r}, "13MB,1e6,0.7,preset=fast")
print("STRESS", json.dumps([-stress[-1][0, 0], -stress[-1][2, 2]]))
"""


@pytest.mark.skipif(shutil.which("yade") is None, reason="needs YADE on the PATH")
def test_a_periodic_scene_of_yade_exports_and_reads_back(tmp_path):
    """A 64-grain cell of YADE compressed along z for 20 steps, exported from inside YADE:
    debond reads it as a cell (contacts across the faces) and measures YADE's getStress."""
    from demcore.yade.states import simulation_from_state
    from demcore.protocol import boundary

    out = tmp_path / "cell.npz"
    script = tmp_path / "scene.py"
    script.write_text(SCENE.format(bench=str(ROOT / "benchmarks"), out=str(out)))
    res = subprocess.run(["yade", "-n", "-x", "-j1", str(script)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    want = json.loads(res.stdout.split("STRESS", 1)[1].splitlines()[0])
    meta, states = load_fixture(out)
    st = states[0]
    assert meta["periodic"] and np.any(st["c_cellDist"] != 0)
    sim = simulation_from_state(meta, st)
    assert boundary.stress(sim, boundary.X) == pytest.approx(want[0], rel=1e-12)
    assert boundary.stress(sim, boundary.Z) == pytest.approx(want[1], rel=1e-12)
