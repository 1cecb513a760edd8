"""The cases of a study for the figures: selection, labels, styles, and the theory lines.

A :class:`Run` is one case of :func:`demcore.results.store.open_study`, trimmed to its snapshots.
Figures pick runs with :func:`select`, name them with :func:`label` and :func:`describe`,
and draw each cementation in one colour and each initial k0 in one line style throughout.
"""
import math
from typing import NamedTuple

import matplotlib
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
import numpy as np

from demcore.protocol.params import CEMENTATIONS
from demcore.results.store import BASE, CASE_DIMS, case_data, present_cases
from theory import (NU_WINDOW, bond_share, k0_attr, k0_elastic, k0_elastic_window,
                    two_phase_k0_linear)

NU_THEORY = 0.25
"""Poisson ratio of the drawn two-phase (Vaughan-Kwan) line [-], the window's middle."""

COLOURS = dict(zip(CEMENTATIONS, ["0.4", "C0", "C1", "C2", "C3", "C4"]))
STYLES = ("-", "--", ":", "-.")


class Run(NamedTuple):
    """One case: ``coords`` (a value for each of demcore.results.store.CASE_DIMS) and ``data``
    (xarray Dataset along ``step``, its own snapshots only)."""

    coords: dict
    data: object

    def __getattr__(self, name):
        if name in CASE_DIMS:
            return self.coords[name]
        raise AttributeError(name)


class Plot(NamedTuple):
    """A figure of the report: file stem, matplotlib Figure, and its caption (plain text)."""

    name: str
    figure: object
    caption: str


def load_runs(study):
    """Every case of a study Dataset as a :class:`Run`, in the Dataset's order."""
    return [Run(case, case_data(study, case)) for case in present_cases(study)]


def select(runs, **where):
    """The runs whose coordinates match ``where`` (a value, or a tuple/list of values)."""
    def keep(run):
        return all(run.coords[key] in (value if isinstance(value, (tuple, list)) else (value,))
                   for key, value in where.items())
    return [run for run in runs if keep(run)]


def main_runs(runs, model="global"):
    """The runs of the main grid (variant base) with a stiffness model."""
    return select(runs, variant=BASE, model=model)


def values(runs, dim):
    """The distinct values of one case dimension among runs, in the runs' order."""
    return list(dict.fromkeys(run.coords[dim] for run in runs))


def mpa(pressure):
    """A pressure [Pa] as text in MPa."""
    return f"{pressure / 1e6:g} MPa"


def label(run, dims=("cementation", "pressure", "k0_init", "model")):
    """Short text of a run, e.g. '13MB, 1 MPa, k0 0.7, global' (+ variant and seed if any)."""
    text = {"cementation": run.cementation, "pressure": mpa(run.pressure),
            "k0_init": f"k0 {run.k0_init:g}", "model": run.model}
    parts = [text[d] for d in dims]
    if run.variant != BASE:
        parts.append(run.variant)
    if run.seed:
        parts.append(f"seed {run.seed}")
    return ", ".join(parts)


def describe(runs):
    """The cases a figure draws, for its caption: how many, and the values of each axis."""
    runs = list({tuple(run.coords.values()): run for run in runs}.values())
    if not runs:
        return "no case"
    text = {"pressure": mpa, "k0_init": "{:g}".format}
    ordered = {dim: values(runs, dim) for dim in CASE_DIMS}
    for dim in ("pressure", "k0_init", "seed"):
        ordered[dim] = sorted(ordered[dim])
    axes = "; ".join(f"{dim} {', '.join(text.get(dim, str)(v) for v in ordered[dim])}"
                     for dim in CASE_DIMS)
    return f"{len(runs)} case{'s' * (len(runs) > 1)}: {axes}"


def colour(run):
    return COLOURS.get(run.cementation, "k")


def style(run, k0_values):
    return STYLES[sorted(k0_values).index(run.k0_init) % len(STYLES)]


def pressure_colours(pressures):
    """A viridis colour per pressure, by log pressure."""
    logs = np.log10(sorted(pressures))
    span = max(logs[-1] - logs[0], 1e-12)
    viridis = matplotlib.colormaps["viridis"]
    return {p: viridis(0.85 * (lp - logs[0]) / span) for p, lp in zip(sorted(pressures), logs)}


