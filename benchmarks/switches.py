"""The effect of each of the authors' script's choices on the final k0, over seeds (issue 14).

    debond sweep studies/switches.toml --out DIR
    python benchmarks/switches.py DIR            # a markdown table

Each variant of ``studies/switches.toml`` switches one choice on against the runs of the
same seeds without it (the variant ``base``; for ``local_untreated`` the variant ``local``).
The same seed draws the same grains, so a pair differs by the switch and by chaos: per switch
the table gives the number of seeds n, the mean final k0 of each side, the mean of the paired
differences with its 95 % interval (Student's t, n - 1 degrees of freedom), and the seed sd of
the reference side.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

REFERENCE = {"local_untreated": "local"}
"""Variant -> the variant it is measured against (default: base)."""


def finals(directory):
    """{variant: {seed: final k0}} of the complete cases of a sweep folder."""
    from demcore.results.store import open_study
    from reports.cases import load_runs
    from reports.findings import final

    out = {}
    for run in load_runs(open_study(directory, lazy=False)):
        if str(run.data["status"].values) == "complete":
            out.setdefault(run.variant, {})[int(run.seed)] = final(run)
    return out


def paired(on: dict, off: dict):
    """(n, mean on, mean off, mean of on - off, its 95 % half-width, sd of off) over the seeds
    both sides have."""
    seeds = sorted(set(on) & set(off))
    a, b = np.array([on[s] for s in seeds]), np.array([off[s] for s in seeds])
    n = len(seeds)
    if n == 0:
        return 0, *(np.nan,) * 5
    d = a - b
    half = stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n) if n > 1 else np.nan
    sd = b.std(ddof=1) if n > 1 else np.nan
    return n, a.mean(), b.mean(), d.mean(), half, sd


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory")
    args = ap.parse_args(argv)
    runs = finals(args.directory)
    print("| switch | n | final k0, on | off | on - off | 95 % half-width | seed sd (off) |")
    print("|---|---|---|---|---|---|---|")
    for variant in sorted(v for v in runs if v != "base" and v not in REFERENCE.values()):
        ref = REFERENCE.get(variant, "base")
        n, on, off, diff, half, sd = paired(runs[variant], runs.get(ref, {}))
        print(f"| {variant} (against {ref}) | {n} | {on:.4f} | {off:.4f} | {diff:+.4f} | "
              f"{half:.4f} | {sd:.4f} |")


if __name__ == "__main__":
    main()
