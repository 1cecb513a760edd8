"""Tests of demcore.protocol.params: the table of docs/model.md §5, presets, validation at the
door, attributes."""
import dataclasses
import functools
import math

import numpy as np
import pytest
from scipy import stats

from demcore.errors import ParameterError, StateError
from demcore.protocol.params import CEMENTATIONS, PRESETS, UM2, CaseParams, make_case
from demcore.protocol.stages import SAMPLE

FIELDS = [f.name for f in dataclasses.fields(CaseParams)]


def case(**overrides):
    return make_case("13MB", 1e6, 0.7, **overrides)


def test_cementation_table_is_model_md_section_5():
    expected = {  # name: (Em MPa, p_c %, m_log, s_log)
        "untreated": (80, 0, None, None), "2T": (300, 13, 6.79, 0.70),
        "2MB": (320, 88, 7.69, 0.60), "11BB": (760, 98, 8.01, 0.88),
        "13BT": (860, 100, 8.44, 0.92), "13MB": (1000, 100, 8.77, 0.73),
    }
    assert set(CEMENTATIONS) == set(expected)
    for name, (young, p_c, m_log, s_log) in expected.items():
        law = CEMENTATIONS[name]
        assert law.young == pytest.approx(young * 1e6)
        assert law.p_c == pytest.approx(p_c / 100)
        assert (law.m_log, law.s_log) == (m_log, s_log)


def test_paper_defaults_are_model_md_values():
    p = case()
    assert p.preset == "paper" and p.grains == 3000 and p.model == "global"
    assert p.mu == pytest.approx(0.364, abs=5e-4)
    assert (p.ks_ratio, p.alpha_b, p.alpha_t, p.density) == (0.25, 0.5, 0.5, 2650.0)
    assert (p.sigma_n, p.sigma_s, p.young_untreated) == (2.75e6, 6.6e6, 80e6)
    assert p.area_min == pytest.approx(100 * UM2) and p.area_max == pytest.approx(40000 * UM2)
    assert p.radius_range == pytest.approx((75e-6, 125e-6))
    assert (p.n_ic, p.growth_interval, p.growth_unbalanced, p.damping_ic) == (100, 200, 0.1, 0.001)
    assert (p.mu_ic, p.p_cementation_ratio, p.dt_factor) == (0.05, 0.01, 0.6)
    assert (p.tol_unbalanced, p.tol_pressure) == (0.01, 0.01)
    assert (p.check_interval, p.min_checks) == (500, 11)
    assert (p.servo_kp, p.vmax_top, p.vmax_lateral) == (1e-9, 5e-5, 2e-5)
    assert (p.dA_early, p.dA_late, p.dA_switch) == (0.02, 0.05, 0.95)
    assert (p.stiffness_interval, p.shear_form, p.gravity) == (100, "incremental", 9.81)
    assert p.wall_young is None and p.young_override is None and p.p_c_override is None


def test_script_preset_changes_only_its_values():
    paper, script = case(), make_case("13MB", 1e6, 0.7, preset="script")
    changed = {f for f in FIELDS if getattr(paper, f) != getattr(script, f)}
    assert changed == {"preset", "tol_unbalanced", "tol_pressure", "dA_late", "dA_switch",
                       "wall_approach", "equilibrium_cap", "min_checks", "area_sampling",
                       "local_preparation"}
    assert (script.tol_unbalanced, script.tol_pressure) == (0.015, 0.005)
    assert (script.dA_late, script.dA_switch) == (0.1, 0.9)
    assert set(PRESETS) == {"paper", "script", "fast"}


def test_fast_preset_changes_only_the_speed_knobs():
    """'fast' changes what benchmarks/time_vs_error.py found within the seed scatter: servo
    gain (and in the dissolution its scaling with the modulus), damping, dissolution
    increments, the number of equilibrium checks and the steps between them, the walls' speed
    limits, the servo's stiffness law (at 3000 grains: studies/check_interval.toml,
    studies/vmax.toml, studies/servo_stiffness*.toml)."""
    paper, fast = case(), make_case("13MB", 1e6, 0.7, preset="fast")
    changed = {f for f in FIELDS if getattr(paper, f) != getattr(fast, f)}
    assert changed == {"preset", "servo_kp", "damping", "dA_early", "dA_late", "min_checks",
                       "servo_scaling", "check_interval", "vmax_top", "vmax_lateral",
                       "servo_law"}


