"""The study's findings (docs/model.md §8), each measured on a sweep and marked reproduced or not.

One row per finding: what it says, what the sweep measured, the verdict with the criterion
it was judged by ('not in study' where the sweep lacks the cases it needs), and the statistic
behind the verdict: n (the seeds it is computed over), its estimate and its 95 % interval.
The thresholds (:data:`MOVES`, :data:`STAYS`, :data:`BARELY`) are a few times the seed-to-seed
scatter of the final k0 at 200 grains (0.010-0.020, benchmarks/time_vs_error.py), so that a
difference called real is not noise.

One seed (n = 1): each finding is judged on its one sample, by the criterion its row states;
the estimate is that sample's statistic and the interval '-'.

Several seeds (a seed is one sample of the whole grid): each finding's statistic is computed
per seed, then averaged over the n seeds that hold it, with the Student-t 95 % interval
mean +- h, h = t(0.975, n - 1) s / sqrt(n) (s the sample standard deviation over the seeds;
t = 4.303 for n = 3). The verdict follows the project's rule, "a bar on a statistic over seeds
holds when the estimate lies inside it and its 95 % interval is at most twice as wide",
read as follows (:class:`Bar`):

- every criterion is a bar, the range [lo, hi] in which its statistic must lie, an end open
  where the criterion has none and closed by the statistic's own bound where it has one (a
  spread >= 0, a share <= 1, a rank correlation <= 1);
- its width w is hi - lo where both ends are finite: the window [0.250, 0.429], 0.179;
  'stays put', |change| < STAYS, 2 STAYS; 'barely matters', a spread in [0, BARELY],
  BARELY; the rank correlation in [0.9, 1], 0.1; a share of broken bonds in (0.5, 1], 0.5;
- where one end stays open (a change > MOVES), w is the distance |T| from the finite end T to
  zero, the statistic's value of no effect ('evolves': MOVES), and for a sign (T = 0: light
  - heavy > 0, a rise of the coordination > 0), where that distance is nil, the distance |m|
  of the estimate from zero;
- the bar holds when the estimate m lies in it (the criterion's own edges, strict or not, as
  for one seed) and the interval's width 2h is at most twice w: h <= w. So a window or a
  two-sided bar takes an interval up to twice its width (the rule as docs/yade_comparison.md
  applies it to its bar of +-0.01: h <= 0.02); 'evolves' holds when the interval excludes no
  change (m > MOVES, h <= MOVES); a sign holds when the interval does not reach across zero
  (h <= m).

A finding over several cases or groups (every case in the window, every group positive, ...)
is a count: the row gives the count per seed (over the cases that every seed holds, each
seed's sample judged by the one-seed criterion) and, as its estimate, their mean with its
interval; the verdict is decided case by case, from each case's mean over the seeds and its
interval by the rule above: the finding holds when every case does. A case that only one
seed holds so far (a sweep still running) is judged on that sample, and the text counts such
cases. A finding with a single statistic (the debonding time's rank correlation) is judged
by the rule directly.
"""
import math
from typing import NamedTuple

import numpy as np

from demcore.protocol.params import CEMENTATIONS
from demcore.results.store import BASE, CASE_DIMS
from reports.bonds import Table
from reports.cases import (NU_WINDOW, Run, _number, describe, label, main_runs, mpa, select,
                           values)
from theory import k0_elastic_window

LIGHT, HEAVY = ("2T", "2MB"), ("11BB", "13BT", "13MB")
#: a change of k0 called 'evolves' (the validation's 'moves up': 5x the equilibrium scatter)
MOVES = 0.05
#: a change of k0 called 'stays put' (half the gap between k0_init 0.7 and the window)
STAYS = 0.1
#: a spread of the final k0 over p_c called 'barely matters' (2.5x the seed scatter)
BARELY = 0.05
#: most of the bonds: a share broken in g-h called 'lose their bonds'
MOST = 0.5
#: a rank correlation called 'take longer' (one swap of neighbours among five gives 0.9)
RANKED = 0.9
NOT_IN_STUDY = "not in study"
HEADER = ("finding (docs/model.md section 8)", "measured here", "reproduced", "n", "estimate",
          "95 % interval")
