"""The effect of each of the authors' script's choices on the final k0, over seeds (issue 14).

    debond sweep studies/switches.toml --out DIR
    python benchmarks/switches.py DIR            # a markdown table

Each variant of ``studies/switches.toml`` switches one choice on against the runs of the
same seeds, model and pressure without it (the cases whose variant is ``base``).
The same seed draws the same grains, so a pair differs by the switch and by chaos: per switch
the table gives the number of seeds n, the mean final k0 of each side, the mean of the paired
differences with its 95 % interval (Student's t, n - 1 degrees of freedom), and the seed sd of
the reference side.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

def finals(directory):
    """{(model, pressure): {variant: {seed: final k0}}} of the complete cases of a sweep
    folder (``variant``: the parameters that set a case apart, ``demcore.open_study``)."""
    from demcore.results.store import open_study
    from reports.cases import load_runs
    from reports.findings import final

    out = {}
    for run in load_runs(open_study(directory, lazy=False)):
        if str(run.data["status"].values) == "complete":
            group = out.setdefault((str(run.model), float(run.pressure)), {})
            group.setdefault(str(run.variant), {})[int(run.seed)] = final(run)
    return out


def main(argv=None):
    from reports.size import paired, summary

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory")
    args = ap.parse_args(argv)
    print("| switch | model, P [MPa] | n | final k0, on | off | on - off | 95 % half-width | "
          "seed sd (off) |")
    print("|---|---|---|---|---|---|---|---|")
    for (model, pressure), runs in sorted(finals(args.directory).items()):
        off = runs.get("base", {})
        for variant in sorted(v for v in runs if v != "base"):
            on = runs[variant]
            both = sorted(set(on) & set(off))
            n, diff, half = paired(on, off)
            _, m_on, _ = summary([on[s] for s in both])
            _, m_off, sd = summary([off[s] for s in both])
            print(f"| {variant} | {model}, {pressure / 1e6:g} | {n} | {m_on:.4f} | "
                  f"{m_off:.4f} | {diff:+.4f} | {half:.4f} | {sd:.4f} |")


if __name__ == "__main__":
    main()