def test_override_wins_over_preset():
    p = make_case("2T", 1e5, 0.2, preset="script", tol_pressure=0.02, grains=500)
    assert (p.tol_pressure, p.tol_unbalanced, p.grains) == (0.02, 0.015, 500)


# One bad value (or more) per field: the test below checks that every field is covered.
BAD = {
    "cementation": ["mediun", 3], "pressure": [0.0, -1e6, 2e8, math.nan, "1e6"],
    "k0_init": [0.0, -0.5, 3.5, math.inf], "grains": [9, 10**7, 3000.5, True],
    "model": ["glob", None], "preset": ["papr"], "seed": [-1, 1.5],
    "young_override": [0.0, -1e9, 1e13], "p_c_override": [-0.1, 1.1],
    "young_untreated": [0.0], "ks_ratio": [-0.1, 1.5], "alpha_b": [-1.0], "alpha_t": [-1.0],
    "mu": [-0.1], "sigma_n": [-1.0], "sigma_s": [-1.0], "area_min": [0.0, -1e-10],
    "area_max": [0.0, 1.0], "density": [0.0], "r_mean": [0.0, -1e-4], "r_spread": [1.0, -0.1],
    "box_edge_3000": [0.0], "gravity": [-9.81], "wall_young": [0.0], "n_ic": [0, 2.5],
    "mu_ic": [-0.05], "growth_interval": [0], "growth_unbalanced": [0.0], "damping_ic": [1.0],
    "damping": [-0.1, 1.0], "p_cementation_ratio": [0.0, 1.5], "dt_factor": [0.0, 1.2, -0.6],
    "shear_form": ["totl"], "stiffness_interval": [0], "skin_factor": [0.0],
    "growth_skin_factor": [0.0, 11.0],
    "tol_unbalanced": [0.0, -0.01], "tol_pressure": [0.0, 1.0], "check_interval": [0],
    "min_checks": [0], "equilibrium_cap": [-1, 1.5], "wall_approach": ["placed", 1], "boundary": ["wall", "periodical", 1], "area_sampling": ["grids", 1], "local_preparation": ["cement", None], "servo_kp": [0.0], "servo_kp_d": [0.0, 1.5], "servo_scaling": ["stiffness", 1], "servo_law": ["stiff", 1], "servo_alpha": [0.0, 1.5], "vmax_top": [0.0], "vmax_lateral": [-2e-5],
    "dA_early": [0.0], "dA_late": [-0.05], "dA_switch": [1.5], "max_snapshots": [0],
    "threads": [0, 2.5, 10**5], "theory": ["yes", True, 1],
    "probe_xi": [[0.5, 0.2], [-0.1], [1.5], "x", [0.5, 0.5], 3, True, {"xi": 0}],
    "probe_paths": [["activ"], ["active", "active"], "triax"], "probe_inertial": [0.0, 0.1],
    "probe_strain": [0.0, 0.6], "probe_window": [0.0, 0.6],
}
BAD_CASES = [(name, value) for name, values in BAD.items() for value in values]


def test_every_field_has_a_bad_value_case():
    assert set(BAD) == set(FIELDS)


@pytest.mark.parametrize(("name", "value"), BAD_CASES, ids=[f"{n}={v!r}" for n, v in BAD_CASES])
def test_bad_value_refused_with_name_and_value(name, value):
    values = {"cementation": "13MB", "pressure": 1e6, "k0_init": 0.7, name: value}
    with pytest.raises(ParameterError) as info:
        CaseParams(**values)
    message = str(info.value)
    assert name in message
    assert repr(value) in message or repr(float(value)) in message