NONE = ("-", "-", "-")
"""The statistic's columns of a row without one (not in study)."""


def findings_table(runs, stopped=None):
    """The §8 findings against the sweep's complete runs (and its physically stopped cases,
    ``{name: record}`` from sweep_status.json with the stop's ``fields``, where a finding is
    about the preparation), as a report table."""
    done = [r for r in runs if str(r.data["status"].item()) == "complete"]
    rows = [f(done) for f in (_window, _constant, _p_c, _light)]
    rows.append(_preparation_loss(done, stopped or {}))
    rows += [f(done) for f in (_coordination, _duration)]
    rows = [row if len(row) == len(HEADER) else row + NONE for row in rows]
    caption = ("The study's findings (docs/model.md section 8) measured on this sweep: each row "
               "says what was measured and the criterion of its verdict. Complete cases only. "
               "n: the seeds the statistic is computed over; estimate and 95 % interval: its "
               "value (one seed) or its mean over the seeds with the Student-t interval (a "
               "finding over several cases: the count per seed). Over several seeds a verdict "
               "holds when the mean lies in the criterion's bar and the interval is at most "
               "twice as wide (reports/findings.py).")
    return Table("findings", f"{caption} Cases: {describe(done)}.", HEADER, rows)


def final(run, name="k0"):
    """Last finite value of a per-snapshot variable of a run."""
    v = np.asarray(run.data[name].values, float)
    v = v[np.isfinite(v)]
    return float(v[-1]) if v.size else np.nan


def first(run, name="k0"):
    v = np.asarray(run.data[name].values, float)
    v = v[np.isfinite(v)]
    return float(v[0]) if v.size else np.nan


class Estimate(NamedTuple):
    """A statistic's mean over n samples (seeds) and the half-width h of its Student-t 95 %
    interval, mean +- h (NaN for n < 2: not defined)."""

    n: int
    mean: float
    half: float

    def interval(self, fmt="{:.3f}"):
        """The 95 % interval as text ('LOW to HIGH', each in ``fmt``), '-' for n < 2."""
        if self.n < 2:
            return "-"
        return f"{fmt.format(self.mean - self.half)} to {fmt.format(self.mean + self.half)}"


def estimate(samples):
    """The :class:`Estimate` of the samples (one per seed): mean, and h = t(0.975, n - 1) s /
    sqrt(n) with s their standard deviation (ddof 1)."""
    v = np.asarray(list(samples), float)
    if v.size < 2:
        return Estimate(int(v.size), float(v[0]) if v.size else math.nan, math.nan)
    from scipy import stats  # here: importing scipy.stats costs the report's start a second

    half = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return Estimate(int(v.size), float(v.mean()), half)


class Bar(NamedTuple):
    """A criterion on a statistic: the range [lo, hi] it must lie in (``strict``: the edges
    excluded), closed by ``bound``, the statistic's own range, where it is open (the module's
    docstring gives the rule)."""

    lo: float = -math.inf
    hi: float = math.inf
    strict: bool = False
    bound: tuple = (-math.inf, math.inf)

    def inside(self, value):
        """Whether one value lies in the bar (the one-seed criterion)."""
        if self.strict:
            return bool(self.lo < value < self.hi)
        return bool(self.lo <= value <= self.hi)

    def width(self, mean):
        """The width w against which the rule measures the interval: hi - lo (closed by the
        bound), or, one end open, the distance of the other from zero, or, for a sign (that
        end at zero), the distance of the mean from zero."""
        lo, hi = max(self.lo, self.bound[0]), min(self.hi, self.bound[1])
        if math.isfinite(lo) and math.isfinite(hi):
            return hi - lo
        edge = lo if math.isfinite(lo) else hi
        return abs(edge) if edge else abs(mean)

    def holds(self, est):
        """The rule: the mean inside and, for n >= 2, the half-width at most the width."""
        return self.inside(est.mean) and (est.n < 2 or est.half <= self.width(est.mean))

    def wide(self, est):
        """The mean inside but the interval too wide for the rule."""
        return self.inside(est.mean) and not self.holds(est)

    def rule(self, what, scale=1.0, unit=""):
        """The criterion over seeds in words, for the verdict (values times ``scale``, with
        ``unit``)."""
        lo, hi = max(self.lo, self.bound[0]), min(self.hi, self.bound[1])
        if math.isfinite(lo) and math.isfinite(hi):
            return (f"{what} in the bar, its 95 % half-width <= "
                    f"{scale * self.width(0.0):.3g}{unit}")
        edge = lo if math.isfinite(lo) else hi
        if edge:
            return (f"{what} past {scale * edge:g}{unit}, its 95 % half-width <= "
                    f"{scale * abs(edge):.3g}{unit}")
        side = "above" if math.isfinite(lo) else "below"
        return f"{what} {side} 0, its 95 % interval not across 0 (half-width <= |mean|)"


