r"""The DEM against the two-phase theory measured on each case's own packing (docs/theory.md
§5, :mod:`demcore.protocol.prediction`): the report's theory section.

A case run with ``theory = "on"`` carries the constants of the two-phase model measured on
its packing and its untreated twin (K_c, K_el, K0,NC [-]; the stresses at h and the part of
them the cement holds [Pa]) and its predictions (:data:`demcore.results.prediction.PREDICTION`):
the attractor bracket k0_attr = K_c p + K_t (1 - p), p = P_cem/P, for K_t = K_el and
K_t = K0,NC; the end value

.. math:: k_{0,final} = (\sigma^u_{x,h} + K_t \sigma^b_{z,h}) / P,
          \qquad \sigma^u_{x,h} = \sigma_{x,h} - \sigma^b_{x,h}

for both (the cement's part sigma^b of the stresses at h [Pa] handed to the skeleton with
the ratio K_t), and the curves k0(xi) of both along the DEM's snapshots.

Per case and seed (:func:`theory_table`): the DEM's final k0, the bracket and whether the
final lies in it, the miss DEM - theory against each end value, the curve's distance
max_snapshots |k0_DEM - k0_theory|, the K_t that the DEM's end value implies,

.. math:: K_t^{DEM} = (k_{0,DEM} P - \sigma^u_{x,h}) / \sigma^b_{z,h},

the evidence of the case's trackers over the dissolution (last minus first snapshot): bonds
broken in shear, in tension and dissolved, the change of the coordination number, the share
sigma^b_x / sigma_x of sigma_x at h the cement held; and, where the miss against the better
end value exceeds :data:`MISS`, the mechanism (:func:`mechanism`). :func:`summary_table`
pools the misses by cementation, pressure, k0_init, model (and variant): n, mean, sd and
the largest |miss|. :func:`k0_theory` draws the DEM's k0(xi) with both theory curves, one
panel per cementation and pressure; :func:`theory_scatter` the DEM's final against each
predicted end value, as the miss against the end value (the 1:1 line at 0, the band
+-:data:`MISS`).

The mechanism (:func:`mechanism`), the first rule that holds, each naming its evidence. A
miss of the end value is (K_t^DEM - K_t) sigma^b_z,h / P: a transfer ratio other than the
model's; the rules say what in the case's trackers goes with it.

1. **chain collapse**: the coordination fell by at least :data:`COORDINATION_DROP` over the
   dissolution. The model hands the cement's load to the skeleton at frozen geometry; a
   skeleton that loses contacts rearranged its force chains instead.
2. **transfer between elastic and virgin**: K_t^DEM between K_el and K0,NC. The skeleton
   took the load on a path between the twin's elastic reload and its virgin line (partly
   sliding); the end values lie more than 2 :data:`MISS` apart and the DEM between them.
3. **bonds failed in shear** (or **in tension**, whichever broke more): at least
   :data:`BROKEN_SHARE` of the bonds that went broke mechanically rather than dissolved,
   and the DEM's transfer left the bracket of the twin's ratios or there is too little
   cement for a transfer to make the miss. The model lets the bond phase go with its
   stiffness, gradually; a failed bond drops its load, and the strength that held the
   skeleton, at once.
4. **skeleton's own change**: the cement held less than :data:`CEMENT_HELD` of sigma_x at
   h, so the transfer is too small a part of the end value to make the miss.
5. **transfer stiffer than elastic** (K_t^DEM below K_el and K0,NC: less lateral stress
   per vertical stress than an elastic reload) or **transfer softer than virgin** (K_t^DEM
   above both: more than the virgin line).

K_t^DEM is given only where the cement held at least :data:`CEMENT_HELD` of sigma_z at h:
below, it divides a miss by a small sigma^b_z and says nothing of a transfer.
"""
import math
from typing import NamedTuple

import numpy as np