def test_range_message_gives_range_and_reason():
    with pytest.raises(ParameterError, match=r"0 < dt_factor <= 1 .*unstable.*critical step"):
        case(dt_factor=1.5)
    with pytest.raises(ParameterError, match=r"0 < k0_init <= 3 .*Rankine"):
        make_case("13MB", 1e6, 4.0)
    with pytest.raises(ParameterError, match=r"pressure = -1.0 Pa .*0 < pressure <= 1e\+08 Pa"):
        make_case("13MB", -1.0, 0.7)


def test_unknown_names_get_a_suggestion():
    with pytest.raises(ParameterError,
                       match=r"unknown parameter 'presure'; did you mean 'pressure'\?"):
        make_case("13MB", 1e6, 0.7, presure=1e5)
    with pytest.raises(ParameterError, match=r"unknown cementation '13M'; expected one of .*"
                                             r"'untreated'.*did you mean '13MB'\?"):
        make_case("13M", 1e6, 0.7)
    with pytest.raises(ParameterError, match=r"unknown preset 'papr'.*did you mean 'paper'\?"):
        make_case("13MB", 1e6, 0.7, preset="papr")


def test_an_unknown_parameter_points_to_the_list():
    with pytest.raises(ParameterError, match=r"^unknown parameter 'xyz'; see debond params$"):
        make_case("13MB", 1e6, 0.7, xyz=1)
    with pytest.raises(ParameterError, match=r"did you mean 'pressure'\?; see debond params$"):
        make_case("13MB", 1e6, 0.7, presure=1e5)


@pytest.mark.parametrize("setting, why", [
    ({"wall_young": 2e9}, "with boundary = 'periodic' there are no walls"),
    ({"gravity": 0.0}, "a periodic cell has no gravity"),
    ({"gravity": 20.0}, "a periodic cell has no gravity")])
def test_a_periodic_cell_refuses_what_cannot_act_in_it(setting, why):
    """wall_young and gravity act on no cell: set with boundary periodic they would be
    recorded, and name other files, for the same bits; they are refused, saying why."""
    with pytest.raises(ParameterError, match=why):
        case(grains=200, boundary="periodic", **setting)
    case(grains=200, **setting)  # with the walls they act
    assert case(grains=200, boundary="periodic", gravity=9.81).wall_young is None


def test_a_factor_of_a_non_si_scale_names_it_as_its_units():
    units = {f.name: f.metadata["units"] for f in dataclasses.fields(CaseParams)}
    assert units["vmax_top"] == units["vmax_lateral"] == "R_mean/dt"
    assert units["skin_factor"] == units["growth_skin_factor"] == "r_mean"
    with pytest.raises(ParameterError, match=r"0 < vmax_top <= 1 R_mean/dt"):
        case(vmax_top=2.0)


@pytest.mark.parametrize(("overrides", "match"), [
    ({"area_min": 2e-8, "area_max": 1e-8}, "must be below area_max"),
    ({"area_min": 5e-7, "area_max": 1e-6}, "bond-area law"),
    ({"box_edge_3000": 2.0e-3}, "solid fraction"),
    ({"r_mean": 120e-6}, "solid fraction"),
], ids=["area-order", "area-bounds-off-law", "box-too-small", "grains-too-big"])
def test_inconsistent_fields_refused(overrides, match):
    with pytest.raises(ParameterError, match=match):
        case(**overrides)


def test_untreated_cannot_be_given_bonds():
    with pytest.raises(ParameterError, match="p_c_override = 0.5 with cementation 'untreated'"):
        make_case("untreated", 1e6, 0.7, p_c_override=0.5)
    assert make_case("untreated", 1e6, 0.7, p_c_override=0.0).p_c == 0.0


def test_numbers_are_coerced_and_record_is_frozen():
    p = make_case("2T", 100000, 1, grains=np.int64(1600), seed=np.int64(7))
    assert type(p.pressure) is float and type(p.k0_init) is float
    assert type(p.grains) is int and type(p.seed) is int
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.pressure = 2e6


