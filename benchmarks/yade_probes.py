"""debond's strength probes beside YADE's: the same sample, and over seeds.

    python benchmarks/yade_probes.py same FOLDER [FOLDER ...]
    python benchmarks/yade_probes.py run OUT [--grains 500] [--seeds 3] [--first-seed 1]
                                     [--boundary walls|periodic] [--jobs 2]
    python benchmarks/yade_probes.py report OUT
    python benchmarks/yade_probes.py pack FOLDER RECORD.json [--state STATE.npz]

Needs YADE for ``run`` (never for the tests). ``FOLDER`` is a run of
``benchmarks/yade_driver.py CASE.json FOLDER --probe=active,triaxial`` (its ``after_h.npz``
and ``probe_PATH[_SERVO].json``, YADE's record of each path from that state,
``demcore.protocol.probes.drive``'s rules in YADE).

``same``: debond drives each recorded path from YADE's state after h
(``demcore.yade.cases.oedometer_from_yade``), as it is and with its most connected grain
moved along x by each of KICKS of its radius (the chaos floor, as ``benchmarks/yade_compare.py
same`` measures it, with more kicks);
per path it prints the records compared, the largest difference of the curves (sigma_x,
sigma_y, sigma_z over the branch's sigma_z, eps_v) over its bound, max(1e-12, 10 x the floor
reached by that record: ``validation/test_yade_probes.py``'s rule), the RMS difference beside
the floor's, and the peak (K_a, or the triaxial's q_peak) of both codes with its floor (the
runs cached in ``FOLDER/same_probes.json``).

``pack``: the driver's records of FOLDER in one JSON file (``{path}`` between walls,
``{path}_{servo}`` in the cell), the validation fixtures' format (``validation/data/README.md``),
and with ``--state`` its state after h as a compressed copy (the same arrays).

``run``: per seed YADE prepares the case (13MB, 1 MPa, k0_init 0.7, the global model,
preset ``fast``) and drives the active and triaxial paths from its state after h; debond
drives the same paths from YADE's state (the same sample) and from its own preparation of
the same seed (``OUT/debond/``). ``report`` gives, for K_a and q_peak, each code's mean and
the differences paired by seed with their 95 % interval (Student, n - 1), against the
bars 0.01 (K_a) and 2 % (q_peak over YADE's).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: the kicks of the chaos floor [grain radius]: yade_compare's +-1e-12 and a decade around it
#: (validation/test_yade_probes.py says why a path needs more than two)
KICKS = (1e-12, -1e-12, 3e-12, -3e-12, 3e-13, -3e-13)
PATHS = ("active", "triaxial")
QUANTITIES = ("sigma_x", "sigma_y", "sigma_z", "eps_v")
BAR_K_A = 0.01
BAR_Q = 0.02  # relative to YADE's q_peak


def debond_path(state, path, kick=0.0):
    """debond's :func:`demcore.protocol.probes.drive` of ``path`` from YADE's state after h
    (``state``: its file), the grain with most contacts moved by ``kick`` of its radius."""
    from demcore.protocol.params import CaseParams
    from demcore.protocol.probes import drive
    from demcore.yade.cases import oedometer_from_yade
    from demcore.yade.states import load_fixture

    meta, _ = load_fixture(state)
    params = CaseParams.from_attrs(meta["params"])
    oedo, _ = oedometer_from_yade(state, params)
    if kick:
        oedo.sim.kick(kick)
    return drive(oedo, path)


def as_record(result) -> dict:
    """A :class:`~demcore.protocol.probes.PathResult` as the driver's record (JSON)."""
    return dict(path=result.path, outcome=result.outcome, ratio=result.ratio,
                q_peak=result.q_peak, strain_peak=result.strain_peak, steps=result.steps,
                rate=result.rate, bonds_broken=result.bonds_broken,
                curves={k: [float(x) for x in v] for k, v in result.curves.items()})


def label(kick) -> str:
    return "debond" if kick == 0.0 else f"kick{kick:+g}"