from demcore.results.store import BASE
from reports.bonds import Table
from reports.cases import (COLOURS, Plot, cementation_keys, colour, curve, describe, empty,
                           grid_axes, hidden, keys, label, mpa, outer_labels, select, values)
from reports.findings import final, first
from reports.style import K0_INIT, XI

MISS = 0.02
"""|DEM final - theory end value| [-] above which the mechanism is named: the repeat
tolerance of K_el (validation/tolerances.py, two to three seed sd of K_el), and four times
the sd of the miss over five seeds of one case (0.005, 13MB at 1 MPa, 200 grains between
walls): a smaller miss is not told from a reseed of the packing."""
COORDINATION_DROP = 0.1
"""A fall of the coordination number [contacts per grain] over the dissolution called a
collapse: three to five times its snapshot-to-snapshot scatter (0.02-0.04 at 200-500
grains). The global model's softening raises it (by 0.4-1.0 in the 13MB cases at 1 MPa with
200 and 500 grains), so any fall is a loss of contacts the softening did not make."""
BROKEN_SHARE = 0.5
"""Share of the bonds gone in the dissolution [-] that broke mechanically (tension + shear)
from which failure is named (rule 3): from a half on, the bonds went mostly by failing, not
by the model's dissolution. A share alone does not spoil the model: 25-46 % broke in the
500-grain periodic cases whose end it gives within 0.007 with K_el, 54-76 % in 200-grain
cases between walls within 0.01 with K0,NC; hence failure is named only where the DEM's
transfer does not lie between the twin's ratios (rule 2 first)."""
CEMENT_HELD = 0.25
"""Share of sigma_x (and of sigma_z, for K_t^DEM) at h the cement held [-] below which its
transfer cannot make a miss of :data:`MISS`: the end value depends on K_t through
K_t sigma^b_z / P, and below a quarter a miss of 0.02 needs K_t off by 0.08, more than the
bracket's width K0,NC - K_el (0.04-0.15 in docs/theory.md §5 and the 500-grain cases). The
constant model's cement holds about nothing (its modulus never falls), the local model's
10-20 % at 0.1 MPa."""

NAMES = ("k0_theory", "theory_scatter", "theory", "theory_summary")
"""The figures and tables of the report's theory section."""
NOT_ON = ('no case of the study ran with theory = "on" (its results carry no two-phase '
          "constants: set theory = \"on\" in the study's [common] table)")
NO_CASE = 'case run with theory = "on" (no case set it)'
"""What an empty figure of the section says the study lacks."""
GROUPS = ("cementation", "pressure", "k0_init", "model", "variant")
"""The case dimensions the summary pools by (the variant only where the study has several)."""
CURVE_STYLES = {"DEM": "-", "nc": (0, (4, 1.5)), "el": (0, (1, 1.5))}
MODEL_MARKERS = {"global": "o", "constant": "s", "local": "^"}


def has_theory(run) -> bool:
    """Whether a run carries the two-phase predictions (its case ran with theory = "on")."""
    return all(name in run.data and np.isfinite(float(run.data[name].item()))
               for name in ("k0_theory_final_nc", "k0_theory_final_el"))


def theory_runs(runs):
    """The runs that carry the two-phase predictions, in the study's order."""
    return [run for run in runs if has_theory(run)]


def _scalar(run, name):
    return float(run.data[name].item())


def _series(run, name):
    return np.asarray(run.data[name].values, float)


def _gain(run, name):
    """Last minus first finite value of a per-snapshot tracker over the dissolution."""
    return final(run, name) - first(run, name)


