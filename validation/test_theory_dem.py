"""The DEM against the theory of docs/model.md §9: the k0 a fully debonded sample ends at,
predicted from the sample's own skeleton by the case's theory stage (``theory = 'on'``,
:mod:`demcore.protocol.prediction`).

Cases: 13MB at 1 MPa, global model, k0_init 0.2 (below the attractor) and 0.7 (above), 200
grains with the test-speed settings of ``test_experiment`` (QUICK) and the servo's constant
gain: the packing of seed 0 that docs/theory.md §5 tabulates.

The stage measures the skeleton's constants on the DEM; this module measures each again by
its own route, then holds the predictions against the DEM:

- K0,NC, the virgin oedometric ratio of the skeleton without cement: the *untreated twin*
  (same seed and preparation, p_c = 0, modulus E_cem throughout) prepared here in memory and
  loaded from P to 12.5 P = P E_cem/E_u with the lateral walls fixed. For linear contacts
  only P/E matters (overlap/diameter ~ P/E), so this is the range of P/E that the softening
  from E_cem to E_u at constant P sweeps during the dissolution;
- K_el, the elastic ratio of the debonded skeleton: the stage takes it from a reload of the
  twin at the end of its virgin loading (the debonded sample's P/E); here a reload from
  0.8 P back to P of the case's own state after the dissolution (``NAME.final.npz``);
- the split at h, from the stored sample (``stresses.cement_release``).

Two predictions of theory.superposition, both with p = P_cem/P_conf = 0.01:

1. the attractor k0_attr = K_c p + K_t (1 - p) for a transfer between elastic (K_t = K_el)
   and virgin (K_t = K0,NC): the bracket must hold the DEM's final k0 for both k0_init;
2. the two-phase end value from the DEM's stresses after loading (step h), split contact by
   contact into what the cement holds and what the skeleton keeps:
   k0_final = (sigma^u_h + K_t sigma^b_v)/P with K_t = K0,NC. It keeps the memory of
   k0_init that the attractor (the limit of stiff bonds) drops.

Why the softening is a virgin loading (docs/theory.md): with the bonds removed at h,
softening the contacts by 12.5 at constant P and loading them by 12.5 at constant E end at
the same k0 within 0.003 with the total shear form and 0.015 lower with YADE's incremental
one; the untreated *material* (a sample prepared at E_u = 80 MPa, a different packing) has
K0,NC = 0.33-0.34 and is not this skeleton.
"""
import dataclasses

import numpy as np
import pytest

from demcore.experiment import load_state, run_case
from demcore.protocol import stresses
from demcore.protocol.params import make_case
from demcore.protocol.prediction import twin_params
from demcore.protocol.stages import case_name, prepare, sample_name
from demcore.engine.state import LATERAL, TOP
from theory.superposition import k0_attr, two_phase_k0_final_from_stresses
from validation.scenes import QUICK
from validation.tolerances import K0_PREDICTION, K_EL_REPEAT

K0_INITS = (0.2, 0.7)

TABLE = {  # docs/theory.md §5, "Measured: the DEM against this", seed 0
    0.2: dict(theory_k_c=1.526, theory_k_el=0.274, theory_k0_nc=0.424, k0_attractor_el=0.286,
              k0_attractor_nc=0.435, k0_theory_final_nc=0.410, final=0.402),
    0.7: dict(theory_k_c=1.526, theory_k_el=0.274, theory_k0_nc=0.424, k0_attractor_el=0.286,
              k0_attractor_nc=0.435, k0_theory_final_nc=0.447, final=0.420),
}


def case(k0, **extra):
    return make_case("13MB", 1e6, k0, model="global", **{**QUICK, "servo_law": "constant",
                                                          "theory": "on", **extra})


@pytest.fixture(scope="module")
def twin_ratio():
    """K0,NC by hand: the untreated twin prepared in memory to step g (which does not
    depend on k0_init), loaded with the lateral walls fixed from P to 12.5 P in four steps:
    d sigma_x / d sigma_z over the whole loading."""
    params = case(K0_INITS[0])
    twin = dataclasses.replace(params, model="constant", p_c_override=0.0, theory="off")
    oedo = prepare(twin, until="g").oedo
    walls = oedo.sim.walls
    start = walls.stress(LATERAL), walls.stress(TOP)
    ratio = params.young_cemented / params.young_untreated
    for factor in np.full(4, ratio ** 0.25):
        stresses.oedometric_ratio(oedo, factor)
    return (walls.stress(LATERAL) - start[0]) / (walls.stress(TOP) - start[1])