class Item(NamedTuple):
    """One case or group of a finding over seeds: its name, its statistic per seed and their
    :class:`Estimate`."""

    name: str
    per_seed: dict
    est: Estimate


def item(name, per_seed):
    per_seed = {s: v for s, v in sorted(per_seed.items()) if np.isfinite(v)}
    return Item(name, per_seed, estimate(per_seed.values()))


def seeds(runs):
    """The distinct seeds among runs, sorted."""
    return sorted(values(runs, "seed"))


def cases(runs):
    """The runs grouped by case over the seeds: {case label (without the seed): {seed: run}},
    in the runs' order."""
    grouped = {}
    for run in runs:
        key = tuple(run.coords[d] for d in CASE_DIMS if d != "seed")
        grouped.setdefault(key, {})[run.seed] = run
    return {_unseeded(next(iter(g.values()))): g for g in grouped.values()}


def _unseeded(run):
    return label(Run(dict(run.coords, seed=0), run.data))


def _value(est, fmt="{:.3f}", scale=1.0):
    """'mean +- h' (n >= 2) or 'mean (one seed)' of an estimate, in ``fmt``."""
    text = fmt.format(scale * est.mean)
    if est.n < 2:
        return f"{text} (one seed)"
    return f"{text} +- {fmt.replace('+', '').format(scale * est.half)}"


class Count(NamedTuple):
    """A finding over several items, judged over seeds: the items, the count per seed (over
    the items every seed holds) and its estimate, and the items that fail the rule."""

    items: list
    seeds: list
    common: int
    per_seed: list
    est: Estimate
    outside: list
    wide: list
    single: int

    @property
    def holds(self):
        return not (self.outside or self.wide)

    def columns(self):
        """(n, estimate, 95 % interval) of the row: the mean count per seed."""
        ns = sorted({it.est.n for it in self.items})
        n = str(len(self.seeds)) + (f" ({ns[0]}-{ns[-1]} a case)" if len(ns) > 1 else "")
        if not self.common:
            return n, "-", "-"
        return n, f"{self.est.mean:.1f} of {self.common}", self.est.interval("{:.1f}")


def count(items, bar):
    """The :class:`Count` of items (each with its statistic per seed) against a bar."""
    items = [it for it in items if it.per_seed]
    every = sorted(set().union(*(it.per_seed for it in items))) if items else []
    common = [it for it in items if set(it.per_seed) == set(every)]
    per_seed = [sum(bar.inside(it.per_seed[s]) for it in common) for s in every]
    return Count(items, every, len(common), per_seed, estimate(per_seed),
                 [it for it in items if not bar.inside(it.est.mean)],
                 [it for it in items if bar.wide(it.est)],
                 sum(it.est.n < 2 for it in items))


def _count_text(result, bar, what, unit="cases", fmt="{:.3f}", scale=1.0, every=False):
    """What a :class:`Count` measured, in words: the count per seed, how many items hold by
    the rule, and those that do not (outside the bar, or inside with too wide an interval);
    ``every``: each item's mean and interval, those that do not hold marked."""
    seeds_text = ", ".join(str(s) for s in result.seeds)
    text = (f"over {len(result.seeds)} seeds ({seeds_text}): per seed, "
            f"{', '.join(str(c) for c in result.per_seed)} of the {result.common} {unit} "
            f"every seed holds {what}; the mean over the seeds, per {unit[:-1]}: "
            f"{len(result.items) - len(result.outside) - len(result.wide)} of "
            f"{len(result.items)} hold by the rule")
    if result.single:
        text += f" ({result.single} judged on their one seed)"
    if every:
        marks = {id(it): f" ({name})" for name, group in (
            ("outside", result.outside), ("interval too wide", result.wide)) for it in group}
        return text + "; " + "; ".join(f"{it.name}: {_value(it.est, fmt, scale)}"
                                       f"{marks.get(id(it), '')}" for it in result.items)
    for name, group in (("outside", result.outside), ("interval too wide", result.wide)):
        if group:
            text += f"; {name}: " + "; ".join(
                f"{it.name}: {_value(it.est, fmt, scale)}" for it in group)
    return text