class Comparison(NamedTuple):
    """The DEM's final k0 of a case against its two-phase predictions, all [-]."""

    final: float
    """the DEM's final k0"""
    bracket: tuple
    """(low, high) of the attractors k0_attr(K_el), k0_attr(K0,NC)"""
    end_el: float
    end_nc: float
    miss_el: float
    """DEM final - end value with K_t = K_el"""
    miss_nc: float
    distance_el: float
    """max over the snapshots of |k0_DEM - k0_theory_el|"""
    distance_nc: float

    @property
    def better(self) -> str:
        """The end value the DEM's final lies nearer: 'K_el' or 'K0,NC' (K_el on a tie)."""
        return "K_el" if abs(self.miss_el) <= abs(self.miss_nc) else "K0,NC"

    @property
    def best(self) -> float:
        """The miss against the better end value [-]."""
        return self.miss_el if self.better == "K_el" else self.miss_nc

    @property
    def in_bracket(self) -> str:
        """'yes', or 'below by D' / 'above by D' [-]."""
        low, high = self.bracket
        if self.final < low:
            return f"below by {low - self.final:.3f}"
        if self.final > high:
            return f"above by {self.final - high:.3f}"
        return "yes"


def compare(run) -> Comparison:
    """The :class:`Comparison` of a run with theory (:func:`has_theory`)."""
    k0 = _series(run, "k0")
    last = final(run)
    ends = {tag: _scalar(run, f"k0_theory_final_{tag}") for tag in ("el", "nc")}
    distance = {}
    for tag in ("el", "nc"):
        gap = np.abs(k0 - _series(run, f"k0_theory_{tag}"))
        distance[tag] = float(np.nanmax(gap)) if np.isfinite(gap).any() else math.nan
    attractors = sorted(_scalar(run, f"k0_attractor_{tag}") for tag in ("el", "nc"))
    return Comparison(last, tuple(attractors), ends["el"], ends["nc"], last - ends["el"],
                      last - ends["nc"], distance["el"], distance["nc"])


class Evidence(NamedTuple):
    """What a case's own trackers and theory stage say of its dissolution."""

    dissolved: int
    """bonds dissolved over the dissolution (n_broken_dissolution, last - first)"""
    tension: int
    """bonds broken in tension (n_broken_tension, last - first)"""
    shear: int
    """bonds broken in shear (n_broken_shear, last - first)"""
    d_coordination: float
    """coordination number, last - first [contacts per grain]"""
    cement_share: float
    """sigma^b_x / sigma_x at h [-]: the share of sigma_x the cement held"""
    k_t: float
    """K_t^DEM [-], the transfer ratio the DEM's end value implies (:func:`implied_k_t`)"""
    k_el: float
    k0_nc: float

    @property
    def gone(self) -> int:
        """Bonds gone over the dissolution, dissolved or broken."""
        return self.dissolved + self.tension + self.shear

    def share(self, count) -> float:
        """A count over the bonds gone [-] (nan where none went)."""
        return count / self.gone if self.gone else math.nan

    @property
    def broken_share(self) -> float:
        """Share of the bonds gone that broke mechanically (tension + shear) [-]."""
        return self.share(self.tension + self.shear)

    def text(self) -> str:
        """The evidence in words, e.g. '380 of 1000 bonds (38 %) broke in shear, 20 (2 %) in
        tension, 600 (60 %) dissolved; coordination -0.40; the cement held 92 % of sigma_x
        at h; K_t 0.210 (K_el 0.258, K0,NC 0.301)'."""
        pct = (lambda c: f"{100 * self.share(c):.0f} %") if self.gone else (lambda c: "-")
        k_t = "K_t -" if math.isnan(self.k_t) else f"K_t {self.k_t:.3f}"
        return (f"{self.shear} of {self.gone} bonds ({pct(self.shear)}) broke in shear, "
                f"{self.tension} ({pct(self.tension)}) in tension, {self.dissolved} "
                f"({pct(self.dissolved)}) dissolved; coordination {self.d_coordination:+.2f}; "
                f"the cement held {100 * self.cement_share:.0f} % of sigma_x at h; {k_t} "
                f"(K_el {self.k_el:.3f}, K0,NC {self.k0_nc:.3f})")


