"""Tests of the report's theory section (reports.theory): synthetic cases whose DEM path,
trackers and two-phase predictions are set by hand, so that each miss, curve distance,
implied K_t and mechanism is known beforehand; the summary's statistics are computed here
on their own (statistics.stdev); the report of a study with and without theory."""
import csv
import html
import statistics

import numpy as np
import pytest
import xarray as xr

from demcore.protocol.params import make_case
from demcore.results.prediction import PREDICTION, write_prediction
from reports.plot import read_run
from reports import report
from reports.theory import (BROKEN_SHARE, CEMENT_HELD, COORDINATION_DROP, MISS, compare,
                            evidence, k0_theory, mechanism, summary_line, summary_table,
                            theory_scatter, theory_table)
from synthetic import write_case

K_EL, K0_NC = 0.22, 0.34
CEMENT_X, CEMENT_Z = 0.85, 0.90
"""The synthetic constants: K_el, K0,NC [-]; the cement's share of sigma_x and of sigma_z
(over P) at h [-]."""
STEPS = 6


def theory_case(directory, params, final, *, shear=20, tension=5, dissolved=300, d_z=0.5,
                cement=(CEMENT_X, CEMENT_Z), bump=0.0):
    """A synthetic results file with theory: the DEM's k0 linear from k0_init to ``final``,
    the trackers' counts rising linearly to ``shear``, ``tension``, ``dissolved``, the
    coordination from 5 by ``d_z``, and the predictions of the end formula with K_EL, K0_NC
    and the cement's shares ``cement``; the theory curves linear from k0_init to each end
    value plus ``bump`` sin(pi xi). Returns (path, {'el': end, 'nc': end})."""
    k0_init, pressure = params.k0_init, params.pressure
    path = write_case(directory, params, steps=STEPS,
                      k0=lambda xi: k0_init + xi * (final - k0_init))
    ds = xr.load_dataset(path)
    ramp = np.linspace(0.0, 1.0, STEPS)
    for name, count in (("n_broken_shear", shear), ("n_broken_tension", tension),
                        ("n_broken_dissolution", dissolved),
                        ("n_broken_loading", shear + tension)):
        ds[name].values[:] = np.round(count * ramp)
    ds["coordination"].values[:] = 5.0 + d_z * ramp
    sigma_x = k0_init * pressure
    sx_c, sz_c = cement[0] * sigma_x, cement[1] * pressure
    ends = {tag: (sigma_x - sx_c + k * sz_c) / pressure for tag, k in (("el", K_EL),
                                                                      ("nc", K0_NC))}
    xi = ds["xi"].values
    made = dict(k_c=0.5, k0_nc=K0_NC, k_el=K_EL, sigma_x_h=sigma_x, sigma_z_h=pressure,
                sigma_x_cement=sx_c, sigma_z_cement=sz_c, stiffness_ratio=11.5,
                attractor_el=0.005 + 0.99 * K_EL, attractor_nc=0.005 + 0.99 * K0_NC,
                final_el=ends["el"], final_nc=ends["nc"], wall_time=1.0,
                **{f"curve_{tag}": k0_init + xi * (end - k0_init) + bump * np.sin(np.pi * xi)
                   for tag, end in ends.items()})
    assert {key for key, _, _ in PREDICTION.values()} == set(made)
    write_prediction(path, ds, made, key="synthetic", attrs={})
    return path, ends


def case(cementation="13MB", k0_init=0.7, **kwargs):
    return make_case(cementation, 1e6, k0_init, grains=150, **kwargs)


def end_value(k0_init, k_t, cement=(CEMENT_X, CEMENT_Z)):
    """The end formula at P = 1: (sigma_x,h - sigma^b_x + K_t sigma^b_z) / P."""
    return k0_init * (1 - cement[0]) + k_t * cement[1]