def test_derived_values():
    p = case()
    assert p.young_cemented == 1000e6 and p.p_c == 1.0
    assert case(young_override=5e8, p_c_override=0.5).young_cemented == 5e8
    assert case(young_override=5e8, p_c_override=0.5).p_c == 0.5
    assert make_case("untreated", 1e6, 0.7, young_untreated=90e6).young_cemented == 90e6
    assert p.box_edge == pytest.approx(2.8e-3)
    assert case(grains=24000).box_edge == pytest.approx(5.6e-3)
    assert p.p_cementation == pytest.approx(1e4)
    assert p.skin == pytest.approx(10e-6)


def test_dA_schedule_paper_and_script():
    paper, script = case(), make_case("13MB", 1e6, 0.7, preset="script")
    unit = math.exp(8.77) * 1e-12  # e^{m_log} um^2 in m^2
    assert paper.dA_schedule(0.0) == pytest.approx(0.02 * unit)
    assert paper.dA_schedule(0.949) == pytest.approx(0.02 * unit)
    assert paper.dA_schedule(0.95) == pytest.approx(0.05 * unit)
    assert script.dA_schedule(0.89) == pytest.approx(0.02 * unit)
    assert script.dA_schedule(0.90) == pytest.approx(0.1 * unit)
    with pytest.raises(ParameterError, match="fraction_broken"):
        paper.dA_schedule(1.5)
    with pytest.raises(StateError, match="untreated"):
        make_case("untreated", 1e6, 0.7).dA_schedule(0.0)


@pytest.mark.parametrize("name", ["2T", "11BB", "13MB"])
def test_bond_areas_follow_the_truncated_lognormal(name):
    p = make_case(name, 1e6, 0.7)
    areas = p.sample_bond_areas(np.random.default_rng(3), 4000)
    assert areas.shape == (4000,)
    assert areas.min() >= p.area_min and areas.max() <= p.area_max
    # independent law: ln(A / um^2) ~ normal(m_log, s_log) truncated to the log-bounds
    law = CEMENTATIONS[name]
    lo, hi = ((np.log(b / UM2) - law.m_log) / law.s_log for b in (p.area_min, p.area_max))
    reference = stats.truncnorm(lo, hi, loc=law.m_log, scale=law.s_log)
    assert stats.kstest(np.log(areas / UM2), reference.cdf).pvalue > 1e-3
    again = p.sample_bond_areas(np.random.default_rng(3), 4000)
    np.testing.assert_array_equal(areas, again)


@pytest.mark.parametrize("name", ["2T", "13MB"])
def test_the_scripts_grid_of_bond_areas_follows_the_same_law(name):
    """area_sampling 'grid' (the authors' script): each surface is one of 20 000 evenly spaced
    values of [100, 40 000] um^2, drawn with the law's density there; the spacing (2 um^2) is
    far below the law's width, so the draws follow the truncated lognormal (the same KS test
    as above)."""
    p = make_case(name, 1e6, 0.7, area_sampling="grid")
    areas = p.sample_bond_areas(np.random.default_rng(4), 4000) / UM2
    step = (40000 - 100) / 19999
    k = (areas - 100) / step
    np.testing.assert_allclose(k, np.round(k), atol=1e-6)
    assert areas.min() >= 100 - 1e-9 and areas.max() <= 40000 + 1e-9
    law = CEMENTATIONS[name]
    lo, hi = ((np.log(b) - law.m_log) / law.s_log for b in (100, 40000))
    reference = stats.truncnorm(lo, hi, loc=law.m_log, scale=law.s_log)
    assert stats.kstest(np.log(areas), reference.cdf).pvalue > 1e-3