def implied_k_t(run) -> float:
    r"""K_t^DEM = (k0_DEM P - \sigma^u_{x,h}) / \sigma^b_{z,h} [-]: the ratio with which the
    end formula gives the DEM's final k0; nan where the cement held less than
    :data:`CEMENT_HELD` of sigma_z at h."""
    kept_x = _scalar(run, "theory_sigma_x_h") - _scalar(run, "theory_sigma_x_cement")
    cement_z = _scalar(run, "theory_sigma_z_cement")
    if not cement_z >= CEMENT_HELD * abs(_scalar(run, "theory_sigma_z_h")):
        return math.nan
    return (final(run) * run.pressure - kept_x) / cement_z


def evidence(run) -> Evidence:
    """The :class:`Evidence` of a run with theory."""
    counts = [int(round(_gain(run, f"n_broken_{mode}")))
              for mode in ("dissolution", "tension", "shear")]
    sigma_x = _scalar(run, "theory_sigma_x_h")
    share = _scalar(run, "theory_sigma_x_cement") / sigma_x if sigma_x else math.nan
    return Evidence(*counts, _gain(run, "coordination"), share, implied_k_t(run),
                    _scalar(run, "theory_k_el"), _scalar(run, "theory_k0_nc"))


def mechanism(run) -> str:
    """The mechanism of a miss with its evidence (the rules of the module docstring), e.g.
    'chain collapse (DEM - end K_el -0.045): 380 of 1000 bonds (38 %) broke in shear, 20
    (2 %) in tension, 600 (60 %) dissolved; coordination -0.40; ...';
    '-' where the DEM's final lies within :data:`MISS` of the better end value (a miss
    exactly at MISS is within)."""
    comparison, ev = compare(run), evidence(run)
    if not abs(comparison.best) > MISS:
        return "-"
    if ev.d_coordination <= -COORDINATION_DROP:
        name = "chain collapse"
    elif min(ev.k_el, ev.k0_nc) <= ev.k_t <= max(ev.k_el, ev.k0_nc):
        name = "transfer between elastic and virgin"
    elif ev.broken_share >= BROKEN_SHARE:
        name = f"bonds failed in {'shear' if ev.shear >= ev.tension else 'tension'}"
    elif not ev.cement_share >= CEMENT_HELD or math.isnan(ev.k_t):
        name = "skeleton's own change"
    elif ev.k_t < min(ev.k_el, ev.k0_nc):
        name = "transfer stiffer than elastic"
    else:
        name = "transfer softer than virgin"
    return f"{name} (DEM - end {comparison.better} {comparison.best:+.3f}): {ev.text()}"


def _case(run, seeds):
    """The run's label, naming seed 0 too where the study has several seeds."""
    text = label(run)
    return f"{text}, seed 0" if len(seeds) > 1 and not run.seed else text


TABLE_HEADER = (
    "case", "DEM final k0 [-]", "attractor bracket, low-high [-]",
    "final in bracket", "end K_t=K_el [-]", "DEM - end K_el [-]", "end K_t=K0,NC [-]",
    "DEM - end K0,NC [-]", "max |DEM - curve K_el| [-]", "max |DEM - curve K0,NC| [-]",
    "K_t implied [-]", "broken in shear [bonds]", "broken in tension [bonds]",
    "dissolved [bonds]", "coordination change [contacts/grain]",
    "cement share of sigma_x at h [%]", f"mechanism (where |miss| > {MISS:g})")