def test_a_miss_with_many_shear_breaks_is_named_and_a_close_one_is_not(tmp_path):
    """From 0.7 the end values are 0.303 (K_el) and 0.411 (K0,NC). A DEM final of 0.25 with
    300 of 400 bonds broken in shear misses the better (K_el) by -0.053, its implied K_t
    lies below K_el: 'bonds failed in shear' with the counts, shares, coordination, the
    cement's share and K_t; a final of 0.31 (within 0.02 of K_el) has no mechanism."""
    far, ends = theory_case(tmp_path, case(seed=0), 0.25, shear=300, tension=20,
                            dissolved=80, d_z=0.3, bump=0.01)
    near, _ = theory_case(tmp_path, case(seed=1), 0.31, shear=300, tension=20, dissolved=80)
    assert ends["el"] == pytest.approx(end_value(0.7, K_EL)) == pytest.approx(0.303)
    run = read_run(far)
    c, ev = compare(run), evidence(run)
    assert (c.final, c.miss_el, c.miss_nc) == pytest.approx(
        (0.25, 0.25 - ends["el"], 0.25 - ends["nc"]))
    assert c.better == "K_el" and c.best == pytest.approx(-0.053)
    assert c.in_bracket == "yes"  # 0.223-0.342
    # the curve's distance: the largest gap over the snapshots, computed here on its own
    xi = np.linspace(0, 1, STEPS)
    dem = 0.7 + xi * (0.25 - 0.7)
    theory_el = 0.7 + xi * (ends["el"] - 0.7) + 0.01 * np.sin(np.pi * xi)
    assert c.distance_el == pytest.approx(np.abs(dem - theory_el).max())
    assert (ev.shear, ev.tension, ev.dissolved, ev.gone) == (300, 20, 80, 400)
    assert ev.broken_share == pytest.approx(0.8) and ev.broken_share >= BROKEN_SHARE
    assert ev.d_coordination == pytest.approx(0.3) and ev.d_coordination > -COORDINATION_DROP
    assert ev.cement_share == pytest.approx(CEMENT_X)
    k_t = (0.25 - 0.7 * (1 - CEMENT_X)) / CEMENT_Z
    assert ev.k_t == pytest.approx(k_t) and k_t < K_EL
    text = mechanism(run)
    assert text.startswith("bonds failed in shear (DEM - end K_el -0.053): 300 of 400 bonds "
                           "(75 %) broke in shear, 20 (5 %) in tension, 80 (20 %) dissolved; "
                           "coordination +0.30; the cement held 85 % of sigma_x at h; "
                           f"K_t {k_t:.3f} (K_el 0.220, K0,NC 0.340)")
    assert abs(compare(read_run(near)).best) <= MISS and mechanism(read_run(near)) == "-"


@pytest.mark.parametrize("final, kwargs, name", [
    # the coordination falls by 0.4: a collapse, whatever else
    (0.25, dict(shear=300, dissolved=80, d_z=-0.4), "chain collapse"),
    # the cement held 10 % of sigma_x at h: its transfer cannot make a miss of 0.1
    (0.60, dict(cement=(0.10, 0.12)), "skeleton's own change"),
    # no cement held (as under the constant model), most bonds broke in shear
    (0.60, dict(cement=(0.0, 0.0), shear=300, dissolved=80), "bonds failed in shear"),
    # the implied K_t 0.27 lies between K_el and K0,NC (end values 0.303 and 0.411)
    (0.35, dict(shear=300, dissolved=80), "transfer between elastic and virgin"),
    # below K_el with few bonds broken
    (0.25, dict(shear=20, dissolved=300), "transfer stiffer than elastic"),
    # above K0,NC with few bonds broken
    (0.46, dict(shear=20, dissolved=300), "transfer softer than virgin"),
    # above K0,NC, most bonds broke in tension
    (0.46, dict(shear=10, tension=250, dissolved=100), "bonds failed in tension"),
])
def test_each_mechanism_is_named_by_its_rule(tmp_path, final, kwargs, name):
    path, ends = theory_case(tmp_path, case(), final, **kwargs)
    run = read_run(path)
    assert abs(compare(run).best) > MISS, (final, ends)
    assert mechanism(run).startswith(f"{name} (DEM - end "), mechanism(run)
    if kwargs.get("cement", (1, 1))[1] < CEMENT_HELD:  # K_t of a small sigma^b_z: none
        assert np.isnan(evidence(run).k_t) and "K_t - (K_el" in mechanism(run)
    if name == "skeleton's own change":
        assert evidence(run).cement_share < CEMENT_HELD


def sweep(directory):
    """Two cementations x two k0_init x seeds 0-1 with theory, and one case without: the
    DEM final and the misses against the end values of :func:`theory_case`."""
    finals = {("13MB", 0.7, 0): 0.25, ("13MB", 0.7, 1): 0.31, ("13MB", 0.2, 0): 0.33,
              ("13MB", 0.2, 1): 0.36, ("2T", 0.7, 0): 0.40, ("2T", 0.7, 1): 0.42,
              ("2T", 0.2, 0): 0.21, ("2T", 0.2, 1): 0.30}
    misses = {}
    for (cementation, k0_init, seed), final in finals.items():
        _, ends = theory_case(directory, case(cementation, k0_init, seed=seed), final,
                              shear=300 if final == 0.25 else 20)
        misses[cementation, k0_init, seed] = {tag: final - end for tag, end in ends.items()}
    write_case(directory, case("2MB", 0.7), steps=STEPS)  # theory off
    return misses


