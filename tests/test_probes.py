"""The probes stage of a case (demcore.experiment.probe_case) on the 60-grain YADE sample
between walls: asked for by probe_xi, resumable as a whole, refused where it cannot branch;
the envelope of a branch's circles, refused where their sigma_3 spread too little. The
physics of the probes is checked in validation/test_strength.py."""
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from demcore.errors import ParameterError, StateError
from demcore.experiment import branch_file, run_case
from demcore.protocol.events import Ended, Probed
from demcore.protocol.params import CaseParams
from demcore.protocol.probes import SIGMA_3_SPREAD, probe_set
from demcore.protocol.stages import case_name
from synthetic import _path
from theory.envelope import tangent_envelope

YADE_SAMPLE = Path(__file__).resolve().parents[1] / "validation" / "data" / "yade_after_h_60.npz"


def sample_case(**probes):
    params = CaseParams.from_attrs(json.loads(str(np.load(YADE_SAMPLE)["meta"]))["params"])
    return dataclasses.replace(params, **probes)


def test_probes_are_a_stage_a_case_asks_for(tmp_path):
    with pytest.raises(ParameterError, match="asks for no probes .*probe_xi"):
        run_case(sample_case(), tmp_path, until="probes", from_yade=YADE_SAMPLE)
    assert not list(tmp_path.iterdir())  # refused before anything is written


def test_a_probed_case_is_not_probed_again_and_its_branches_are_kept(tmp_path):
    """The branch at xi = 0.5 is the first snapshot at or past it; the probes' results
    stand in the results file; a second run computes nothing."""
    params = sample_case(probe_xi=(0.5,), probe_paths=("active",))
    seen = []
    ds = run_case(params, tmp_path, from_yade=YADE_SAMPLE, on_event=seen.append)
    first = int(np.argmax(ds["xi"].values >= 0.5))
    assert int(ds["probe_snapshot"].values[0]) == first
    assert ds["probe_branch_xi"].values[0] == ds["xi"].values[first]
    assert (tmp_path / branch_file(case_name(params), 0.5)).exists()
    assert [e.path for e in seen if isinstance(e, Probed)] == ["active"]
    assert ds.attrs["probe_status"] == "complete" and ds.attrs["probe_xi"] == "0.5"
    again = []
    run_case(params, tmp_path, from_yade=YADE_SAMPLE, on_event=again.append)
    assert again == [Ended("complete", str(tmp_path / f"{case_name(params)}.nc"), before=True)]


def test_a_case_dissolved_without_its_branch_is_refused_with_what_to_do(tmp_path):
    run_case(sample_case(), tmp_path, from_yade=YADE_SAMPLE)
    asked = sample_case(probe_xi=(0.5,), probe_paths=("active",))
    with pytest.raises(StateError, match=r"without keeping its state at xi = 0.5 .*Delete"):
        run_case(asked, tmp_path, from_yade=YADE_SAMPLE)


def test_debond_probe_probes_a_kept_state_and_refuses_what_it_cannot(tmp_path, capsys):
    """``debond probe NAME.nc --xi 0.5`` runs the paths asked from the branch the case kept
    and writes them beside it; a state not kept, a setting that would change the case and
    --xi on a state are refused at the door (exit 2), naming what to do."""
    from debond.cli import main

    params = sample_case(probe_xi=(0.5,), probe_paths=("active",))
    run_case(params, tmp_path, from_yade=YADE_SAMPLE)
    nc = tmp_path / f"{case_name(params)}.nc"
    assert main(["probe", str(nc), "--xi", "0.5", "--path", "active", "--quiet"]) == 0
    written = tmp_path / f"{case_name(params)}.branch_xi0.5.probe.nc"
    probed, kept = xr.load_dataset(written), xr.load_dataset(nc)
    assert probed["K_a"].values[0] == kept["K_a"].values[0]  # the same state, the same path
    assert "K_a" in capsys.readouterr().out
    for argv, words in (([str(nc), "--xi", "0.25"], "no state of .* at xi = 0.25"),
                        ([str(nc), "--xi", "0.5", "--set", "grains=3"], "grains cannot be set"),
                        ([str(written.with_name(branch_file(case_name(params), 0.5))),
                          "--xi", "0.5"], "is a state already")):
        assert main(["probe", *argv]) == 2
        assert re.search(words, capsys.readouterr().err), words