def theory_table(runs):
    """One row per case and seed with theory: the DEM's final against the bracket and the end
    values, the curves' distance, K_t^DEM, the trackers' evidence and the mechanism."""
    chosen = theory_runs(runs)
    caption = (
        "The DEM against the two-phase theory measured on each case's own packing and its "
        "untreated twin (docs/theory.md section 5), one row per case and seed. Bracket: the "
        "attractors k0_attr = K_c p + K_t (1 - p), p = P_cem/P, for K_t = K_el and K0,NC; "
        "end values (sigma^u_x,h + K_t sigma^b_z,h)/P for both; DEM - end: the miss of the "
        "DEM's final k0; max |DEM - curve|: the largest distance of the DEM's k0 from each "
        "theory curve over the snapshots; K_t implied: (k0_DEM P - sigma^u_x,h)/sigma^b_z,h, "
        "the ratio that would give the DEM's end. Bonds broken or dissolved and the "
        "coordination change: last minus first snapshot of the dissolution; cement share: "
        "sigma^b_x / sigma_x at h. Mechanism, where the miss against the better end value "
        f"exceeds {MISS:g}, the first of: chain collapse (coordination fell by >= "
        f"{COORDINATION_DROP:g}); transfer between elastic and virgin (K_t implied between "
        "K_el and K0,NC); bonds failed in shear/tension (>= "
        f"{100 * BROKEN_SHARE:.0f} % of the bonds gone broke mechanically); skeleton's own "
        f"change (the cement held < {100 * CEMENT_HELD:.0f} % of sigma_x at h); transfer "
        "stiffer than elastic (K_t implied below both) or softer than virgin (above both). K_t "
        f"implied is given where the cement held >= {100 * CEMENT_HELD:.0f} % of sigma_z at h.")
    if not chosen:
        return Table("theory", f"{caption} Not measured: {NOT_ON}.", TABLE_HEADER, [])
    seeds = values(chosen, "seed")
    rows = []
    for run in chosen:
        c, ev = compare(run), evidence(run)
        rows.append((_case(run, seeds), f"{c.final:.4f}",
                     f"{c.bracket[0]:.4f}-{c.bracket[1]:.4f}", c.in_bracket,
                     f"{c.end_el:.4f}", f"{c.miss_el:+.4f}", f"{c.end_nc:.4f}",
                     f"{c.miss_nc:+.4f}", _text(c.distance_el), _text(c.distance_nc),
                     _text(ev.k_t), str(ev.shear), str(ev.tension), str(ev.dissolved),
                     f"{ev.d_coordination:+.2f}", f"{100 * ev.cement_share:.1f}",
                     mechanism(run)))
    named = sum(row[-1] != "-" for row in rows)
    caption += (f" {named} of {len(rows)} rows miss by more than {MISS:g}. "
                f"Cases: {describe(chosen)}.")
    return Table("theory", caption, TABLE_HEADER, rows)


def _text(value, digits=4):
    return "-" if not np.isfinite(value) else f"{value:.{digits}f}"


def statistics(misses):
    """(n, mean, sd, largest |miss|) of a set of misses [-] (sd nan for one)."""
    misses = np.asarray(misses, float)
    sd = float(misses.std(ddof=1)) if misses.size > 1 else math.nan
    return misses.size, float(misses.mean()), sd, float(np.abs(misses).max())


SUMMARY_HEADER = ("by", "value", "n (cases x seeds)", "mean DEM - end K0,NC [-]",
                  "sd DEM - end K0,NC [-]", "largest |DEM - end K0,NC| [-]",
                  "mean DEM - end K_el [-]", "sd DEM - end K_el [-]",
                  "largest |DEM - end K_el| [-]")


