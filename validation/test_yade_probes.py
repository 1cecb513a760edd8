"""From YADE's own sample, debond's strength probes follow YADE's record of the same paths to
the chaos floor.

Physics checked: the probe paths of docs/strength.md (``demcore.protocol.probes.drive``):
``active`` (sigma_z held by the top servo, x and y moved outward at the constant strain rate
of the inertial number) and ``triaxial`` (sigma_x = sigma_y held by the lateral servos, z
shortened at that rate), from the state after h (xi = 0), between walls and in the periodic
cell: the rate rule, the held faces' servo with its speed limit of FOLLOW times the driven
rate, the records and the peak rule, with the contacts, bonds and the stiffness model
stepping under them.

Expected values: YADE 2023.02a driving the same paths from the same state with the same
rules (``benchmarks/yade_driver.py --probe=active,triaxial``: the driven walls at rate L0,
the cell's driven faces at the velocity gradient +-rate, the held faces on debond's servo
law; records ``validation/data/yade_probes_walls_300.json`` from
``yade_probes_walls_300.npz`` (13MB, 1 MPa, k0_init 0.7, 300 grains between walls, seed 0,
preset fast) and ``yade_probes_cell_500.json`` from ``yade_periodic_after_h_500.npz`` (the
same case, 500 grains in the cell, ``--cell-servo=debond``), whose format
``validation/data/README.md`` gives).

Tolerance: the chaos floor of this very state along the path, measured as
``benchmarks/yade_compare.py same`` does, by debond's runs from the same state with its most
connected grain moved along x by a tiny fraction of its radius: here the family
:data:`KICKS`, +-1e-12 (yade_compare's) and +-3e-13, +-3e-12 (a decade around it). The floor
at a record is the largest kicked run's difference there, and the floor *reached* by a record
its largest value up to it (chaos does not shrink: where a kicked difference crosses zero by
chance, the two codes' need not). Each record of sigma_x, sigma_y, sigma_z (over the branch's
sigma_z) and eps_v must lie within ``tolerances.yade``: max(1e-12, 10 x the floor reached),
the multiple of the state-for-state cross-check (``validation/tolerances.py``: two codes that
agree differ by chaos of the kicked runs' size; were the codes' difference a third Gaussian
draw of the same chaos as two kicks, it would exceed 10 times the larger of them with
probability 0.6 %, twice it with 13 %). A law change shows in the first records, where the
floor is 1e-13 to 1e-12 of sigma_z (the rate 1 % off: 1e-4, checked here).

Why six kicks and not yade_compare's two: a path breaks bonds and makes and loses contacts,
discrete events that a difference of 1e-10 can move by a step, and the stress jumps by the
event's size where one run has it a step before the other. Measured on the cell's triaxial
path: at its 12th record (eps_a 0.006, bonds breaking: 28 by the 11th record, 38 by the 12th)
the codes' difference jumps from 1.4e-10 to 2.9e-6 of sigma_z while the two +-1e-12 kicks'
jump to 5e-8 only (54 times less; they flip the event at the next record); of twelve tiny
kicks (1e-12, 3e-12, 3e-13 of the same grain's radius, 1e-12 of three other grains, both
signs) three jump by 3e-6 to 1.1e-5 at that record (one more by 4e-7), and the -3e-13 kick's
differences at records 12-14 are YADE's to two digits (2.9e-6, 6.6e-6, 1.0e-4): YADE's run is
one of debond's chaos draws, and two kicks had not drawn the flip. With the six the floor
samples such flips; the multiple is the harness's 10.

The peaks are the paths' results: K_a at the active path's peak and the triaxial's q_peak,
each within 10 x its own floor (the kicked runs' K_a, q_peak). The active peak rule takes a
new minimum of sigma_x only where it lies tol_pressure sigma_z below the last one, a
threshold, so curves that differ far inside their floor can pick another record: on the
walls YADE's curve dips 0.45 % of sigma_z below debond's at its 24th record and crosses the
threshold that debond's run does not (K_a 0.0362 against 0.0475); two of the six kicked runs
cross it too (0.0327, 0.0356), which is the floor of K_a there (0.015).

The record under YADE's PeriTriaxController (``--probe-servo=peritriax``) is a second one, of
another servo law (docs/yade_comparison.md: a strain rate (goal - stress) A / (dt k) from the
mean contact stiffness, filtered 0.75 r + 0.8 r_prev, which holds a moving face off its goal
by a lag proportional to the rate): it is not followed state for state; what is checked is that
law's documented lag against debond's servo on the same path.
"""
import dataclasses
import functools
import json
from pathlib import Path

