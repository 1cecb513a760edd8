"""The theory stage of a case (``theory = 'on'``, demcore.protocol.prediction): where it
reads its constants, what it shares, and what it adds to the results file.

What is checked: the twin is one stored stage per skeleton, shared by the k0_init of a
cementation and pressure and named by the twin's own key; a case that ended without its
theory gets it added when asked again, its dissolution not run twice; the curve starts at
the DEM's k0 at h and ends at the end value; every variable added carries units and a long
name; the stiffness-loss coordinate follows the mean modulus; a case from a YADE state is
refused at the door. The physics (the predictions against the DEM) is in
validation/test_theory_dem.py.
"""
import dataclasses

import numpy as np
import pytest

from demcore.errors import ParameterError
from demcore.experiment import added_done, run_case
from demcore.protocol.events import Ended
from demcore.protocol.params import make_case
from demcore.protocol.prediction import stiffness_lost, twin_params, young_end
from demcore.protocol.stages import TWIN
from demcore.results.prediction import PREDICTION
from tests.test_pipeline import YADE_SAMPLE


def case(k0, **extra):
    return make_case("13MB", 1e6, k0, grains=60, preset="fast", **extra)


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("prediction")


def test_two_k0_init_share_one_twin_and_carry_their_predictions(out):
    first = run_case(case(0.7, theory="on"), out)
    second = run_case(case(0.5, theory="on"), out)
    twins = sorted(p.name for p in out.glob("*.twin.npz"))
    assert twins == [TWIN.file(twin_params(case(0.7)))]
    assert first.attrs["twin_file"] == second.attrs["twin_file"] == twins[0]
    assert float(first.theory_k0_nc) == float(second.theory_k0_nc)
    for ds in (first, second):
        for name in PREDICTION:
            assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
        assert ds.k0_theory_nc.dims == ("step",)
        # xi = 0: sigma_x / P at h; the last snapshot: the end value
        assert float(ds.k0_theory_nc[0]) == pytest.approx(
            float(ds.theory_sigma_x_h) / ds.attrs["pressure"])
        assert float(ds.k0_theory_nc[-1]) == pytest.approx(float(ds.k0_theory_final_nc))
        assert float(ds.k0_attractor_el) <= float(ds.k0_attractor_nc)
        assert added_done(case(ds.attrs["k0_init"], theory="on"), ds.attrs)


def test_a_case_ended_without_its_theory_gets_it_added_alone(out):
    plain = run_case(case(0.3), out)
    assert "theory_k0_nc" not in plain and not added_done(case(0.3, theory="on"), plain.attrs)
    seen = []
    ds = run_case(case(0.3, theory="on"), out, on_event=seen.append)
    ended = [e for e in seen if isinstance(e, Ended)]
    assert ended and not ended[0].before  # something ran: the theory, not the dissolution
    np.testing.assert_array_equal(ds.k0.values, plain.k0.values)
    assert ds.attrs["theory_status"] == "complete"
    again = []
    run_case(case(0.3, theory="on"), out, on_event=again.append)
    assert [e.before for e in again if isinstance(e, Ended)] == [True]


def test_the_stiffness_lost_follows_the_mean_modulus():
    """The two-phase model's xi: the share of the bond phase's stiffness lost, from the
    DEM's mean modulus; under `constant` (no modulus falls) the debonding factor."""
    params = case(0.7)
    e_cem, e_u = params.young_cemented, young_end(params)
    young = np.array([e_cem, 0.5 * (e_cem + e_u), e_u])
    np.testing.assert_allclose(stiffness_lost(young, [0.0, 0.3, 1.0], params), [0, 0.5, 1])
    constant = dataclasses.replace(params, model="constant")
    np.testing.assert_allclose(stiffness_lost(np.full(3, e_cem), [0.0, 0.3, 1.0], constant),
                               [0.0, 0.3, 1.0])


def test_a_case_from_a_yade_state_or_a_sample_elsewhere_with_theory_is_refused(tmp_path, out):
    with pytest.raises(ParameterError, match="theory = 'on'.*YADE state"):
        run_case(case(0.7, theory="on"), tmp_path, from_yade=YADE_SAMPLE)
    sample = next(out.glob("13MB_P1e+06_k0.7_*.sample.npz"))
    with pytest.raises(ParameterError, match="must lie in the output folder"):
        run_case(case(0.7, theory="on"), tmp_path, from_sample=sample)
    assert not list(tmp_path.iterdir())