def summary_table(runs):
    """The misses DEM final - end value (K_t = K0,NC and K_el) pooled over every case and
    seed, then by cementation, pressure, k0_init, model and (where there are several)
    variant: n, mean, sd (n - 1 in the denominator) and the largest |miss| [-]."""
    chosen = theory_runs(runs)
    caption = ("The miss of the DEM's final k0 against the two-phase end values, DEM - end "
               "with K_t = K0,NC and with K_t = K_el, pooled over the seeds and every other "
               "dimension: by cementation, confining pressure, k0_init and stiffness model "
               "(and variant where the study has several); n counts cases x seeds, sd has "
               "n - 1 in its denominator ('-' for one).")
    if not chosen:
        return Table("theory_summary", f"{caption} Not measured: {NOT_ON}.", SUMMARY_HEADER,
                     [])
    misses = {id(run): compare(run) for run in chosen}
    text = {"pressure": lambda p: f"{p / 1e6:g} MPa", "k0_init": "{:g}".format}
    groups = [("all", "-", chosen)]
    for dim in GROUPS:
        found = values(chosen, dim)
        if dim == "variant" and len(found) < 2:
            continue
        for value in (sorted(found) if dim in ("pressure", "k0_init") else found):
            groups.append((dim, text.get(dim, str)(value), select(chosen, **{dim: value})))
    rows = []
    for dim, value, group in groups:
        cells = []
        for tag in ("nc", "el"):
            n, mean, sd, largest = statistics([getattr(misses[id(r)], f"miss_{tag}")
                                               for r in group])
            cells += [f"{mean:+.4f}", _text(sd), f"{largest:.4f}"]
        rows.append((dim, value, str(len(group)), *cells))
    return Table("theory_summary", f"{caption} Cases: {describe(chosen)}.", SUMMARY_HEADER,
                 rows)


def summary_line(runs) -> str:
    """One sentence of the section: how many cases carry the theory, how many end within
    :data:`MISS` of each end value and of the better one, and inside the bracket."""
    chosen = theory_runs(runs)
    if not chosen:
        return f"Not measured: {NOT_ON}."
    comps = [compare(run) for run in chosen]
    n = len(comps)
    within = {tag: sum(abs(getattr(c, f"miss_{tag}")) <= MISS for c in comps)
              for tag in ("el", "nc")}
    better = sum(abs(c.best) <= MISS for c in comps)
    inside = sum(c.in_bracket == "yes" for c in comps)
    return (f"{n} of the study's {len(runs)} runs (cases x seeds) carry the two-phase theory "
            f"measured on their own packing. Their DEM final k0 lies within {MISS:g} of the "
            f"end value with K_t = K0,NC in {within['nc']}, with K_t = K_el in {within['el']}, "
            f"of the better of the two in {better}, and inside the attractor bracket in "
            f"{inside}.")


def _hues(k0s):
    return dict(zip(sorted(k0s), (f"C{n % 10}" for n in range(len(k0s)))))


def k0_theory(runs):
    """The DEM's k0(xi) with the two theory curves (K_t = K0,NC dashed, K_el dotted), one
    panel per cementation (rows) and pressure (columns), colour = k0_init."""
    chosen = select(theory_runs(runs), variant=BASE) or theory_runs(runs)
    caption = ("The DEM's k0 against xi (solid) with the two-phase theory measured on the "
               "same packing, K_t = K0,NC (dashed) and K_t = K_el (dotted), one panel per "
               "cementation (rows) and confining pressure (columns); colour = k0_init.")
    if not chosen:
        return empty("k0_theory", NO_CASE, caption)
    model = "global" if "global" in values(chosen, "model") else values(chosen, "model")[0]
    chosen = select(chosen, model=model)
    caption += f" Main grid, {model} model (the other cases: theory_scatter)."
    panels = sorted({(r.cementation, r.pressure) for r in chosen},
                    key=lambda cp: (list(COLOURS).index(cp[0]) if cp[0] in COLOURS else 99,
                                    cp[1]))
    pressures = sorted(values(chosen, "pressure"))
    hues = _hues(values(chosen, "k0_init"))
    fig, axes = grid_axes(len(panels), ncols=len(pressures), sharex=True, sharey=True)
    for ax, (cementation, pressure) in zip(axes, panels):
        for run in select(chosen, cementation=cementation, pressure=pressure):
            xi, hue = run.data["xi"].values, hues[run.k0_init]
            curve(ax, xi, run.data["k0"], color=hue, ls=CURVE_STYLES["DEM"])
            for tag in ("nc", "el"):
                curve(ax, xi, run.data[f"k0_theory_{tag}"], color=hue, lw=0.8,
                      ls=CURVE_STYLES[tag])
        ax.set(title=f"{cementation}, $P$ = {mpa(pressure)}", xlabel=XI, ylabel="$k_0$ [-]")
    outer_labels(axes)
    keys(fig, [(f"{K0_INIT} {k:g}", {"color": h}) for k, h in hues.items()]
         + [("DEM", {"color": "k", "ls": CURVE_STYLES["DEM"]}),
            ("theory, $K_t = K_{0,NC}$", {"color": "k", "lw": 0.8, "ls": CURVE_STYLES["nc"]}),
            ("theory, $K_t = K_{el}$", {"color": "k", "lw": 0.8, "ls": CURVE_STYLES["el"]})],
         ncols=5, note=hidden(chosen, ("cementation", "pressure", "k0_init")))
    return Plot("k0_theory", fig, f"{caption} Cases: {describe(chosen)}.")