import numpy as np
import pytest

from demcore.protocol import boundary
from demcore.protocol import probes
from demcore.protocol.params import CaseParams
from demcore.yade.cases import oedometer_from_yade
from demcore.yade.states import load_fixture
from validation import tolerances

DATA = Path(__file__).parent / "data"
RECORDS = {"walls": ("yade_probes_walls_300.npz", "yade_probes_walls_300.json"),
           "cell": ("yade_periodic_after_h_500.npz", "yade_probes_cell_500.json")}
PATHS = ("active", "triaxial")
#: the kicks of the floor [grain radius]: benchmarks/yade_compare.py's +-1e-12 and a decade
#: around it (the module's docstring)
KICKS = (1e-12, -1e-12, 3e-12, -3e-12, 3e-13, -3e-13)
QUANTITIES = ("sigma_x", "sigma_y", "sigma_z", "eps_v")
CASES = [(b, p) for b in RECORDS for p in PATHS]


def case_params(where, **changes):
    meta, _ = load_fixture(DATA / RECORDS[where][0])
    params = CaseParams.from_attrs(meta["params"])
    return dataclasses.replace(params, **changes) if changes else params


def yade(where, path, servo="debond"):
    """YADE's record of ``path`` (the driver's, trimmed: ``validation/data/README.md``)."""
    records = json.loads((DATA / RECORDS[where][1]).read_text())
    return records[path if where == "walls" else f"{path}_{servo}"]


def start(where, kick=0.0, **changes):
    """debond's oedometer from YADE's state after h, its most connected grain moved by
    ``kick`` of its radius."""
    params = case_params(where, **changes)
    oedo, _ = oedometer_from_yade(DATA / RECORDS[where][0], params)
    if kick:
        oedo.sim.kick(kick)
    return oedo


@functools.lru_cache(maxsize=None)
def followed(where, path):
    """debond's path from YADE's state: (as it is, then kicked by each of KICKS)."""
    return tuple(probes.drive(start(where, kick), path) for kick in (0.0, *KICKS))


def differences(where, path, quantity, planted=None):
    """(|debond - YADE|, the floor reached) per record of ``quantity`` over the records both
    codes have (stresses over the branch's sigma_z); ``planted``: a debond run to compare in
    place of debond's own (the floor stays that of debond's own run)."""
    y = yade(where, path)
    runs = followed(where, path)
    test = runs[0] if planted is None else planted
    n = min(len(y["curves"]["strain"]), len(test.curves["strain"]),
            *(len(r.curves["strain"]) for r in runs))
    scale = 1.0 if quantity == "eps_v" else y["sigma0"][2]
    ours = runs[0].curves[quantity][:n]
    diff = np.abs(test.curves[quantity][:n] - np.array(y["curves"][quantity][:n])) / scale
    floor = np.max([np.abs(r.curves[quantity][:n] - ours) / scale for r in runs[1:]], axis=0)
    return diff, np.maximum.accumulate(floor)


def peak_rule(path, curves, tol):
    """The record a path's peak rule picks (probes.drive) on recorded curves."""
    best = None
    for k in range(len(curves["strain"])):
        sx, sz = curves["sigma_x"][k], curves["sigma_z"][k]
        if path == "active":
            if best is None or sx < curves["sigma_x"][best] - tol:
                best = k
        elif best is None or sz - sx > curves["sigma_z"][best] - curves["sigma_x"][best]:
            best = k
    return best


