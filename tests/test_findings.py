"""Tests of reports.findings: each verdict on synthetic runs built to satisfy or break it, on
one seed and over seeds (the mean over the seeds with its Student-t 95 % interval, and the
bar's rule)."""
import math
import re

import numpy as np
import pytest
import xarray as xr

from demcore.protocol.params import CEMENTATIONS
from demcore.results.store import BASE
from reports.cases import Run
from reports.findings import (BARELY, MOVES, NOT_IN_STUDY, STAYS, Bar, estimate,
                              findings_table)

T_975_2 = 4.303
"""The Student-t quantile t(0.975, 2): the 95 % interval of a mean over three seeds."""


def run(cementation="13MB", pressure=1e6, k0_init=0.7, model="global", variant=BASE,
        k0=(0.7, 0.4), coordination=(5.0, 5.5), surface=1e-9, p_c=1.0, made=100, left=90,
        seed=0):
    n = len(k0)
    data = xr.Dataset(
        {"k0": ("step", np.asarray(k0, float)),
         "coordination": ("step", np.linspace(*coordination, n)),
         "dissolved_surface": ("step", np.linspace(0.0, surface, n)),
         "status": ((), "complete"), "p_c": ((), p_c),
         "prep_n_bond_cementation": ((), made), "prep_n_bond_after_h": ((), left)})
    coords = dict(cementation=cementation, pressure=pressure, k0_init=k0_init, model=model,
                  seed=seed, variant=variant)
    return Run(coords, data)


def test_window_counts_every_global_case():
    rows = findings_table([run(k0=(0.7, 0.40)), run(k0_init=0.2, k0=(0.2, 0.30))]).rows
    assert rows[0][2] == "yes" and rows[0][1].startswith("2 of 2")
    rows = findings_table([run(k0=(0.7, 0.40)), run(k0_init=0.2, k0=(0.2, 0.22))]).rows
    assert rows[0][2].startswith("no") and "0.220" in rows[0][1]


def test_constant_modulus_two_mechanisms():
    ok = [run(model="constant", k0_init=0.2, k0=(0.2, 0.3)),
          run(model="constant", k0_init=0.7, k0=(0.7, 0.72))]
    assert findings_table(ok).rows[1][2].startswith("yes")
    flat = [run(model="constant", k0_init=0.2, k0=(0.2, 0.22)), ok[1]]
    assert findings_table(flat).rows[1][2].startswith("no")
    assert findings_table(ok[:1]).rows[1][2] == NOT_IN_STUDY


def test_p_c_light_preparation_coordination_duration():
    p_c = [run("11BB", 1e5, 0.2, p_c=0.98, k0=(0.2, 0.39)),
           run("11BB", 1e5, 0.2, variant="p_c_override=0.5", p_c=0.5, k0=(0.2, 0.41))]
    light = [run("2T", k0=(0.7, 0.45)), run("13MB", k0=(0.7, 0.40))]
    loss = [run("2T", 1e7, 0.2, k0=(0.2, 0.3), made=100, left=10)]
    rising = [run(pressure=p, coordination=(c, c + 0.5)) for p, c in ((1e5, 4.5), (1e7, 6.0))]
    slow = [run(c, surface=CEMENTATIONS[c].young * 1e-18) for c in ("2T", "11BB", "13MB")]
    rows = findings_table(p_c + light + loss + rising + slow).rows
    assert [r[2].split()[0] for r in rows[2:]] == ["yes"] * 5, rows
    swapped = [run(c, surface=s) for c, s in zip(list(CEMENTATIONS)[1:], (1, 2, 3, 5, 4))]
    assert findings_table(swapped).rows[6][2].startswith("yes")  # rank correlation 0.9
    fast = [run(c, surface=1e-3 / CEMENTATIONS[c].young) for c in ("2T", "11BB", "13MB")]
    assert findings_table(fast).rows[6][2].startswith("no")
    assert findings_table([run("2T", 1e7, 0.2, made=100, left=80)]).rows[4][2].startswith("no")