def theory_scatter(runs):
    """The DEM's miss, final k0 - predicted end value, against that end value, K_t = K0,NC
    (left) and K_el (right), every case with theory: 0 (the 1:1 line) and the band
    +-:data:`MISS`."""
    chosen = theory_runs(runs)
    caption = ("The DEM's final k0 against the two-phase end value (sigma^u_x,h + K_t "
               "sigma^b_z,h)/P with K_t = K0,NC (left) and K_t = K_el (right), every case and "
               "seed with theory, as the miss DEM - end value against the end value: the 1:1 "
               f"line is 0, the grey band +-{MISS:g}; colour = cementation, marker = stiffness "
               "model (o global, s constant, ^ local), open markers: variants.")
    if not chosen:
        return empty("theory_scatter", NO_CASE, caption)
    comps = [compare(run) for run in chosen]
    fig, axes = grid_axes(2, ncols=2, size=(3.0, 2.3), sharey=True)
    within = {}
    for ax, tag, name in zip(axes, ("nc", "el"), ("K_{0,NC}", "K_{el}")):
        ax.axhspan(-MISS, MISS, color="0.88", lw=0, zorder=0)
        ax.axhline(0.0, color="0.4", lw=0.7, zorder=1)
        for run, c in zip(chosen, comps):
            ax.plot(getattr(c, f"end_{tag}"), getattr(c, f"miss_{tag}"),
                    MODEL_MARKERS.get(run.model, "D"), color=colour(run), mec="k", mew=0.3,
                    ms=3.5, mfc=colour(run) if run.variant == BASE else "white")
        within[tag] = sum(abs(getattr(c, f"miss_{tag}")) <= MISS for c in comps)
        ax.set(xlabel=f"theory end value, $K_t = {name}$ [-]",
               ylabel="DEM final $k_0$ $-$ end value [-]",
               title=f"$K_t = {name}$: {within[tag]} of {len(comps)} within {MISS:g}")
    outer_labels(axes)
    models = [m for m in MODEL_MARKERS if m in values(chosen, "model")]
    keys(fig, cementation_keys(chosen)
         + [(m, {"color": "0.5", "marker": MODEL_MARKERS[m], "ls": "", "mec": "k", "mew": 0.3})
            for m in models]
         + ([("variant", {"color": "k", "marker": "o", "ls": "", "mfc": "white"})]
            if any(r.variant != BASE for r in chosen) else [])
         + [("DEM = theory (1:1)", {"color": "0.4", "lw": 0.7}),
            (f"$\\pm${MISS:g}", {"color": "0.88", "lw": 5})],
         ncols=5, note=hidden(chosen, ("cementation", "model")))
    caption += (f" Within {MISS:g}: {within['nc']} of {len(comps)} with K0,NC, {within['el']} "
                f"with K_el. Cases: {describe(chosen)}.")
    return Plot("theory_scatter", fig, caption)