@pytest.mark.parametrize("where,path", CASES)
def test_yades_record_follows_debonds_rules(where, path):
    """The driver's constants are the probes' own; its branch stresses are debond's reading
    of the state, so the strain rate and the record interval are debond's; the peak it
    recorded is the one debond's rule picks on its curve."""
    y, params = yade(where, path), case_params(where)
    assert (y["follow"], y["records_per_window"]) == (probes.FOLLOW, probes.RECORDS_PER_WINDOW)
    sim = start(where).sim
    sigma0 = [boundary.stress(sim, a) for a in (boundary.X, boundary.Y, boundary.Z)]
    np.testing.assert_allclose(y["sigma0"], sigma0, rtol=1e-12)
    np.testing.assert_allclose(y["box0"], boundary.extent(sim), rtol=1e-15)
    assert y["rate"] == pytest.approx(probes.strain_rate(params, np.array(sigma0)), rel=1e-12)
    ours = followed(where, path)[0]
    assert y["rate"] == pytest.approx(ours.rate, rel=1e-12)
    assert y["per_record"] == max(1, round(params.probe_window / probes.RECORDS_PER_WINDOW
                                           / (ours.rate * sim.dt)))
    tol = params.tol_pressure * y["sigma0"][2] if path == "active" else None
    assert peak_rule(path, y["curves"], tol) == y["best"]
    assert y["outcome"] == ours.outcome == "peak"


@pytest.mark.parametrize("where,path", CASES)
def test_debond_follows_yades_curve_to_the_chaos_floor(where, path):
    for quantity in QUANTITIES:
        diff, reached = differences(where, path, quantity)
        bound = np.array([tolerances.yade(quantity, f) for f in reached])
        worst = int(np.argmax(diff / bound))
        assert np.all(diff <= bound), (quantity, worst, diff[worst], reached[worst])
    assert len(diff) >= 0.5 * len(yade(where, path)["curves"]["strain"])


@pytest.mark.parametrize("where,path", CASES)
def test_the_peak_lies_within_its_floor(where, path):
    """K_a (active) or q_peak (triaxial) within 10 x the kicked runs' largest move of it."""
    runs = followed(where, path)
    value = [r.ratio if path == "active" else r.q_peak for r in runs]
    floor = max(abs(v - value[0]) for v in value[1:])
    y = yade(where, path)
    theirs = y["ratio"] if path == "active" else y["q_peak"]
    assert floor > 0, "no kick moved the peak: no floor to compare with"
    assert abs(value[0] - theirs) <= tolerances.CHAOS_FACTOR * floor, (value, theirs)


@pytest.mark.parametrize("where", RECORDS)
def test_a_rate_one_percent_off_is_seen(where):
    """The test sees a law change: the inertial number 1 % off moves the first records far
    beyond the bound (the floor there is 1e-12)."""
    params = case_params(where)
    window = params.probe_window / probes.RECORDS_PER_WINDOW
    planted = probes.drive(start(where, probe_inertial=1.01 * params.probe_inertial,
                                 probe_strain=3 * window), "triaxial")
    diff, reached = differences(where, "triaxial", "sigma_z", planted=planted)
    assert diff[0] > 1e4 * tolerances.yade("sigma_z", reached[0]), (diff[0], reached[0])


def test_peritriaxcontroller_holds_a_moving_face_off_its_goal():
    """YADE's own controller on the same cell and paths (the second record): the held
    face's stress lags its goal by more than tol_pressure on average (a rate (goal - stress)
    A / (dt k), filtered 0.75 r + 0.8 r_prev: a face that must keep moving needs a standing
    error), where debond's servo, on the same path, holds it within tol_pressure. Its
    settings as the driver states them: the held axes stress-controlled at the branch's
    stress, the driven ones at the driven rate, globUpdate 1."""
    params = case_params("cell")
    for path, held in (("active", 2), ("triaxial", 0)):
        y = yade("cell", path, "peritriax")
        t = y["triax"]
        driven = [a for a in range(3) if not t["stressMask"] & (1 << a)]
        assert driven == ([0, 1] if path == "active" else [2])
        np.testing.assert_allclose([t["maxStrainRate"][a] for a in driven], y["rate"],
                                   rtol=1e-12)
        assert t["goal"][held] == pytest.approx(-y["sigma0"][held], rel=1e-12)
        assert t["globUpdate"] == 1
        name = ("sigma_x", "sigma_y", "sigma_z")[held]
        theirs = np.array(y["curves"][name]) / y["sigma0"][held] - 1.0
        ours = followed("cell", path)[0].curves[name] / y["sigma0"][held] - 1.0
        assert np.mean(np.abs(theirs)) > params.tol_pressure > np.mean(np.abs(ours)), path
