"""How much a study's final k0 moved between two runs of its grid, case by case.

    python benchmarks/grid_change.py OLD/failure.csv NEW/failure.csv

Reads the ``failure.csv`` table that ``debond report`` writes (one row per complete case:
its label, "k0 end" among the columns) of two runs of the same grid, pairs the cases by
label and prints the mean change of the final k0 (new - old) with its sd, the 95 % interval
of the mean (Student's t), how many cases moved by less than 0.01 and the largest move, for
all the cases and by pressure: a Markdown table. Cases complete in one run only are counted
apart. Against the chaos floor of the grid (the same table between two runs whose physics
is the same, only their round-off differs) it says whether a change moved the results.
"""
from __future__ import annotations

import argparse
import csv
import re
import sys
from pathlib import Path

import numpy as np
from scipy import stats


def final_k0(path: Path) -> dict[str, float]:
    """{case label: final k0} of a ``failure.csv`` table."""
    with open(path, newline="") as fh:
        return {row["case"]: float(row["k0 end"]) for row in csv.DictReader(fh)}


def row(label: str, diffs: np.ndarray) -> str:
    """A Markdown row: n, mean, sd, 95 % half-width, within 0.01, largest |change|."""
    n = len(diffs)
    sd = float(np.std(diffs, ddof=1)) if n > 1 else float("nan")
    half = float(stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n)) if n > 1 else float("nan")
    big = float(diffs[np.argmax(np.abs(diffs))])
    return (f"| {label} ({n}) | {diffs.mean():+.4f} | {sd:.4f} | +-{half:.4f} | "
            f"{int(np.sum(np.abs(diffs) < 0.01))} | {big:+.3f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    args = ap.parse_args(argv)
    old, new = final_k0(args.old), final_k0(args.new)
    both = sorted(set(old) & set(new))
    if not both:
        print("debond: error: the two tables have no case in common", file=sys.stderr)
        sys.exit(2)
    diffs = np.array([new[c] - old[c] for c in both])
    pressure = np.array([re.search(r", ([0-9.]+) MPa", c).group(1) for c in both])
    print("| cases | mean change of the final k0 | sd | 95 % interval of the mean | "
          "within 0.01 | largest |")
    print("|---|---|---|---|---|---|")
    print(row("all", diffs))
    for p in sorted(set(pressure), key=float):
        print(row(f"{p} MPa", diffs[pressure == p]))
    only_old, only_new = sorted(set(old) - set(new)), sorted(set(new) - set(old))
    print(f"\ncomplete in the old run only: {len(only_old)} {only_old}")
    print(f"complete in the new run only: {len(only_new)} {only_new}")


if __name__ == "__main__":
    main()