def _seeds_text(runs):
    """'seeds 0, 1, 2' of the runs."""
    return "seeds " + ", ".join(str(s) for s in seeds(runs))


def _window(runs):
    text = "k0 reaches the attractor window for every case (global model)"
    lo, hi = k0_elastic_window(*NU_WINDOW)
    chosen = select(runs, model="global")
    if not chosen:
        return text, "no case with the global model", NOT_IN_STUDY
    bar = Bar(lo, hi)
    where = f"[{lo:.3f}, {hi:.3f}] (nu/(1-nu), nu {NU_WINDOW[0]}-{NU_WINDOW[1]})"
    if len(seeds(chosen)) > 1:
        result = count([item(name, {s: final(r) for s, r in group.items()})
                        for name, group in cases(chosen).items()], bar)
        measured = "final k0 " + _count_text(result, bar, f"end in {where}")
        return (text, measured, ("yes" if result.holds else "no") + (
            f" (criterion: every case, {bar.rule('its mean final k0')})"), *result.columns())
    outside = [f"{label(r)}: {final(r):.3f}" for r in chosen if not bar.inside(final(r))]
    measured = f"{len(chosen) - len(outside)} of {len(chosen)} end in {where}"
    if outside:
        measured += "; outside: " + "; ".join(outside)
    return (text, measured, "yes" if not outside else "no (criterion: all inside)",
            "1", f"{len(chosen) - len(outside)} of {len(chosen)}", "-")


def _constant(runs):
    text = "with a constant modulus k0 still evolves for k0_init 0.2 but stays put for 0.7"
    low, high = (select(runs, model="constant", variant=BASE, k0_init=k) for k in (0.2, 0.7))
    if not (low and high):
        return text, "needs constant-modulus cases at k0_init 0.2 and 0.7", NOT_IN_STUDY
    up, still = Bar(lo=MOVES, strict=True), Bar(-STAYS, STAYS, strict=True)
    if len(seeds(low + high)) > 1:
        results = [count([item(name, {s: final(r) - first(r) for s, r in group.items()})
                          for name, group in cases(chosen).items()], bar)
                   for chosen, bar in ((low, up), (high, still))]
        measured = "k0 change " + "; ".join(
            f"k0_init {k}: " + _count_text(result, bar, what, fmt="{:+.3f}")
            for k, result, bar, what in zip(("0.2", "0.7"), results, (up, still),
                                            (f"up by > {MOVES}", f"within {STAYS}")))
        columns = [result.columns() for result in results]
        ok = all(result.holds for result in results)
        return (text, measured, ("yes" if ok else "no") + (
            f" (criterion: every 0.2 case {up.rule('its mean change')}; every 0.7 case "
            f"{still.rule('its mean change')})"),
                " / ".join(dict.fromkeys(c[0] for c in columns)),
                f"0.2: {columns[0][1]}; 0.7: {columns[1][1]}",
                f"0.2: {columns[0][2]}; 0.7: {columns[1][2]}")
    d_low = [final(r) - first(r) for r in low]
    d_high = [final(r) - first(r) for r in high]
    measured = (f"k0 change, k0_init 0.2: {min(d_low):+.3f} to {max(d_low):+.3f} ({len(low)} "
                f"cases); 0.7: {min(d_high):+.3f} to {max(d_high):+.3f} ({len(high)} cases)")
    n_up, n_still = sum(map(up.inside, d_low)), sum(map(still.inside, d_high))
    ok = n_up == len(d_low) and n_still == len(d_high)
    return (text, measured, ("yes" if ok else "no") + (
        f" (criterion: every 0.2 case up by > {MOVES}, every 0.7 case within {STAYS})"),
            "1", f"0.2: {n_up} of {len(d_low)}; 0.7: {n_still} of {len(d_high)}", "-")