def test_the_scripts_local_model_is_made_and_stays_at_the_untreated_modulus():
    """local_preparation 'untreated' (the authors' script, docs/model.md §5 end): a local-model
    sample is made at E_u and its softening is floored at E_u, so its E_cem is E_u; the other
    models and the paper's reading keep the table's modulus."""
    local = dict(model="local", local_preparation="untreated")
    assert make_case("13MB", 1e5, 0.7, **local).young_cemented == 80e6
    assert make_case("13MB", 1e5, 0.7, **local, young_override=5e8).young_cemented == 80e6
    assert make_case("13MB", 1e5, 0.7, model="local").young_cemented == 1e9
    assert make_case("13MB", 1e5, 0.7, local_preparation="untreated").young_cemented == 1e9
    assert make_case("2T", 1e5, 0.7, preset="script", model="local").young_cemented == 80e6


def test_untreated_has_no_bond_area():
    p = make_case("untreated", 1e6, 0.7)
    np.testing.assert_array_equal(p.sample_bond_areas(np.random.default_rng(0), 5), np.zeros(5))


@pytest.mark.parametrize("overrides", [{}, {"young_override": 1e9, "p_c_override": 0.5,
                                            "wall_young": 2e9, "seed": 12, "preset": "script"}],
                         ids=["defaults", "overrides"])
def test_attrs_round_trip(overrides):
    preset = overrides.pop("preset", "paper")
    p = make_case("11BB", 1e5, 0.2, preset=preset, **overrides)
    attrs = p.to_attrs()
    assert set(attrs) == set(FIELDS)
    assert all(type(v) in (str, int, float) for v in attrs.values())
    if p.young_override is None:
        assert attrs["young_override"] == "none"
    numpy_attrs = {k: (np.float64(v) if type(v) is float else np.int64(v) if type(v) is int else v)
                   for k, v in attrs.items()}
    assert CaseParams.from_attrs({**numpy_attrs, "title": "ignored"}) == p


def test_from_attrs_names_missing_parameters():
    attrs = case().to_attrs()
    del attrs["sigma_n"]
    with pytest.raises(ParameterError, match="sigma_n"):
        CaseParams.from_attrs(attrs)


def test_a_file_older_than_a_parameter_reads_with_the_value_it_meant():
    """Files written before servo_scaling existed (results, samples, YADE states) meant a
    fixed servo gain: from_attrs fills that in; any other missing parameter is refused."""
    attrs = make_case("13MB", 1e6, 0.7, preset="fast", servo_scaling="modulus").to_attrs()
    del attrs["servo_scaling"]
    assert CaseParams.from_attrs(attrs).servo_scaling == "fixed"
    del attrs["servo_kp"]
    with pytest.raises(ParameterError, match=r"lack the parameters \['servo_kp'\]"):
        CaseParams.from_attrs(attrs)


def test_a_sample_older_than_a_parameter_matches_the_case_it_was_made_for():
    """check_sample compares a prepared sample's stored parameters with the case's: one the
    sample lacks (added after it was written) counts at the value such files meant, so a
    sample made before servo_kp_d existed still matches a case without it, and one made
    before growth_skin_factor (0.1 then) matches 0.1 and differs from 0.8, naming it."""
    p = make_case("2T", 1e6, 0.7, grains=60, preset="fast")
    stored = p.to_attrs()
    del stored["servo_kp_d"], stored["growth_skin_factor"]
    differs = functools.partial(SAMPLE.first_difference, attrs=stored, allowed=("model",))
    assert differs(make_case("2T", 1e6, 0.7, grains=60, preset="fast",
                             growth_skin_factor=0.1)) is None
    assert differs(p) == ("growth_skin_factor", 0.1, 0.8)
    assert differs(make_case("2T", 1e6, 0.7, grains=60, preset="fast", servo_kp_d=1e-7,
                             servo_law="constant", growth_skin_factor=0.1)) == (
        "servo_kp_d", "none", 1e-7)


def test_step_d_gain_is_refused_with_the_stiffness_law():
    with pytest.raises(ParameterError, match="servo_kp_d .* constant servo law"):
        make_case("2T", 1e6, 0.7, preset="fast", servo_kp_d=1e-7)
    assert make_case("2T", 1e6, 0.7, preset="fast", servo_kp_d=1e-7,
                     servo_law="constant").servo_kp_d == 1e-7