def circle(path, phi_deg, c, sigma_3):
    """The :class:`PathResult` of ``path`` failing on the envelope (phi' [deg], c [Pa]) at
    ``sigma_3`` [Pa]: sigma_1 = N sigma_3 + 2 c sqrt(N), N = tan^2(45 deg + phi'/2)."""
    n = math.tan(math.radians(45.0 + phi_deg / 2.0)) ** 2
    sigma_1 = n * sigma_3 + 2.0 * c * math.sqrt(n)
    return _path(path, sigma_1 / sigma_3, sigma_1, sigma_3)


def test_circles_of_one_sigma_3_fix_no_envelope():
    """The active and the triaxial circle at the branch's sigma_x, as at 10 MPa where the
    passive path does not peak (13BT from k0_init 0.7 at xi = 1 in the study): their common
    tangent exists, phi' = 70 deg with c = -9 MPa, and is refused with the numbers."""
    paths = {"active": _path("active", 0.349, 9.892e6, 3.456e6),
             "passive": dataclasses.replace(_path("passive", 1.36, 13.484e6, 9.907e6),
                                            outcome="no peak by eps = 0.15"),
             "triaxial": _path("triaxial", 3.07, 10.667e6, 3.479e6)}
    tangent = tangent_envelope([9.892e6, 10.667e6], [3.456e6, 3.479e6])
    assert math.degrees(tangent.phi) > 60.0 and tangent.c < -5e6  # what it would report
    probes = probe_set(paths)
    assert probes.envelope is None and probes.paths is paths
    assert probes.envelope_note == ("the circles' sigma_3 span 0.023 MPa, 0.7 % of their "
                                    "mean 3.47 MPa (an envelope needs 30 %): they fix no "
                                    "envelope")


@pytest.mark.parametrize("spread, kept", [(SIGMA_3_SPREAD * 0.95, False),
                                          (SIGMA_3_SPREAD * 1.05, True), (1.5, True)])
def test_an_envelope_needs_the_circles_sigma_3_to_spread(spread, kept):
    """Two circles on phi' = 38 deg, c = 40 kPa whose sigma_3 span ``spread`` times their
    mean (2 MPa): an envelope, the one they lie on, from SIGMA_3_SPREAD on, none below."""
    low, high = 2e6 * (1.0 - spread / 2.0), 2e6 * (1.0 + spread / 2.0)
    probes = probe_set({"active": circle("active", 38.0, 40e3, low),
                        "triaxial": circle("triaxial", 38.0, 40e3, high)})
    if kept:
        assert probes.envelope_note == ""
        assert math.degrees(probes.envelope.phi) == pytest.approx(38.0, rel=1e-9)
        assert probes.envelope.c == pytest.approx(40e3, rel=1e-6)
    else:
        assert probes.envelope is None and "they fix no envelope" in probes.envelope_note


def test_three_spread_circles_are_fitted():
    """Active, passive and triaxial circles of a 1 MPa branch (sigma_3 about 0.2, 1 and
    0.3 MPa) on one envelope: the least-squares fit gets it back."""
    probes = probe_set({path: circle(path, 40.0, 30e3, sigma_3) for path, sigma_3 in
                        (("active", 0.2e6), ("passive", 1.0e6), ("triaxial", 0.3e6))})
    assert probes.envelope.n == 3 and probes.envelope_note == ""
    assert math.degrees(probes.envelope.phi) == pytest.approx(40.0, rel=1e-9)
    assert probes.envelope.c == pytest.approx(30e3, rel=1e-6)
