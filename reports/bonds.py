"""Bonds: rupture modes during the dissolution, and bonds broken during the preparation."""
from typing import NamedTuple

import numpy as np
from matplotlib.figure import Figure

from reports.cases import (Plot, cementation_keys, colour, curve, describe, empty, k0_keys, keys,
                           label, main_runs, style, values)

MODES = (("n_broken_dissolution", "dissolved (A_b <= 0)", "C0"),
         ("n_broken_tension", "broken in tension", "C3"),
         ("n_broken_shear", "broken in shear", "C1"))


class Table(NamedTuple):
    """A table of the report: file stem, caption (plain text), header and rows of text."""

    name: str
    caption: str
    header: tuple
    rows: list


def rupture_modes(runs):
    """Share of the bonds broken mechanically against xi, and the modes at the end."""
    caption = ("Bond rupture modes. Left: share of the bonds of the start of the dissolution "
               "broken mechanically (tension or shear) against xi, main grid, global model "
               "(colour = cementation, line style = k0_init). Right: for every case, the share "
               "of those bonds dissolved, broken in tension and broken in shear at the end.")
    if not runs:
        return empty("rupture_modes", "case", caption)
    height = max(3.5, 0.2 * len(runs) + 1.2)
    fig = Figure(figsize=(12, height), layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=(1, 1.3))
    chosen = main_runs(runs)
    k0s = values(chosen, "k0_init")
    for run in chosen:
        bond0 = max(float(run.data["n_bond"].values[0]), 1.0)
        curve(left, run.data["xi"], run.data["n_broken_loading"] / bond0, color=colour(run),
              ls=style(run, k0s))
    left.set(xlabel="debonding factor xi [-]", ylabel="broken mechanically / bonds at start [-]",
             title="mechanical breakage (main grid, global)")
    start = np.zeros(len(runs))
    for name, text, hue in MODES:
        share = np.array([float(run.data[name].values[-1]) /
                          max(float(run.data["n_bond"].values[0]), 1.0) for run in runs])
        right.barh(range(len(runs)), share, left=start, color=hue)
        start += share
    right.set_yticks(range(len(runs)), [label(run) for run in runs], fontsize="x-small")
    right.invert_yaxis()
    right.set(xlabel="share of the bonds at the start of the dissolution [-]",
              title="modes at the end (every case)")
    keys(fig, [(text, {"color": hue, "lw": 6}) for _, text, hue in MODES]
         + cementation_keys(chosen) + k0_keys(k0s))
    return Plot("rupture_modes", fig, f"{caption} Cases: {describe(runs)}.")


def preparation_table(runs):
    """Bonds made at cementation (step f) and broken during confinement and k0 (g-h)."""
    caption = ("Bonds made at cementation (step f) and left after confinement (g) and after the "
               "lateral loading to k0_init (h), from the preparation record of each case "
               "(prep_ attributes); broken = made - left after h.")
    header = ("case", "made at f", "after g", "after h", "broken g-h", "broken [%]")
    rows = []
    for run in runs:
        made, after_g, after_h = (_count(run, f"prep_n_bond_{k}")
                                  for k in ("cementation", "after_g", "after_h"))
        broken = made - after_h if made is not None and after_h is not None else None
        share = f"{100 * broken / made:.1f}" if broken is not None and made else "-"
        rows.append((label(run), *(_text(v) for v in (made, after_g, after_h, broken)), share))
    return Table("preparation_bonds", f"{caption} Cases: {describe(runs)}.", header, rows)


def _count(run, name):
    if name not in run.data:
        return None
    value = float(run.data[name].item())
    return int(value) if np.isfinite(value) else None


def _text(value):
    return "-" if value is None else str(value)
