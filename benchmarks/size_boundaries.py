"""The size study with both boundaries: final k0 against N, walls and periodic cell.

    python benchmarks/size_boundaries.py RESULTS_DIR [RESULTS_DIR ...]
        [--walls docs/study_size/size.csv] [-o docs/periodic_size]

RESULTS_DIR is a sweep of ``studies/size_periodic.toml`` (its ``*.nc`` files, read
directly; several folders are read together, e.g. one variant swept later); ``--walls`` the table of ``studies/size.toml`` (N 200-3000 between walls, as
``debond report`` writes it). Prints three markdown tables: the final k0 against N per
boundary (mean, sd, n, and the difference from the largest N with its 95 % interval and the
verdict of ``reports.size.stands_for``); the smallest N that stands for the largest, per case
and boundary; the walls' bias (walls minus periodic) at each N with both. Draws the figure
(200 dpi PNG and PDF).
"""
from __future__ import annotations

import argparse
import csv
import glob
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from reports.size import stands_for, summary, welch  # noqa: E402


def load(folders):
    """{(cementation, k0_init, boundary): {N: [final k0 of each complete seed]}} of the
    results in ``folders``."""
    import xarray as xr

    out = {}
    for path in sorted(p for folder in folders for p in glob.glob(f"{folder}/*.nc")):
        with xr.open_dataset(path) as ds:
            if ds.attrs.get("status") != "complete":
                continue
            key = (ds.attrs["cementation"], float(ds.attrs["k0_init"]),
                   ds.attrs.get("boundary", "walls"))
            out.setdefault(key, {}).setdefault(int(ds.attrs["grains"]), []).append(
                float(ds.k0.values[-1]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="+")
    ap.add_argument("--walls", default=str(ROOT / "docs" / "study_size" / "size.csv"))
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "periodic_size"))
    args = ap.parse_args(argv)
    runs = load(args.results)
    walls_old = {}
    for row in csv.DictReader(open(args.walls)):
        walls_old[(row["cementation"], float(row["k0_init"]), int(row["N"]))] = (
            int(row["seeds"]), float(row["final k0 mean"]), float(row["sd"]))
    # summaries per (case, boundary, N): this sweep, and the walls' earlier study
    table = {}
    for (cem, k0, bound), by_n in runs.items():
        for n, ks in by_n.items():
            table[(cem, k0, bound, n)] = summary(ks)
    for (cem, k0, n), s in walls_old.items():
        table.setdefault((cem, k0, "walls", n), s)
    cases = sorted({(c, k) for c, k, _, _ in table})
    print("| cementation | k0_init | boundary | N | seeds | final k0 mean | sd | "
          "mean - mean(N max) | 95% half-width | within 0.01 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    smallest = {}
    for cem, k0 in cases:
        for bound in ("periodic", "walls"):
            ns = sorted(n for c, k, b, n in table if (c, k, b) == (cem, k0, bound))
            if not ns:
                continue
            ref = table[(cem, k0, bound, ns[-1])]
            best = None
            verdicts = {}
            for n in ns:
                s = table[(cem, k0, bound, n)]
                if n == ns[-1]:
                    verdicts[n] = ("", "", "reference")
                    continue
                if s[0] > 1 and ref[0] > 1:
                    diff, half = welch(s, ref)
                    ok = stands_for(diff, half)
                    verdicts[n] = (f"{diff:+.4f}", f"{half:.4f}", "yes" if ok else "no")
                else:
                    verdicts[n] = ("", "", "-")
            for n in reversed(ns[:-1]):
                if verdicts[n][2] != "yes":
                    break
                best = n
            smallest[(cem, k0, bound)] = (best, ns[-1])
            for n in ns:
                s = table[(cem, k0, bound, n)]
                print(f"| {cem} | {k0:g} | {bound} | {n} | {s[0]} | {s[1]:.4f} | "
                      f"{s[2]:.4f} | " + " | ".join(verdicts[n]) + " |")
    print()
    print("| cementation | k0_init | boundary | largest N | smallest N within 0.01 of it |")
    print("|---|---|---|---|---|")
    for (cem, k0, bound), (best, top) in sorted(smallest.items()):
        print(f"| {cem} | {k0:g} | {bound} | {top} | {best if best else 'none below it'} |")
    print()
    print("| cementation | k0_init | N | walls (n) | periodic (n) | walls - periodic | "
          "95% half-width |")
    print("|---|---|---|---|---|---|---|")
    for cem, k0 in cases:
        for n in sorted({n for c, k, b, n in table if (c, k) == (cem, k0)}):
            w, p = table.get((cem, k0, "walls", n)), table.get((cem, k0, "periodic", n))
            if w is None or p is None or w[0] < 2 or p[0] < 2:
                continue
            diff, half = welch(w, p)
            print(f"| {cem} | {k0:g} | {n} | {w[1]:.4f} ({w[0]}) | {p[1]:.4f} ({p[0]}) | "
                  f"{diff:+.4f} | {half:.4f} |")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from reports.cases import COLOURS
    from reports.style import save

    fig, axes = plt.subplots(1, 2, figsize=(7.0, 2.8), sharey=True, layout="constrained")
    for ax, k0 in zip(axes, sorted({k for _, k in cases})):
        for cem in sorted({c for c, k in cases if k == k0}):
            for bound, marker, ls in (("walls", "s", "--"), ("periodic", "o", "-")):
                ns = sorted(n for c, k, b, n in table if (c, k, b) == (cem, k0, bound))
                if not ns:
                    continue
                s = [table[(cem, k0, bound, n)] for n in ns]
                ax.errorbar(ns, [x[1] for x in s], yerr=[x[2] if x[0] > 1 else 0 for x in s],
                            color=COLOURS.get(cem, "k"), marker=marker, ls=ls, ms=4, capsize=2,
                            mfc="white" if bound == "walls" else COLOURS.get(cem, "k"),
                            label=f"{cem}, {bound}")
        ax.set_xscale("log")
        ax.set(title=f"$k_{{0,init}}$ = {k0:g}, 1 MPa", xlabel="grains $N$")
    axes[0].set_ylabel("final $k_0$ [-]")
    axes[1].legend(fontsize=7)
    save(fig, Path(args.output))
    print(f"figure: {args.output}.png")


if __name__ == "__main__":
    main()