def test_preparation_loss_read_from_an_out_of_reach_stop():
    """A light case whose step h stopped (k0_init out of reach: a physical outcome recorded
    with its numbers in sweep_status.json) counts with the bonds its fields name."""
    entry = {"state": "stopped", "stopped": "k0_init out of reach", "variant": "base",
             "cementation": "2T", "pressure": 1e7, "k0_init": 0.2, "model": "global",
             "fields": {"phase": "h", "n_bond_intact": 12, "n_bond_f": 400}}
    rows = findings_table([], {"2T_P1e+07_k0.2_global_N200_s0_fast_x": entry}).rows
    assert "97 %" in rows[4][1] and rows[4][2].startswith("yes")
    other = dict(entry, pressure=1e6)
    assert findings_table([], {"x": other}).rows[4][2] == NOT_IN_STUDY


def test_one_seed_gives_n_1_and_no_interval():
    rows = findings_table([run(k0=(0.7, 0.40)), run(k0_init=0.2, k0=(0.2, 0.30))]).rows
    assert rows[0][3:] == ("1", "2 of 2", "-")
    assert rows[1][2] == NOT_IN_STUDY and rows[1][3:] == ("-", "-", "-")


def interval(samples):
    """Mean and 95 % half-width over three seeds, computed here: numpy and t(0.975, 2)."""
    v = np.asarray(samples, float)
    assert v.size == 3
    return v.mean(), T_975_2 * v.std(ddof=1) / math.sqrt(v.size)


def said(text, name):
    """(mean, half-width) that the measured text gives for ``name``: 'NAME: MEAN +- HALF'
    (or 'MEAN % +- HALF %')."""
    match = re.search(re.escape(name) + r": ([+-]?[\d.]+)(?: %)? \+- ([\d.]+)", text)
    assert match, (name, text)
    return float(match[1]), float(match[2])


def test_estimate_is_the_mean_with_its_student_t_interval():
    samples = [0.052, 0.047, 0.051]
    mean, half = interval(samples)
    est = estimate(samples)
    assert est.n == 3 and est.mean == pytest.approx(mean)
    assert est.half == pytest.approx(half, rel=1e-3)
    assert est.interval() == f"{mean - half:.3f} to {mean + half:.3f}"
    one = estimate([0.3])
    assert one.n == 1 and one.mean == 0.3 and math.isnan(one.half) and one.interval() == "-"


def test_the_bar_rule_half_width_at_most_the_bar_width():
    """w: a closed bar's width (the window 0.179, 'stays put' 2 STAYS, a spread in [0, BARELY],
    a rank correlation in [0.9, 1]), an open one's edge from zero ('evolves': MOVES), a
    sign's estimate; the bar holds when the mean is inside and h <= w."""
    window = Bar(0.25, 0.3 / 0.7)
    assert window.width(0.3) == pytest.approx(0.3 / 0.7 - 0.25)
    assert Bar(-STAYS, STAYS, strict=True).width(0.0) == pytest.approx(2 * STAYS)
    assert Bar(hi=BARELY, bound=(0.0, math.inf)).width(0.01) == BARELY
    assert Bar(lo=MOVES, strict=True).width(0.3) == MOVES
    assert Bar(lo=0.0, strict=True).width(0.03) == 0.03
    assert Bar(lo=0.9, bound=(-1.0, 1.0)).width(0.95) == pytest.approx(0.1)
    est = estimate([0.30, 0.31, 0.32])
    assert window.holds(est) and window.holds(est._replace(half=0.178))
    assert not window.holds(est._replace(half=0.18)) and window.wide(est._replace(half=0.18))
    assert not window.holds(est._replace(mean=0.44, half=0.0))
    sign = Bar(lo=0.0, strict=True)
    assert sign.holds(est._replace(mean=0.03, half=0.029))
    assert not sign.holds(est._replace(mean=0.03, half=0.031))
    assert sign.holds(est._replace(n=1, mean=0.03, half=math.nan))  # one seed: inside


def light_runs(differences):
    """2T and 13MB at 1 MPa from 0.7, one pair per seed, 2T's final k0 above 13MB's by
    ``differences[seed]``."""
    return [r for seed, d in enumerate(differences)
            for r in (run("2T", k0=(0.7, 0.40 + d), seed=seed),
                      run("13MB", k0=(0.7, 0.40), seed=seed))]