@pytest.fixture(scope="module", params=K0_INITS)
def measured(request, experiment_dir):
    """The case run with its theory stage, and the measurements made here by other routes."""
    k0 = request.param
    params = case(k0)
    ds = run_case(params, experiment_dir)
    h, _ = load_state(experiment_dir / f"{sample_name(params)}.sample.npz", params)
    shares = stresses.cement_release(h.sim, h.moduli()[0], params.young_untreated, params.mu)
    total, cement = stresses.love_stress(h.sim), stresses.love_stress(h.sim, *shares)
    sx, sz = float(ds.sigma_x[0]), float(ds.sigma_z[0])
    final, _ = load_state(experiment_dir / f"{case_name(params)}.final.npz", params)
    stresses.oedometric_ratio(final, 0.8)
    k_el_final, *_ = stresses.oedometric_ratio(final, 1.0 / 0.8)
    return dict(k0_init=k0, ds=ds, params=params, final=float(ds.k0[-1]),
                kept_x=sx * (1.0 - cement[0, 0] / total[0, 0]),
                cement_z=sz * cement[2, 2] / total[2, 2], k_el_final=k_el_final)


def test_the_stage_measures_the_twins_virgin_line(measured, twin_ratio, experiment_dir):
    """The stage's K0,NC is the twin's loading made by hand (the same procedure, so the
    same bits up to rounding), and its twin is one file for both k0_init."""
    ds = measured["ds"]
    assert float(ds.theory_k0_nc) == pytest.approx(twin_ratio, rel=1e-9)
    assert ds.attrs["twin_file"].startswith("twin_")
    assert (experiment_dir / ds.attrs["twin_file"]).exists()
    assert twin_params(measured["params"]).p_c == 0.0


def test_the_twins_elastic_ratio_is_the_debonded_skeletons(measured):
    """K_el of the twin at the end of its virgin loading (the P/E the dissolution ends at)
    against a reload of the case's own debonded state: two packings of one skeleton at the
    same P/E."""
    k_el = float(measured["ds"].theory_k_el)
    assert abs(k_el - measured["k_el_final"]) <= K_EL_REPEAT, (k_el, measured["k_el_final"])


def test_the_stage_splits_the_stresses_at_h(measured):
    """The stage's split of sigma_x and sigma_z at h is the one made here from the stored
    sample."""
    ds, m = measured["ds"], measured
    sx = float(ds.theory_sigma_x_h)
    assert sx - float(ds.theory_sigma_x_cement) == pytest.approx(m["kept_x"], rel=1e-9)
    assert float(ds.theory_sigma_z_cement) == pytest.approx(m["cement_z"], rel=1e-9)


def test_skeleton_ratios_are_ordered(measured):
    """An elastic reload of a frictional packing takes less lateral stress than a virgin
    loading, and both stay below 1 (isotropic) and above 0: 0 < K_el < K0,NC < 1."""
    ds = measured["ds"]
    assert 0.0 < float(ds.theory_k_el) < float(ds.theory_k0_nc) < 1.0


def test_attractor_brackets_the_final_k0(measured):
    """k0_attr(K_el) <= k0_final <= k0_attr(K0,NC) + tolerance, from below and above; the
    stage's attractors are theory.superposition's of its constants."""
    ds, m = measured["ds"], measured
    p = m["params"]
    lo, hi = (k0_attr(p_cem=p.p_cementation, p_conf=p.pressure, k_c=float(ds.theory_k_c),
                      k_t=float(k)) for k in (ds.theory_k_el, ds.theory_k0_nc))
    assert (float(ds.k0_attractor_el), float(ds.k0_attractor_nc)) == pytest.approx((lo, hi))
    assert lo - K0_PREDICTION <= m["final"] <= hi + K0_PREDICTION, (lo, m["final"], hi)


def test_two_phase_prediction_from_the_split_stresses(measured, twin_ratio):
    """(sigma^u_h + K0,NC sigma^b_v)/P from the split and the twin made here, against the
    DEM's k0 after full debonding; the stage's end value and the end of its curve are the
    same number."""
    ds, m = measured["ds"], measured
    pred = two_phase_k0_final_from_stresses(m["kept_x"], m["cement_z"], m["params"].pressure,
                                            twin_ratio)
    assert float(ds.k0_theory_final_nc) == pytest.approx(pred, rel=1e-9)
    assert float(ds.k0_theory_nc[-1]) == pytest.approx(pred, abs=1e-3)  # last bond, last step
    assert abs(pred - m["final"]) <= K0_PREDICTION, (pred, m["final"])


def test_the_stage_reproduces_the_table_of_theory_md(measured):
    """docs/theory.md §5 tabulates this case's constants and predictions: the stage gives
    each within the prediction's tolerance."""
    ds = measured["ds"]
    for name, value in TABLE[measured["k0_init"]].items():
        got = measured["final"] if name == "final" else float(ds[name])
        assert abs(got - value) <= K0_PREDICTION, (name, got, value)