def kicked(state, path, cache=None, kicks=KICKS) -> dict:
    """{'debond', 'kick+1e-12', ...}: debond's records of ``path`` from ``state``, as it is
    and with each of ``kicks`` (cached in the JSON file ``cache`` under the path's name)."""
    store = json.loads(Path(cache).read_text()) if cache and Path(cache).exists() else {}
    runs = store.setdefault(path, {})
    missing = [k for k in (0.0, *kicks) if label(k) not in runs]
    for k in missing:
        runs[label(k)] = as_record(debond_path(state, path, k))
    if missing and cache:
        Path(cache).write_text(json.dumps(store))
    return {label(k): runs[label(k)] for k in (0.0, *kicks)}


def peak(record) -> float:
    """K_a of an active path, q_peak [Pa] of a triaxial one."""
    return record["ratio"] if record["path"] != "triaxial" else record["q_peak"]


def compare(yade: dict, runs: dict) -> dict:
    """The curves of YADE's record ``yade`` beside debond's (``runs``: :func:`kicked`), over
    the records both have: per quantity of :data:`QUANTITIES` the differences |debond - YADE|
    per record (stresses over the branch's sigma_z), the chaos floor per record (the larger
    kicked run's difference there) and its running maximum (the floor reached by then);
    the RMS of the difference and of the floor; the peak of each code and its floor."""
    scale = yade["sigma0"][2]
    ours = runs["debond"]["curves"]
    n = min(len(yade["curves"]["strain"]), *(len(r["curves"]["strain"]) for r in runs.values()))
    out = dict(records=n, records_yade=len(yade["curves"]["strain"]),
               records_debond=len(ours["strain"]),
               strain_apart=float(np.max(np.abs(np.array(ours["strain"][:n])
                                                - np.array(yade["curves"]["strain"][:n])))))
    for q in QUANTITIES:
        s = 1.0 if q == "eps_v" else scale
        d = np.array(ours[q][:n])
        diff = np.abs(d - np.array(yade["curves"][q][:n])) / s
        floor = np.max([np.abs(np.array(runs[k]["curves"][q][:n]) - d) / s
                        for k in runs if k != "debond"], axis=0)
        out[q] = dict(diff=diff.tolist(), floor=floor.tolist(),
                      reached=np.maximum.accumulate(floor).tolist(),
                      rms=float(np.sqrt(np.mean(diff ** 2))),
                      rms_floor=float(max(np.sqrt(np.mean(
                          ((np.array(runs[k]["curves"][q][:n]) - d) / s) ** 2))
                          for k in runs if k != "debond")))
    p = peak(runs["debond"])
    out["peak"] = dict(yade=peak(yade), debond=p,
                       floor=max(abs(peak(runs[k]) - p) for k in runs if k != "debond"),
                       outcome_yade=yade["outcome"], outcome_debond=runs["debond"]["outcome"])
    return out