def test_light_over_three_seeds():
    """+0.05 with a small scatter holds; +0.01 with a wide interval does not; +0.05 positive
    in every seed but with a 95 % interval reaching across zero does not either."""
    small = [0.052, 0.047, 0.051]
    row = findings_table(light_runs(small)).rows[3]
    assert row[2].startswith("yes") and row[3:] == ("3", "1.0 of 1", "1.0 to 1.0"), row
    mean, half = interval(small)
    assert said(row[1], "1 MPa, k0_init 0.7") == pytest.approx((mean, half), abs=6e-4)
    assert "per seed, 1, 1, 1 of the 1 groups" in row[1]

    wide = [0.08, -0.05, 0.0]
    row = findings_table(light_runs(wide)).rows[3]
    mean, half = interval(wide)
    assert mean == pytest.approx(0.01) and half > mean
    assert row[2].startswith("no") and "(interval too wide)" in row[1], row
    assert said(row[1], "1 MPa, k0_init 0.7") == pytest.approx((mean, half), abs=6e-4)
    count, count_half = interval([1, 0, 0])  # positive in seed 0 only
    assert row[3:] == ("3", "0.3 of 1",
                       f"{count - count_half:.1f} to {count + count_half:.1f}"), row

    scattered = [0.02, 0.03, 0.10]
    mean, half = interval(scattered)
    assert half > mean > 0
    row = findings_table(light_runs(scattered)).rows[3]
    assert row[2].startswith("no") and "per seed, 1, 1, 1 of the 1 groups" in row[1], row


def test_window_over_three_seeds_counts_per_seed_and_judges_each_case_mean():
    inside = [run(k0=(0.7, k), seed=s) for s, k in enumerate((0.40, 0.41, 0.42))]
    edge = [run("2T", k0_init=0.2, k0=(0.2, k), seed=s) for s, k in enumerate((0.42, 0.43, 0.45))]
    row = findings_table(inside + edge).rows[0]
    assert row[2].startswith("no") and "per seed, 2, 1, 1 of the 2 cases" in row[1], row
    count, count_half = interval([2, 1, 1])
    assert row[3:] == ("3", "1.3 of 2", f"{count - count_half:.1f} to {count + count_half:.1f}")
    assert "1 of 2 hold by the rule" in row[1]
    mean, half = interval([0.42, 0.43, 0.45])
    assert said(row[1].split("outside: ")[1], "2T, 1 MPa, k0 0.2, global") == pytest.approx(
        (mean, half), abs=6e-4)
    back = [run("2T", k0_init=0.2, k0=(0.2, k), seed=s) for s, k in enumerate((0.38, 0.40, 0.42))]
    row = findings_table(inside + back).rows[0]
    assert row[2].startswith("yes") and row[3:5] == ("3", "2.0 of 2"), row


def test_a_case_with_one_seed_so_far_is_judged_on_it():
    """A sweep still running: one case has seeds 0-2, another seed 0 only; the per-seed count
    is over the case that every seed holds, and the other is judged on its one sample."""
    three = [run(k0=(0.7, k), seed=s) for s, k in enumerate((0.40, 0.41, 0.42))]
    row = findings_table(three + [run("2T", k0=(0.7, 0.30))]).rows[0]
    assert row[2].startswith("yes") and row[3:5] == ("3 (1-3 a case)", "1.0 of 1"), row
    assert "(1 judged on their one seed)" in row[1]
    row = findings_table(three + [run("2T", k0=(0.7, 0.45))]).rows[0]
    assert row[2].startswith("no") and "2T, 1 MPa, k0 0.7, global: 0.450 (one seed)" in row[1]


def constant_runs(rises, stays):
    """Constant-modulus 13MB at 1 MPa, one case from 0.2 rising by ``rises[seed]`` and one
    from 0.7 changing by ``stays[seed]``."""
    return [r for seed, (up, still) in enumerate(zip(rises, stays))
            for r in (run(model="constant", k0_init=0.2, k0=(0.2, 0.2 + up), seed=seed),
                      run(model="constant", k0_init=0.7, k0=(0.7, 0.7 + still), seed=seed))]


def test_constant_modulus_over_three_seeds():
    row = findings_table(constant_runs((0.06, 0.07, 0.065), (0.0, 0.01, -0.01))).rows[1]
    assert row[2].startswith("yes") and row[3:5] == ("3", "0.2: 1.0 of 1; 0.7: 1.0 of 1"), row
    # up by more than MOVES in every seed, but the interval reaches below no change
    rises = (0.052, 0.2, 0.06)
    mean, half = interval(rises)
    assert mean > MOVES and half > MOVES
    row = findings_table(constant_runs(rises, (0.0, 0.01, -0.01))).rows[1]
    assert row[2].startswith("no") and "interval too wide: 13MB" in row[1], row
    row = findings_table(constant_runs((0.06, 0.07, 0.065), (0.11, 0.12, 0.13))).rows[1]
    assert row[2].startswith("no") and "outside: 13MB, 1 MPa, k0 0.7, constant" in row[1]