def test_the_summary_pools_the_misses_over_seeds(tmp_path):
    """The summary's n, mean, sd and largest |miss| per cementation and k0_init, against the
    same statistics computed here from the misses the synthetic cases were made with."""
    misses = sweep(tmp_path)
    runs = [read_run(p) for p in sorted(tmp_path.glob("*.nc"))]
    table = summary_table(runs)
    rows = {(row[0], row[1]): row for row in table.rows}
    groups = {("all", "-"): list(misses)}
    for key in misses:
        groups.setdefault(("cementation", key[0]), []).append(key)
        groups.setdefault(("k0_init", f"{key[1]:g}"), []).append(key)
    assert set(groups) <= set(rows) and ("model", "global") in rows
    assert ("variant", "base") not in rows  # one variant: no variant rows
    for group, members in groups.items():
        row = rows[group]
        assert row[2] == str(len(members))
        for offset, tag in ((3, "nc"), (6, "el")):
            values = [misses[k][tag] for k in members]
            expect = (statistics.mean(values), statistics.stdev(values),
                      max(abs(v) for v in values))
            assert [float(x) for x in row[offset:offset + 3]] == pytest.approx(expect,
                                                                               abs=1e-4)
    table = theory_table(runs)
    assert len(table.rows) == 8  # the case without theory has no row
    named = sum(min(abs(m["el"]), abs(m["nc"])) > MISS for m in misses.values())
    assert named == 3 and f"{named} of 8 rows miss by more than 0.02" in table.caption
    bracket = {row[0]: row[3] for row in table.rows}  # attractors 0.223-0.342
    assert bracket["2T, 1 MPa, k0 0.2, global, seed 0"] == "below by 0.013"
    assert bracket["2T, 1 MPa, k0 0.7, global, seed 1"] == "above by 0.078"
    assert bracket["2T, 1 MPa, k0 0.2, global, seed 1"] == "yes"


def test_the_report_has_a_theory_section(tmp_path, monkeypatch):
    """build_report on the sweep (its figures cut to the section's, for speed): the section's
    heading and sentence, both figures drawn (PNG and PDF), the two tables as CSV with units
    in their headers and the mechanism of each case that misses, none for the others."""
    assert {k0_theory, theory_scatter} <= set(report.FIGURES)
    monkeypatch.setattr(report, "FIGURES", (k0_theory, theory_scatter))
    misses = sweep(tmp_path)
    page = html.unescape(report.build_report(tmp_path).read_text())
    out = tmp_path / "report"
    assert '<h2 id="theory-section">The DEM against the two-phase theory</h2>' in page
    assert "8 of the study's 9 runs (cases x seeds) carry the two-phase theory" in page
    assert "within 0.02 of the end value with K_t = K0,NC in 3, with K_t = K_el in 2, of " \
        "the better of the two in 5, and inside the attractor bracket in 4" in page
    for name in ("k0_theory", "theory_scatter"):
        assert f'<figure id="{name}">' in page
        assert (out / f"{name}.png").stat().st_size > 0
        assert (out / f"{name}.pdf").read_bytes()[:4] == b"%PDF"
    section = page.index('id="theory-section"')
    assert section < page.index('<figure id="k0_theory">') < page.index('<table id="theory">')
    assert page.index('<table id="findings">') < section
    with open(out / "theory.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    header = list(rows[0])
    assert all(h.endswith("]") for h in header[1:-1] if h != "final in bracket"), header
    named = {row["case"]: row[f"mechanism (where |miss| > {MISS:g})"] for row in rows}
    within = {f"{c}, 1 MPa, k0 {k:g}, global, seed {s}" for (c, k, s), m in misses.items()
              if min(abs(m["el"]), abs(m["nc"])) <= MISS}
    assert {case for case, text in named.items() if text == "-"} == within
    assert named["13MB, 1 MPa, k0 0.7, global, seed 0"].startswith("bonds failed in shear")
    assert named["13MB, 1 MPa, k0 0.2, global, seed 1"].startswith(
        "transfer softer than virgin (DEM - end K0,NC +0.024)")
    assert named["2T, 1 MPa, k0 0.2, global, seed 1"].startswith(
        "transfer between elastic and virgin (DEM - end K0,NC -0.036)")
    assert (out / "theory_summary.csv").read_text().startswith("by,value,n (cases x seeds)")


def test_a_study_without_theory_says_theory_was_not_on(tmp_path):
    """No case with theory: both figures not drawn, both tables empty, each saying that no
    case ran with theory = "on" (the page's wording: tests/test_report.py)."""
    runs = [read_run(write_case(tmp_path, case(), steps=STEPS))]
    for draw in (k0_theory, theory_scatter):
        plot = draw(runs)
        assert plot.figure is None
        assert plot.caption.endswith('Not drawn: the study has no case run with theory = "on" '
                                     "(no case set it).")
    for table in (theory_table(runs), summary_table(runs)):
        assert table.rows == [] and 'no case of the study ran with theory = "on"' in table.caption
    assert summary_line(runs).startswith('Not measured: no case of the study ran with theory')