def same_table(folders):
    """The same-sample table of driver folders (the module's docstring)."""
    print("| run | path | records (YADE, debond) | largest difference over its bound "
          "max(1e-12, 10 x the floor reached) (quantity, record) | largest difference, "
          "sigma_z / sigma_z0 | RMS sigma_x, sigma_z (floor's RMS) | peak YADE | peak debond | "
          "difference | floor |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for folder in map(Path, folders):
        for file in sorted(folder.glob("probe_*.json")):
            yade = json.loads(file.read_text())
            runs = kicked(folder / "after_h.npz", yade["path"], folder / "same_probes.json")
            c = compare(yade, runs)
            worst = (0.0, "", 0)
            for q in QUANTITIES:
                d = np.array(c[q]["diff"])
                r = np.maximum(10.0 * np.array(c[q]["reached"]), 1e-12)  # tolerances.yade
                k = int(np.argmax(d / r))
                worst = max(worst, (float(d[k] / r[k]), q, k))
            rms = ", ".join(f"{c[q]['rms']:.1e} ({c[q]['rms_floor']:.1e})"
                            for q in ("sigma_x", "sigma_z"))
            pk = c["peak"]
            fmt = (lambda v: f"{v:.4f}") if yade["path"] != "triaxial" else (
                lambda v: f"{v / 1e6:.4f} MPa")
            print(f"| {folder.name} ({yade.get('servo', '')}) | {yade['path']} | "
                  f"{c['records_yade']}, {c['records_debond']} | {worst[0]:.2f} ({worst[1]}, "
                  f"{worst[2]}) | {max(c['sigma_z']['diff']):.1e} | {rms} | "
                  f"{fmt(pk['yade'])} | {fmt(pk['debond'])} | {fmt(pk['debond'] - pk['yade'])} | "
                  f"{fmt(pk['floor'])} |")


# --- over seeds ------------------------------------------------------------------------------
def case(seed, args):
    from demcore.protocol.params import make_case

    return make_case("13MB", 1e6, 0.7, grains=args.grains, preset="fast", seed=seed,
                     boundary=args.boundary)


def _yade(seed, args):
    """YADE's preparation and probes of the seed (skipped where recorded)."""
    from yade_compare import run_driver

    folder = Path(args.out) / "yade" / f"seed{seed}"
    if not all((folder / f"probe_{p}{'_debond' if args.boundary == 'periodic' else ''}.json"
                ).exists() for p in PATHS):
        run_driver(case(seed, args), folder, "--probe=" + ",".join(PATHS))
    return folder


def _debond_own(seed, args):
    """debond's own preparation of the seed and its probes ({path: record}, cached)."""
    from demcore.experiment import load_state, run_case
    from demcore.protocol.oedometer import Oedometer
    from demcore.protocol.probes import drive
    from demcore.protocol.stages import sample_file

    target = Path(args.out) / "debond" / f"seed{seed}.json"
    if target.exists():
        return json.loads(target.read_text())
    params = case(seed, args)
    out = target.parent
    out.mkdir(parents=True, exist_ok=True)
    run_case(params, out, until="h")
    oedo, _ = load_state(out / sample_file(params), params)
    records = {p: as_record(drive(Oedometer.restore(*oedo.state(), params), p)) for p in PATHS}
    target.write_text(json.dumps(records))
    return records


def _task(seed, args):
    folder = _yade(seed, args)
    for path in PATHS:  # debond from YADE's state (its floor is the same-sample check's)
        kicked(folder / "after_h.npz", path, folder / "same_probes.json", kicks=())
    _debond_own(seed, args)
    return seed


def run(args):
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    with cf.ProcessPoolExecutor(args.jobs) as pool:
        for fut in cf.as_completed([pool.submit(_task, s, args) for s in seeds]):
            print(f"seed {fut.result()} done", flush=True)


def collect(out: Path, boundary: str):
    """{seed: {path: peak}} of YADE, debond from YADE's state, debond's own preparation."""
    yade, same_state, own = {}, {}, {}
    suffix = "_debond" if boundary == "periodic" else ""
    for folder in sorted((out / "yade").glob("seed*")):
        seed = int(folder.name[4:])
        files = {p: folder / f"probe_{p}{suffix}.json" for p in PATHS}
        same_file = folder / "same_probes.json"
        if not all(f.exists() for f in files.values()) or not same_file.exists():
            continue
        yade[seed] = {p: json.loads(f.read_text()) for p, f in files.items()}
        cached = json.loads(same_file.read_text())
        same_state[seed] = {p: cached[p]["debond"] for p in PATHS if p in cached}
        own_file = out / "debond" / f"seed{seed}.json"
        if own_file.exists():
            own[seed] = json.loads(own_file.read_text())
    return yade, same_state, own


def report(args):
    from reports.size import paired, summary

    out = Path(args.out)
    meta = json.loads((out / "args.json").read_text()) if (out / "args.json").exists() else {}
    yade, same_state, own = collect(out, meta.get("boundary", args.boundary))
    print(f"seeds: {sorted(yade)}\n")
    print("| quantity | YADE mean (sd) | debond from YADE's state: mean, paired difference, "
          "95 % half-width | debond's own preparation: mean, paired difference, 95 % "
          "half-width | bar | within |")
    print("|---|---|---|---|---|---|")
    for path, name in (("active", "K_a"), ("triaxial", "q_peak [MPa]")):
        scale = 1.0 if path == "active" else 1e-6
        y = {s: peak(r[path]) for s, r in yade.items()}
        row = [name]
        n, m, sd = summary(list(y.values()))
        row.append(f"{m * scale:.4f} ({sd * scale:.4f})")
        verdicts = []
        for other in (same_state, own):
            o = {s: peak(r[path]) for s, r in other.items() if path in r}
            if path == "triaxial":  # relative to YADE's peak of the seed
                o_rel = {s: o[s] / y[s] - 1.0 for s in o if s in y}
                n2, diff, half = paired(o_rel, {s: 0.0 for s in o_rel})
                _, mo, _ = summary(list(o.values())) if o else (0, math.nan, math.nan)
                row.append(f"{mo * scale:.4f}, {100 * diff:+.2f} %, {100 * half:.2f} %"
                           f" ({' '.join(f'{100 * o_rel[s]:+.2f}' for s in sorted(o_rel))})")
                verdicts.append(abs(diff) <= BAR_Q and half <= 2 * BAR_Q)
            else:
                n2, diff, half = paired(o, y)
                _, mo, _ = summary(list(o.values())) if o else (0, math.nan, math.nan)
                row.append(f"{mo:.4f}, {diff:+.4f}, {half:.4f}"
                           f" ({' '.join(f'{o[s] - y[s]:+.4f}' for s in sorted(o) if s in y)})")
                verdicts.append(abs(diff) <= BAR_K_A and half <= 2 * BAR_K_A)
        row.append(f"{BAR_K_A}" if path == "active" else f"{100 * BAR_Q:.0f} %")
        row.append(", ".join("yes" if v else "no" for v in verdicts))
        print("| " + " | ".join(row) + " |")
    for name, runs in (("YADE", yade), ("debond from YADE's state", same_state),
                       ("debond's own preparation", own)):
        outcomes = [runs[s]["active"]["outcome"] for s in sorted(runs) if "active" in runs[s]]
        print(f"\nactive outcomes, {name}: {', '.join(outcomes)} (K_a = 0 where 'unconfined': "
              "sigma_x reached 0 between walls)", end="")
    print()


def pack(args):
    folder = Path(args.folder)
    records = {}
    for file in sorted(folder.glob("probe_*.json")):
        rec = json.loads(file.read_text())
        records[file.stem[len("probe_"):]] = rec
    meta = json.loads(str(np.load(folder / "after_h.npz")["meta"]))
    out = dict(records, source=dict(case=meta["params"], yade_version=meta.get("yade_version"),
                                    state=args.state and Path(args.state).name,
                                    made_by="benchmarks/yade_driver.py --probe"))
    Path(args.record).write_text(json.dumps(out))
    if args.state:
        with np.load(folder / "after_h.npz") as data:
            np.savez_compressed(args.state, **{k: data[k] for k in data.files})
    print(f"{args.record}: {', '.join(records)}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    s = sub.add_parser("same")
    s.add_argument("folders", nargs="+")
    r = sub.add_parser("run")
    r.add_argument("out")
    r.add_argument("--grains", type=int, default=500)
    r.add_argument("--seeds", type=int, default=3)
    r.add_argument("--first-seed", type=int, default=1)
    r.add_argument("--boundary", choices=("walls", "periodic"), default="walls")
    r.add_argument("--jobs", type=int, default=2)
    p = sub.add_parser("report")
    p.add_argument("out")
    p.add_argument("--boundary", choices=("walls", "periodic"), default="walls")
    k = sub.add_parser("pack")
    k.add_argument("folder")
    k.add_argument("record")
    k.add_argument("--state")
    args = ap.parse_args(argv)
    if args.command == "pack":
        return pack(args)
    if args.command == "same":
        return same_table(args.folders)
    if args.command == "run":
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "args.json").write_text(json.dumps(vars(args)))
        return run(args)
    return report(args)


if __name__ == "__main__":
    main()
