"""The effect of each variant of a sweep against its base, over seeds: final k0 and DEM steps.

    debond sweep studies/switches.toml --out DIR          # or studies/check_interval.toml
    python benchmarks/variant_effect.py DIR [DIR ...]     # two markdown tables
    python benchmarks/variant_effect.py DIR --base "servo_law=constant"

Each variant of the sweep (one of the authors' script's choices switched on, a speed knob
set) is compared with the cases of the same cementation, pressure, k0_init, model and seeds
without it (variant ``base``), over the seeds of every folder given (a study and its
added seeds). A case's variant label names the parameters that set it apart from its
preset (``results.store.variant_labels``): where a study's ``[common]`` moves its grid off
the preset, ``--base`` names the grid's label, e.g. ``"boundary=periodic,
servo_law=constant"`` for ``studies/servo_stiffness_cell.toml``. The same seed draws the
same grains, so a pair differs by the variant and by chaos, and by the packing too where
the variant acts in the preparation.

- Final k0: per variant the number of seeds n, the mean final k0 of each side, the mean of
  the paired differences with its 95 % interval (Student's t, n - 1 degrees of freedom), and
  the seed sd of the base side.
- Cost: the mean DEM steps of each phase (c, d, e, g, h of the preparation, the dissolution)
  over the same seeds, each with its ratio to the base. Steps do not depend on the load of
  the machine; the wall time of a step does not depend on the variant for these knobs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_study import PHASES  # noqa: E402  (c, d, e, g, h, dissolution)


def steps(run) -> dict:
    """DEM steps of each preparation phase and of the dissolution of one run."""
    out = {ph: float(run.data[f"prep_phase_{ph}_steps"].values) for ph in PHASES
           if f"prep_phase_{ph}_steps" in run.data}
    it = np.asarray(run.data["iterations"].values, float)
    it = it[np.isfinite(it)]
    out["dissolution"] = float(it[-1] - it[0]) if it.size else np.nan
    return out


def collect(directory):
    """{(cementation, model, pressure, k0_init): {variant: {seed: (final k0, steps)}}} of the
    complete cases of a sweep folder (``variant``: the parameters that set a case apart,
    ``demcore.open_study``)."""
    from demcore.results.store import open_study
    from reports.cases import load_runs
    from reports.findings import final

    out = {}
    for run in load_runs(open_study(directory, lazy=False)):
        if str(run.data["status"].values) == "complete":
            key = (str(run.cementation), str(run.model), float(run.pressure),
                   float(run.k0_init))
            out.setdefault(key, {}).setdefault(str(run.variant), {})[int(run.seed)] = (
                final(run), steps(run))
    return out


def main(argv=None):
    from reports.size import paired, summary

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory", nargs="+", help="sweep folders (their seeds pooled)")
    ap.add_argument("--base", default="base",
                    help="the variant label the others are compared with (default: base, "
                         "the preset's values)")
    args = ap.parse_args(argv)
    groups = {}
    for directory in args.directory:
        for key, runs in collect(directory).items():
            for variant, seeds in runs.items():
                groups.setdefault(key, {}).setdefault(variant, {}).update(seeds)
    print("| variant | case | n | final k0, on | off | on - off | 95 % half-width | "
          "seed sd (off) |")
    print("|---|---|---|---|---|---|---|---|")
    cost = []
    for (cem, model, pressure, k0), runs in sorted(groups.items()):
        off = runs.get(args.base, {})
        case = f"{cem}, {model}, {pressure / 1e6:g} MPa, from {k0:g}"
        for variant in sorted(v for v in runs if v != args.base):
            on = runs[variant]
            both = sorted(set(on) & set(off))
            if not both:
                continue
            n, diff, half = paired({s: on[s][0] for s in both}, {s: off[s][0] for s in both})
            _, m_on, _ = summary([on[s][0] for s in both])
            _, m_off, sd = summary([off[s][0] for s in both])
            print(f"| {variant} | {case} | {n} | {m_on:.4f} | {m_off:.4f} | {diff:+.4f} | "
                  f"{half:.4f} | {sd:.4f} |")
            phases = [ph for ph in PHASES if ph in off[both[0]][1]]
            mean = {side: {ph: np.mean([runs_[s][1][ph] for s in both]) for ph in phases}
                    for side, runs_ in (("on", on), ("off", off))}
            cost.append((variant, case, len(both), phases, mean))
    print("\nDEM steps per phase, mean over the same seeds: variant (ratio to base)\n")
    for variant, case, n, phases, mean in cost:
        cells = " ".join(f"{ph} {mean['on'][ph]:.0f} ({mean['on'][ph] / mean['off'][ph]:.2f});"
                         for ph in phases if mean["off"][ph] > 0)
        total_on, total_off = sum(mean["on"].values()), sum(mean["off"].values())
        print(f"- {variant}, {case}, n {n}: {cells} all {total_on:.0f} "
              f"({total_on / total_off:.2f})")


if __name__ == "__main__":
    main()