def _p_c(runs):
    text = "the bonding probability p_c barely matters (11BB, 0.1 MPa)"
    chosen = [r for r in select(runs, cementation="11BB", pressure=1e5, model="global")
              if r.variant in (BASE,) or r.variant.startswith("p_c")]
    groups = {k: [r for r in chosen if r.k0_init == k] for k in values(chosen, "k0_init")}
    groups = {k: g for k, g in groups.items() if len({_number(r.data, "p_c") for r in g}) > 1}
    if not groups:
        return text, "needs 11BB at 0.1 MPa with more than one p_c", NOT_IN_STUDY
    bar = Bar(hi=BARELY, bound=(0.0, math.inf))
    p_cs = {k: sorted({round(_number(r.data, 'p_c'), 3) for r in g}) for k, g in groups.items()}
    if len(seeds([r for g in groups.values() for r in g])) > 1:
        items = []
        for k, g in sorted(groups.items()):
            per_seed = {s: np.ptp([final(r) for r in select(g, seed=s)]) for s in seeds(g)
                        if len({_number(r.data, "p_c") for r in select(g, seed=s)}) > 1}
            items.append(item(f"k0_init {k:g}", per_seed))
        result = count(items, bar)
        if not result.items:
            return text, "needs 11BB at 0.1 MPa with more than one p_c in a seed", NOT_IN_STUDY
        measured = (f"final k0 spread over p_c {sorted(set().union(*p_cs.values()))} "
                    + _count_text(result, bar, f"<= {BARELY}", unit="k0_inits", every=True))
        return (text, measured, ("yes" if result.holds else "no") + (
            f" (criterion: every k0_init, {bar.rule('its mean spread')})"), *result.columns())
    spreads = {k: np.ptp([final(r) for r in g]) for k, g in groups.items()}
    measured = "; ".join(f"k0_init {k:g}: final k0 spread {s:.3f} over p_c {p_cs[k]}"
                         for k, s in sorted(spreads.items()))
    n_ok = sum(map(bar.inside, spreads.values()))
    return (text, measured, ("yes" if n_ok == len(spreads) else "no")
            + f" (criterion: every spread <= {BARELY})", "1", f"{n_ok} of {len(spreads)}", "-")


def _light(runs):
    text = "light cementations (2T, 2MB) end with a larger k0 when k0_init >= k0_attr"
    _, hi = k0_elastic_window(*NU_WINDOW)
    base = [r for r in main_runs(runs) if r.k0_init >= hi]
    bar = Bar(lo=0.0, strict=True)

    def difference(chosen, p, k):
        light = [final(r) for r in select(chosen, pressure=p, k0_init=k, cementation=LIGHT)]
        heavy = [final(r) for r in select(chosen, pressure=p, k0_init=k, cementation=HEAVY)]
        return np.mean(light) - np.mean(heavy) if light and heavy else None

    groups = [(p, k) for p in sorted(values(base, "pressure"))
              for k in sorted(values(base, "k0_init"))]
    if len(seeds(base)) > 1:
        items = []
        for p, k in groups:
            per_seed = {s: difference(select(base, seed=s), p, k) for s in seeds(base)}
            items.append(item(f"{mpa(p)}, k0_init {k:g}",
                              {s: d for s, d in per_seed.items() if d is not None}))
        result = count(items, bar)
        if not result.items:
            return (text, "needs light and heavy cementations at k0_init above the window",
                    NOT_IN_STUDY)
        measured = ("mean final k0, light - heavy, "
                    + _count_text(result, bar, "positive", unit="groups", fmt="{:+.3f}",
                                  every=True))
        return (text, measured, ("yes" if result.holds else "no") + (
            f" (criterion: every group, {bar.rule('its mean difference')})"), *result.columns())
    diffs = [(p, k, d) for p, k in groups if (d := difference(base, p, k)) is not None]
    if not diffs:
        return text, "needs light and heavy cementations at k0_init above the window", NOT_IN_STUDY
    measured = "mean final k0, light - heavy: " + "; ".join(
        f"{mpa(p)}, k0_init {k:g}: {d:+.3f}" for p, k, d in diffs)
    positive = sum(bar.inside(d) for *_, d in diffs)
    return (text, measured, ("yes" if positive == len(diffs) else "no") + (
        f" ({positive} of {len(diffs)} groups positive; criterion: all)"),
            "1", f"{positive} of {len(diffs)}", "-")


