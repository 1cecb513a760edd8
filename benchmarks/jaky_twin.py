"""Jaky's K0 = 1 - sin phi' beside the virgin oedometric ratio K0,NC of the same packing: the
untreated twins a study's theory stage stored (``theory = "on"``, ``NAME.twin.npz``), each
probed in triaxial compression from its state at the end of its virgin loading.

    python benchmarks/jaky_twin.py FOLDER [--csv FILE]

Per twin: K0,NC (its record: Delta sigma_x / Delta sigma_z over the loading P -> (E_cem/E_u) P),
the triaxial's peak and end (sigma_x held, z shortened to probe_strain at the case's inertial
number), phi' = asin((sigma_1 - sigma_3) / (sigma_1 + sigma_3)) at each (a cohesionless
packing: c = 0), and Jaky's 1 - sin phi' (theory.elastic.jaky) with both. Then, over the
twins of each cementation and pressure (the seeds), the difference Jaky - K0,NC: n, mean and
its 95 % interval (Student, n - 1). Laboratory tests on normally consolidated sands are
quoted as within about 0.05 of Jaky (a figure, not a source checked here); nothing is tuned
toward it. The last line is JSON.
"""
import argparse
import csv
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from demcore.experiment import probe_state  # noqa: E402
from demcore.results.checkpoint import load_checkpoint  # noqa: E402
from theory.elastic import jaky  # noqa: E402


def friction_angle(sigma_1, sigma_3):
    """phi' [rad] of a cohesionless circle: sin phi' = (sigma_1 - sigma_3)/(sigma_1 + sigma_3)."""
    return math.asin((sigma_1 - sigma_3) / (sigma_1 + sigma_3))


def twin_row(path: Path) -> dict:
    """K0,NC, the triaxial's phi' at its peak and its end, and Jaky's K0 with each."""
    _, meta = load_checkpoint(path)
    record, params = meta["record"]["twin"], meta["params"]
    ds = probe_state(path, {"probe_paths": "triaxial"})
    tri = ds.sel(path="triaxial").isel(probe_xi=0)
    s1, s3 = float(tri.probe_sigma_1), float(tri.probe_sigma_3)
    q_end = float(tri.probe_q_end)
    sx_end = float(tri.probe_curve_sigma_x.dropna("record")[-1])
    peak = friction_angle(s1, s3) if math.isfinite(s1) else math.nan
    end = friction_angle(sx_end + q_end, sx_end)
    return dict(twin=path.name, cementation=params["cementation"],
                pressure=float(params["pressure"]), seed=int(params["seed"]),
                k0_nc=float(record["k0_nc"]), outcome=str(tri.probe_outcome.item()),
                phi_peak_deg=math.degrees(peak), phi_end_deg=math.degrees(end),
                jaky_peak=float(jaky(peak)) if math.isfinite(peak) else math.nan,
                jaky_end=float(jaky(end)), steps=int(tri.probe_steps),
                wall_time_s=float(tri.probe_wall_time))


def interval(values):
    """(n, mean, low, high) of the mean with its 95 % Student interval (NaN bounds for n < 2)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    n = len(v)
    if n < 2:
        return n, float(v.mean()) if n else math.nan, math.nan, math.nan
    half = stats.t.ppf(0.975, n - 1) * v.std(ddof=1) / math.sqrt(n)
    return n, float(v.mean()), float(v.mean() - half), float(v.mean() + half)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--csv", type=Path, default=None, help="write the per-twin rows here")
    args = ap.parse_args(argv)
    twins = sorted(args.folder.glob("*.twin.npz"))
    if not twins:
        sys.exit(f"jaky_twin: error: no *.twin.npz in '{args.folder}' (run a study with "
                 "theory = \"on\")")
    rows = []
    for path in twins:
        rows.append(twin_row(path))
        r = rows[-1]
        print(f"{r['cementation']:5s} {r['pressure'] / 1e6:4g} MPa s{r['seed']}: K0,NC "
              f"{r['k0_nc']:.3f}, phi' peak {r['phi_peak_deg']:.1f} deg ({r['outcome']}), end "
              f"{r['phi_end_deg']:.1f} deg; Jaky {r['jaky_peak']:.3f} (peak), "
              f"{r['jaky_end']:.3f} (end); {r['steps']} steps {r['wall_time_s']:.0f} s",
              flush=True)
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    groups = defaultdict(list)
    for r in rows:
        groups[r["cementation"], r["pressure"]].append(r)
    summary = []
    print("\ncementation  P [MPa]  n  K0,NC  Jaky(peak) - K0,NC [95 %]   Jaky(end) - K0,NC [95 %]")
    for (cem, p), group in sorted(groups.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        d_peak = interval([r["jaky_peak"] - r["k0_nc"] for r in group])
        d_end = interval([r["jaky_end"] - r["k0_nc"] for r in group])
        k0_nc = float(np.mean([r["k0_nc"] for r in group]))
        summary.append(dict(cementation=cem, pressure=p, n=d_peak[0], k0_nc=k0_nc,
                            jaky_peak_minus_k0_nc=d_peak[1:], jaky_end_minus_k0_nc=d_end[1:]))
        print(f"{cem:11s}  {p / 1e6:7g}  {d_peak[0]}  {k0_nc:.3f}  {d_peak[1]:+.3f} "
              f"[{d_peak[2]:+.3f}, {d_peak[3]:+.3f}]   {d_end[1]:+.3f} "
              f"[{d_end[2]:+.3f}, {d_end[3]:+.3f}]")
    every = interval([r["jaky_peak"] - r["k0_nc"] for r in rows])
    print(f"all twins: n {every[0]}, Jaky(peak) - K0,NC {every[1]:+.3f} "
          f"[{every[2]:+.3f}, {every[3]:+.3f}]")
    print(json.dumps(dict(rows=len(rows), groups=summary)))


if __name__ == "__main__":
    main()