def curve(ax, x, y, **props):
    """Draw y(x) of one run; a run of a single snapshot shows as a marker."""
    ax.plot(x, y, marker="o" if np.size(x) == 1 else None, **props)


def shade_window(ax):
    """Shade the elastic attractor window nu/(1 - nu), nu in :data:`NU_WINDOW`."""
    lo, hi = k0_elastic_window(*NU_WINDOW)
    ax.axhspan(lo, hi, color="0.85", zorder=0)


def theory_k0(run, xi):
    r"""Two-phase (Vaughan-Kwan) k0(xi) [-] of a run with the global model (theory §2.3).

    .. math:: k_0(\xi) = k_{0,init} + \xi \beta (k_0^{attr} - k_{0,init}),\quad
              \beta = \frac{E_{cem} - E_u}{E_{cem}}

    E_cem and E_u [Pa] from the run's attributes; k0_attr from P_cem/P_conf, the measured
    k0 at cementation (step f) and K_t = nu/(1 - nu) with :data:`NU_THEORY`. None when the
    run lacks what the line needs (no bond stiffness, no record of step f).
    """
    attrs, data = run.data.attrs, run.data
    e_cem, e_u = _number(data, "young_cemented"), attrs.get("young_untreated")
    if not (e_cem and e_u) or e_cem <= e_u:
        return None
    k_t = float(k0_elastic(NU_THEORY))
    sigma_x, sigma_z = _number(data, "prep_after_f_sigma_x"), _number(data, "prep_after_f_sigma_z")
    k_c = sigma_x / sigma_z if sigma_x is not None and sigma_z else k_t
    attractor = k0_attr(p_cem=_number(data, "p_cementation") or 0.0, p_conf=run.pressure,
                        k_c=max(k_c, 0.0), k_t=k_t)
    return two_phase_k0_linear(np.clip(xi, 0.0, 1.0), k0_init=run.k0_init,
                               beta=bond_share(e_u, e_cem - e_u), k0_attractor=attractor)


def empty(name, what, caption):
    """A placeholder figure that says which cases are missing (a report never lacks one)."""
    fig = Figure(figsize=(6, 1.6), layout="constrained")
    ax = fig.subplots()
    ax.text(0.5, 0.5, f"no case to draw: {what}", ha="center", va="center", wrap=True)
    ax.set_axis_off()
    return Plot(name, fig, f"{caption} Not drawn: the study has no {what}.")


def pressure_panels(chosen, **kwargs):
    """One panel per confining pressure: (fig, [(ax, pressure, runs at that pressure)])."""
    pressures = sorted(values(chosen, "pressure"))
    fig, axes = grid_axes(len(pressures), **kwargs)
    return fig, [(ax, p, select(chosen, pressure=p)) for ax, p in zip(axes, pressures)]


def grid_axes(n, ncols=3, size=(4.2, 3.3), **kwargs):
    """A figure (constrained layout) with n panels in rows of at most ncols; returns
    (fig, flat list of n axes)."""
    ncols = max(1, min(ncols, n))
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows + 0.6), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_axis_off()
    return fig, flat[:n]


def keys(fig, entries, ncols=6):
    """One legend below the panels from ``(label, line properties)`` entries, in at most
    ``ncols`` columns and as many as the figure's width holds."""
    handles = [Line2D([], [], **props) for _, props in entries]
    fits = max(1, int(fig.get_figwidth() / 1.9))
    fig.legend(handles, [text for text, _ in entries], loc="outside lower center",
               ncols=min(ncols, fits, len(entries)), fontsize="small", frameon=False)


def cementation_keys(runs):
    """Legend entries of the cementations among runs (their colours)."""
    return [(c, {"color": COLOURS.get(c, "k")}) for c in CEMENTATIONS
            if c in values(runs, "cementation")]


def k0_keys(k0_values):
    """Legend entries of the initial k0 values (their line styles)."""
    return [(f"k0_init {k:g}", {"color": "k", "ls": STYLES[n % len(STYLES)]})
            for n, k in enumerate(sorted(k0_values))]


def _number(data, name):
    """A per-case variable (or attribute) of a run as a float, None if absent or NaN."""
    value = data[name].item() if name in data else data.attrs.get(name)
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None