def _preparation_loss(runs, stopped):
    """From the preparation record of the complete cases, or from the fields of a case
    whose step h found k0_init out of reach (demcore.protocol.oedometer: it counts the intact
    bonds); over seeds, one share per cementation and seed."""
    text = "light cementations at 10 MPa and k0_init 0.2 lose their bonds during preparation"
    shares = []  # (cementation, seed, share, stopped at h)
    for r in select(main_runs(runs), pressure=1e7, k0_init=0.2, cementation=LIGHT):
        made, left = _number(r.data, "prep_n_bond_cementation"), _number(r.data,
                                                                          "prep_n_bond_after_h")
        if made:
            shares.append((r.cementation, r.seed, 1.0 - left / made, False))
    for entry in stopped.values():
        fields = entry.get("fields", {})
        made = fields.get("n_bond_f", 0)
        if (entry.get("cementation") in LIGHT and entry.get("pressure") == 1e7
                and entry.get("k0_init") == 0.2 and entry.get("model") == "global"
                and entry.get("variant", BASE) == BASE and fields.get("phase") == "h" and made):
            shares.append((entry["cementation"], entry.get("seed", 0),
                           1.0 - fields["n_bond_intact"] / made, True))
    if not shares:
        return text, "needs 2T or 2MB at 10 MPa, k0_init 0.2, with bonds made at f", NOT_IN_STUDY
    bar = Bar(lo=MOST, strict=True, bound=(0.0, 1.0))
    if len({seed for _, seed, *_ in shares}) > 1:
        items, stops = [], {}
        for c in dict.fromkeys(c for c, *_ in shares):
            items.append(item(c, {seed: s for cem, seed, s, _ in shares if cem == c}))
            stops[c] = sum(stop for cem, *_, stop in shares if cem == c)
        result = count(items, bar)
        measured = "share of the bonds broken in g-h " + _count_text(
            result, bar, f"> {100 * MOST:.0f} %", fmt="{:.0f} %", scale=100.0, every=True)
        stopped_at_h = [f"{it.name} {stops[it.name]} of {it.est.n} seeds" for it in result.items
                        if stops[it.name]]
        if stopped_at_h:
            measured += ("; stopped at step h (k0_init out of reach): "
                         + ", ".join(stopped_at_h))
        return (text, measured, ("yes" if result.holds else "no") + (
            f" (criterion: most in every case, {bar.rule('its mean share', 100.0, ' %')})"),
                *result.columns())
    measured = "; ".join(f"{c}{' (step h: k0_init out of reach)' if stop else ''}: "
                         f"{100 * s:.0f} % of the bonds broken in g-h"
                         for c, _, s, stop in shares)
    n_ok = sum(bar.inside(s) for _, _, s, _ in shares)
    return (text, measured, ("yes" if n_ok == len(shares) else "no")
            + " (criterion: most, > 50 %, in every case)", "1", f"{n_ok} of {len(shares)}", "-")


