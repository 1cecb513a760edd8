"""Run time against the error each speed knob causes in k0(xi).

    python benchmarks/time_vs_error.py [--grains N] [--seeds S] [--knobs a,b] [--out DIR]

A reference (13MB, 1 MPa, k0_init 0.2 and 0.7, global model) is run with tight settings;
then each knob is varied alone: time-step factor, equilibrium check interval and
unbalanced-force tolerance, dissolution increment, damping, servo gain, neighbour skin, grain
count. For each setting: run time and the error in k0(xi) against the reference (RMS over a
common xi grid, and the final k0), beside the seed-to-seed scatter of the reference (the
error floor no setting needs to beat). Writes ``DIR/time_vs_error.csv`` and a Pareto plot
``DIR/time_vs_error.png``; prints the table.
"""
from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from demcore.experiment import run_case  # noqa: E402
from demcore.params import make_case  # noqa: E402

#: the reference: tight settings (fine increments, paper tolerances, 11 checks, no damping)
REFERENCE = dict(dt_factor=0.3, dA_early=0.02, dA_late=0.05, tol_unbalanced=0.01,
                 min_checks=11, damping=0.0)
#: each knob and the values tried (all else at the reference)
KNOBS = {
    "dt_factor": [0.45, 0.6, 0.9],
    "check_interval": [200, 1000],
    "tol_unbalanced": [0.02, 0.05],
    "min_checks": [1, 3],
    "dA_early": [0.05, 0.1, 0.2],
    "damping": [0.05, 0.2, 0.4],
    "servo_kp": [3e-9, 1e-8, 3e-8],
    "skin_factor": [0.05, 0.3],
    "grains": [],  # filled from --grains: half and double
}
XI = np.linspace(0.0, 1.0, 41)


def run_one(settings, k0, grains, seed, out):
    p = make_case("13MB", 1e6, k0, model="global", grains=grains, seed=seed, **settings)
    t = time.perf_counter()
    ds = run_case(p, out)
    return time.perf_counter() - t, ds


def curve(ds):
    """k0 on the common xi grid (xi is non-decreasing; interpolate in it)."""
    xi, k0 = ds.xi.values, ds.k0.values
    xi_u, idx = np.unique(xi, return_index=True)
    return np.interp(XI, xi_u, k0[idx])


def errors(ds, ref):
    c, r = curve(ds), curve(ref)
    return float(np.sqrt(np.mean((c - r) ** 2))), float(ds.k0[-1] - ref.k0[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=500)
    ap.add_argument("--seeds", type=int, default=5, help="seeds of the reference scatter")
    ap.add_argument("--knobs", default=",".join(KNOBS), help="comma-separated knob names")
    ap.add_argument("--k0", default="0.2,0.7")
    ap.add_argument("--out", default=str(ROOT / "results" / "time_vs_error"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    KNOBS["grains"] = [args.grains // 2, args.grains * 2]
    rows = []
    for k0 in (float(x) for x in args.k0.split(",")):
        refs = [run_one(REFERENCE, k0, args.grains, s, out) for s in range(args.seeds)]
        t_ref, ref = refs[0]
        scatter = [errors(ds, ref) for _, ds in refs[1:]]
        rms_floor = float(np.sqrt(np.mean([e[0] ** 2 for e in scatter]))) if scatter else np.nan
        fin_floor = float(np.std([float(ds.k0[-1]) for _, ds in refs])) if scatter else np.nan
        rows.append(dict(k0_init=k0, knob="reference", value="", time_s=t_ref, rms=0.0,
                         final=0.0, rms_seed_floor=rms_floor, final_seed_floor=fin_floor))
        for knob in args.knobs.split(","):
            for value in KNOBS[knob]:
                settings = dict(REFERENCE)
                grains = args.grains
                if knob == "grains":
                    grains = value
                else:
                    settings[knob] = value
                t, ds = run_one(settings, k0, grains, 0, out)
                rms, fin = errors(ds, ref)
                rows.append(dict(k0_init=k0, knob=knob, value=value, time_s=t, rms=rms,
                                 final=fin, rms_seed_floor=rms_floor,
                                 final_seed_floor=fin_floor))
                print(f"k0_init {k0}: {knob} = {value}: {t:8.1f} s (x{t_ref / t:.2f}), "
                      f"RMS {rms:.4f}, final {fin:+.4f} (seed floor RMS {rms_floor:.4f})",
                      flush=True)
    with open(out / "time_vs_error.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot(rows, out / "time_vs_error.png")
    print(f"table: {out / 'time_vs_error.csv'}")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for knob in sorted({r["knob"] for r in rows}):
        sel = [r for r in rows if r["knob"] == knob]
        ax.scatter([r["time_s"] for r in sel], [max(r["rms"], 1e-4) for r in sel], label=knob)
    floor = np.nanmean([r["rms_seed_floor"] for r in rows])
    ax.axhline(floor, color="k", ls="--", label="seed scatter (reference)")
    ax.set(xscale="log", yscale="log", xlabel="run time [s]", ylabel="RMS error of k0(xi) [-]",
           title="Run time against error, one knob at a time")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