def p_c_runs(spreads):
    return [r for seed, d in enumerate(spreads)
            for r in (run("11BB", 1e5, 0.2, p_c=0.98, k0=(0.2, 0.39), seed=seed),
                      run("11BB", 1e5, 0.2, variant="p_c_override=0.5", p_c=0.5,
                          k0=(0.2, 0.39 + d), seed=seed))]


def test_p_c_over_three_seeds():
    small = (0.01, 0.02, 0.015)
    row = findings_table(p_c_runs(small)).rows[2]
    assert row[2].startswith("yes") and row[3] == "3", row
    assert said(row[1], "k0_init 0.2") == pytest.approx(interval(small), abs=6e-4)
    row = findings_table(p_c_runs((0.04, 0.06, 0.07))).rows[2]  # mean 0.057 > BARELY
    assert row[2].startswith("no") and "(outside)" in row[1], row


def duration_runs(orders):
    """The five cementations at 1 MPa, one set per seed, their dissolved surface ranked by
    ``orders[seed]`` (1-5 in the order of CEMENTATIONS: 1-5 is E_cem's order)."""
    names = list(CEMENTATIONS)[1:]
    return [run(c, surface=s, seed=seed) for seed, order in enumerate(orders)
            for c, s in zip(names, order)]


def test_duration_over_three_seeds():
    ranked, swapped = (1, 2, 3, 4, 5), (1, 2, 3, 5, 4)  # rank correlation 1.0, 0.9
    row = findings_table(duration_runs([ranked] * 3)).rows[6]
    assert row[2].startswith("yes") and row[3:] == ("3", "1.00", "1.00 to 1.00"), row
    mean, half = interval([1.0, 0.9, 1.0])
    assert half > 0.1  # the bar [0.9, 1] is 0.1 wide: one swap in three seeds is too wide
    row = findings_table(duration_runs([ranked, swapped, ranked])).rows[6]
    assert row[2].startswith("no"), row
    assert row[3:] == ("3", f"{mean:.2f}", f"{mean - half:.2f} to {mean + half:.2f}")
    assert "seed 1: 0.90" in row[1]


def test_coordination_and_preparation_over_three_seeds():
    rising = [run(pressure=p, coordination=(c + 0.01 * s, c + 0.5), seed=s)
              for s in range(3) for p, c in ((1e5, 4.5), (1e6, 5.0), (1e7, 6.0))]
    row = findings_table(rising).rows[5]
    assert row[2].startswith("yes") and row[3:5] == ("3", "4.0 of 4"), row
    # the start at 10 MPa above 1 MPa's by +0.05 on average, scattered across zero
    flat = [run(pressure=p, coordination=(c, c + 0.5 + p / 1e7), seed=s) for s, top in
            enumerate((4.9, 5.2, 5.05)) for p, c in ((1e5, 4.5), (1e6, 5.0), (1e7, top))]
    row = findings_table(flat).rows[5]
    assert row[2].startswith("no") and "start, 1 MPa to 10 MPa" in row[1], row

    loss = [run("2T", 1e7, 0.2, made=100, left=left, seed=s) for s, left in ((0, 10), (1, 15))]
    entry = {"state": "stopped", "stopped": "k0_init out of reach", "variant": "base",
             "cementation": "2T", "pressure": 1e7, "k0_init": 0.2, "model": "global", "seed": 2,
             "fields": {"phase": "h", "n_bond_intact": 80, "n_bond_f": 400}}
    row = findings_table(loss, {"2T_s2": entry}).rows[4]
    assert row[2].startswith("yes") and row[3] == "3", row
    assert said(row[1], "2T") == pytest.approx(
        tuple(100 * v for v in interval([0.90, 0.85, 0.80])), abs=0.6)
    assert "2T 1 of 3 seeds" in row[1]
    few = [run("2T", 1e7, 0.2, made=100, left=left, seed=s) for s, left in ((0, 10), (1, 90))]
    row = findings_table(few, {"2T_s2": entry}).rows[4]  # 90, 10, 80 %: the interval too wide
    assert row[2].startswith("no"), row