def _coordination(runs):
    text = "coordination rises with pressure"
    base = main_runs(runs)
    pressures = sorted(values(base, "pressure"))
    if len(pressures) < 2:
        return text, "needs more than one pressure", NOT_IN_STUDY
    bar = Bar(lo=0.0, strict=True)

    def means(chosen, at):
        return {p: np.mean([at(r, "coordination") for r in select(chosen, pressure=p)])
                for p in pressures if select(chosen, pressure=p)}

    if len(seeds(base)) > 1:
        per_seed = {s: (means(select(base, seed=s), first), means(select(base, seed=s), final))
                    for s in seeds(base)}
        items, levels = [], []
        for n, when in enumerate(("start", "end")):
            for p in pressures:
                levels.append(item(f"{mpa(p)} {when}", {s: v[n][p] for s, v in per_seed.items()
                                                        if p in v[n]}))
            for p, q in zip(pressures, pressures[1:]):
                items.append(item(f"{when}, {mpa(p)} to {mpa(q)}",
                                  {s: v[n][q] - v[n][p] for s, v in per_seed.items()
                                   if p in v[n] and q in v[n]}))
        result = count(items, bar)
        if not result.items:
            return text, "needs more than one pressure in a seed", NOT_IN_STUDY
        measured = ("mean coordination at the start / end of dissolution: "
                    + "; ".join(f"{it.name}: {_value(it.est, '{:.2f}')}" for it in levels)
                    + "; its rise from one pressure to the next "
                    + _count_text(result, bar, "positive", unit="steps", fmt="{:+.2f}",
                                  every=True))
        return (text, measured, ("yes" if result.holds else "no") + (
            f" (criterion: increasing, start and end: every step, {bar.rule('its mean rise')})"),
                *result.columns())
    start, end = (list(means(base, at).values()) for at in (first, final))
    measured = "mean coordination at the start / end of dissolution: " + "; ".join(
        f"{mpa(p)}: {s:.2f} / {e:.2f}" for p, s, e in zip(pressures, start, end))
    rises = [bar.inside(d) for d in np.concatenate([np.diff(start), np.diff(end)])]
    return (text, measured, ("yes" if all(rises) else "no")
            + " (criterion: increasing, start and end)", "1", f"{sum(rises)} of {len(rises)}",
            "-")


def _duration(runs):
    text = "high cementations take longer (in dissolved surface) to debond"
    base = main_runs(runs)
    cems = [c for c in CEMENTATIONS if select(base, cementation=c)]
    if len(cems) < 3:
        return text, "needs three cementations or more", NOT_IN_STUDY
    bar = Bar(lo=RANKED, bound=(-1.0, 1.0))

    def surfaces(chosen):
        return {c: np.mean([final(r, "dissolved_surface") for r in select(chosen, cementation=c)])
                for c in CEMENTATIONS if select(chosen, cementation=c)}

    if len(seeds(base)) > 1:
        per_seed = {s: surfaces(select(base, seed=s)) for s in seeds(base)}
        rho = {s: _spearman([CEMENTATIONS[c].young for c in v], list(v.values()))
               for s, v in per_seed.items() if len(v) >= 3}
        est = estimate(rho.values())
        surface = {c: item(c, {s: v[c] for s, v in per_seed.items() if c in v}).est
                   for c in cems}
        measured = (f"mean dissolved surface to xi = 1 over {_seeds_text(base)}: "
                    + "; ".join(f"{c}: {_value(e, '{:.3g}', 1e12)} um^2"
                                for c, e in surface.items())
                    + "; Spearman rank correlation with E_cem per seed ("
                    + ", ".join(f"seed {s}: {r:.2f}" for s, r in rho.items())
                    + f"), their mean {_value(est, '{:.2f}')}")
        return (text, measured, ("yes" if bar.holds(est) else "no") + (
            f" (criterion: {bar.rule('the mean rank correlation')})" if est.n > 1 else
            f" (criterion: rank correlation >= {RANKED}, one seed)"),
                str(est.n), f"{est.mean:.2f}", est.interval("{:.2f}"))
    surface = list(surfaces(base).values())
    young = [CEMENTATIONS[c].young for c in cems]
    rho = _spearman(young, surface)
    measured = "mean dissolved surface to xi = 1: " + "; ".join(
        f"{c}: {1e12 * s:.3g} um^2" for c, s in zip(cems, surface)) + (
        f"; Spearman rank correlation with E_cem {rho:.2f}")
    return (text, measured, ("yes" if bar.inside(rho) else "no")
            + f" (criterion: rank correlation >= {RANKED})", "1", f"{rho:.2f}", "-")


def _spearman(x, y):
    """Spearman's rank correlation 1 - 6 sum d^2 / (n (n^2 - 1)) (no ties), exact in floats
    for small n: one swap of neighbours among five gives 0.9, not 0.8999..."""
    rx, ry = (np.argsort(np.argsort(v)) for v in (x, y))
    n = len(rx)
    return 1.0 - 6.0 * float(np.sum((rx - ry) ** 2)) / (n * (n * n - 1))
