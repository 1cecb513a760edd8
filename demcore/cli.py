"""The ``debond`` command: run one case, a small demo, or summarise a result file.

    debond run --cementation 13MB --pressure 1e6 --k0 0.7 --grains 3000 --model global --out results/
    debond demo
    debond info results/FILE.nc
    debond sweep studies/quick.toml [--out DIR] [--workers N] [--scheduler ADDRESS]
    debond report DIR
"""
from __future__ import annotations

import argparse
import re
import signal
import sys
import time

import numpy as np

from demcore.errors import InstabilityError, OutputError, ParameterError, PhysicalStop, StateError

DEMO = dict(cementation="13MB", pressure=1e6, k0_init=0.7, grains=200, model="global")


class Progress:
    """Progress bar (tqdm) over the equilibrium checks and the dissolution snapshots."""

    def __init__(self, enabled=True):
        from tqdm import tqdm

        self.bar = tqdm(disable=not enabled, unit=" checks", dynamic_ncols=True, mininterval=1.0)
        self.t0 = time.perf_counter()
        self.info = {}

    def __call__(self, event, **info):
        if event == "check":
            self.bar.update(1)
            self.info.update(phase=info["phase"], unbalanced=f"{info['unbalanced']:.2g}")
        elif event == "snapshot":
            s = info["snapshot"]
            rate = info["increments"] / (time.perf_counter() - self.t0)
            self.info.update(bonds=s["n_bond"], k0=f"{s['k0']:.3f}", xi=f"{s['xi']:.3f}",
                             rate=f"{rate * 60:.1f} snap/min")
        elif event in ("prepared", "sample", "resume", "complete"):
            self.bar.write(f"{event}: " + ", ".join(f"{k}={v}" for k, v in info.items()
                                                    if k != "record"))
        self.bar.set_postfix(self.info, refresh=False)

    def close(self):
        self.bar.close()


def _case_from_args(args):
    """The case of ``debond run``: its options, then ``--set NAME=VALUE`` (any parameter,
    the options' ones included: the --set value wins)."""
    from demcore.protocol.params import make_case
    from demcore.study.grid import parse_settings

    values = dict(cementation=args.cementation, pressure=args.pressure, k0_init=args.k0,
                  preset=args.preset, grains=args.grains, model=args.model, seed=args.seed)
    values.update(parse_settings(args.set))
    return make_case(values.pop("cementation"), values.pop("pressure"), values.pop("k0_init"),
                     **values)


def _check_options(args):
    """Options that make_case does not see, refused before any computation."""
    import numba

    if getattr(args, "threads", None) is not None and not (
            1 <= args.threads <= numba.config.NUMBA_NUM_THREADS):
        raise ParameterError(f"--threads = {args.threads} must be between 1 and "
                             f"{numba.config.NUMBA_NUM_THREADS} (the threads numba may use here)")
    if getattr(args, "vtk_every", None) is not None and args.vtk_every < 1:
        raise ParameterError(f"--vtk-every = {args.vtk_every} must be an integer >= 1 "
                             "(snapshots between VTK files)")
    if getattr(args, "save_every", None) is not None and not args.save_every >= 0:
        raise ParameterError(f"--save-every = {args.save_every} must be >= 0 [s] (0: save "
                             "after every snapshot)")
    if getattr(args, "out", None) is not None and not args.out.strip():
        raise ParameterError("--out is empty: name an output folder")


def _run(args, params=None):
    import numba

    from demcore.experiment import SAVE_EVERY, case_name, run_case

    params = params or _case_from_args(args)
    numba.set_num_threads(args.threads or 1)
    bar = Progress(not args.quiet)
    try:
        ds = run_case(params, args.out, prepare_only=args.prepare_only,
                      from_sample=args.from_sample, from_yade=args.from_yade,
                      vtk_every=args.vtk_every, progress=bar,
                      save_every=SAVE_EVERY if args.save_every is None else args.save_every)
    finally:
        bar.close()
    if ds is None:
        print(f"prepared sample written in {args.out}")
        return None
    path = f"{args.out.rstrip('/')}/{case_name(params)}.nc"
    print(summary(ds))
    print(f"\nresults: {path}\nopen them with:  python -c \"import xarray as xr; "
          f"ds = xr.open_dataset('{path}'); print(ds)\"")
    return path


def _demo_picture(path):
    from reports.plot import plot_files

    picture = plot_files([path], str(path)[:-3] + ".k0.png")
    print(f"k0(xi) drawn in {picture}")


def summary(ds) -> str:
    """A readable summary of one result Dataset."""
    a = ds.attrs
    k0 = ds["k0"].values
    lines = [f"case: {a.get('cementation')} at {a.get('pressure', float('nan')):g} Pa, "
             f"k0_init {a.get('k0_init')}, model {a.get('model')}, {a.get('grains')} grains, "
             f"seed {a.get('seed')}, preset {a.get('preset')} (debond {a.get('debond_version')})",
             f"status: {a.get('status', '?')}, {ds.sizes['step']} snapshots, "
             f"{int(ds['iterations'].values[-1])} DEM steps, "
             f"{float(ds['wall_time'].values[-1]):.1f} s in dissolution",
             f"bonds: {a.get('prep_n_bond_cementation')} made at cementation (f), "
             f"{a.get('prep_n_bond_after_g')} after g, {a.get('prep_n_bond_after_h')} after h; "
             f"{int(ds['n_bond'].values[-1])} left",
             f"k0: {k0[0]:.4f} at xi = {float(ds['xi'].values[0]):.3f} -> {k0[-1]:.4f} at "
             f"xi = {float(ds['xi'].values[-1]):.3f} (min {np.nanmin(k0):.4f}, "
             f"max {np.nanmax(k0):.4f})",
             f"broken during dissolution: {int(ds['n_broken_dissolution'].values[-1])} "
             f"dissolved, {int(ds['n_broken_tension'].values[-1])} in tension, "
             f"{int(ds['n_broken_shear'].values[-1])} in shear",
             f"coordination {float(ds['coordination'].values[0]):.3f} -> "
             f"{float(ds['coordination'].values[-1]):.3f}, porosity "
             f"{float(ds['porosity'].values[0]):.4f} -> {float(ds['porosity'].values[-1]):.4f}"]
    return "\n".join(lines)


def _info(args):
    import xarray as xr

    try:
        ds = xr.open_dataset(args.file)
    except (OSError, ValueError) as exc:
        raise StateError(f"cannot read '{args.file}': {exc}") from exc
    from demcore.results.io import VARIABLES

    missing = sorted(set(VARIABLES) - set(ds.data_vars))
    if missing or ds.sizes.get("step", 0) == 0:
        raise StateError(f"'{args.file}' is not a debond result (it lacks "
                         f"{missing[:4] + ['...'] if len(missing) > 4 else missing or 'snapshots'})")
    print(summary(ds))
    print("\nvariables: " + ", ".join(f"{n} [{ds[n].attrs.get('units', '?')}]"
                                     for n in ds.data_vars))


def _demo(args):
    from demcore.protocol.params import PRESETS, make_case

    params = make_case(DEMO["cementation"], DEMO["pressure"], DEMO["k0_init"],
                       grains=DEMO["grains"], model=DEMO["model"], preset="fast")
    print(f"debond demo: {DEMO['cementation']} at {DEMO['pressure']:g} Pa, k0_init "
          f"{DEMO['k0_init']}, {DEMO['grains']} grains, {DEMO['model']} model, preset 'fast' "
          f"{dict(PRESETS['fast'])} (the paper's settings: debond run --preset paper)")
    path = _run(args, params)
    if path is not None:
        _demo_picture(path)


class _Parser(argparse.ArgumentParser):
    """argparse whose refusals take the form of every other failure: the usage, then
    ``debond: error: ...`` and exit status 2 (argparse's own says ``debond run: error:``)."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"debond: error: {message} (see {self.prog} -h)\n")


def _whole(text):
    """An integer option that may be written as a float ('3e3', '200.0'); a fraction is
    refused by argparse with the option named."""
    value = float(text)
    if not value.is_integer():
        raise ValueError(text)
    return int(value)


_whole.__name__ = "whole number"  # argparse names the type in its message


def parser():
    ap = _Parser(prog="debond", description="DEM of a cemented granular "
                                 "sample whose bonds dissolve in an oedometer: k0(xi).")
    sub = ap.add_subparsers(dest="command", required=True)

    def common(p):
        p.add_argument("--out", default="results", help="output folder (default results/)")
        p.add_argument("--threads", type=int, default=None,
                       help="worker threads (default 1: the one-thread step loop is cached on "
                            "disk; more threads step a 3000-grain sample about 1.2x faster but "
                            "compile their loop in every run, 20-70 s per phase here)")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        p.add_argument("--prepare-only", action="store_true",
                       help="stop after step h and write the prepared sample")
        p.add_argument("--from-sample", default=None, help="start from this prepared sample")
        p.add_argument("--from-yade", default=None, metavar="STATE.npz",
                       help="dissolve a YADE sample after step h (benchmarks/yade_driver.py)")
        p.add_argument("--vtk-every", type=int, default=None,
                       help="write grains and bonds as VTK every N snapshots")
        p.add_argument("--save-every", type=float, default=None, metavar="SECONDS",
                       help="longest wall time between two saves of the results file and "
                            "checkpoint during the dissolution (default 10; 0: after every "
                            "snapshot). Ctrl-C or SIGTERM saves the last snapshot; only a "
                            "run killed outright loses work, at most this much")

    run = sub.add_parser("run", help="run one case")
    run.add_argument("--cementation", required=True,
                     help="untreated, 2T, 2MB, 11BB, 13BT or 13MB")
    run.add_argument("--pressure", type=float, required=True, help="P_confinement [Pa]")
    run.add_argument("--k0", type=float, required=True, help="initial k0 of step h [-]")
    run.add_argument("--grains", type=_whole, default=3000)
    run.add_argument("--model", default="global", help="global, local or constant")
    run.add_argument("--preset", default="paper", help="paper, script or fast")
    run.add_argument("--seed", type=_whole, default=0)
    run.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="override any parameter (e.g. --set young_override=1e9)")
    common(run)
    demo = sub.add_parser("demo", help=f"a small default case ({DEMO['grains']} grains)")
    common(demo)
    info = sub.add_parser("info", help="summarise a result file")
    info.add_argument("file")
    sweep = sub.add_parser("sweep", help="run every case of a study file (TOML)")
    sweep.add_argument("study", help="study file, e.g. studies/quick.toml")
    sweep.add_argument("--out", default=None, help="output folder (default results/STUDY)")
    sweep.add_argument("--workers", type=int, default=None,
                       help="local worker processes (default: CPUs / threads; 0: this process)")
    sweep.add_argument("--scheduler", default=None,
                       help="address of a dask.distributed scheduler to run the cases on")
    sweep.add_argument("--threads", type=int, default=None,
                       help="numba threads per worker (default: the study's, else 1)")
    sweep.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="override a parameter of every case (e.g. --set grains=300)")
    sweep.add_argument("--variants", default=None, metavar="NAMES",
                       help="run only these variants, comma-separated ('base': the grid)")
    sweep.add_argument("--force", action="store_true",
                       help="run a study of more cases than the sweep takes by default")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    plot = sub.add_parser("plot", help="k0(xi) of result files, with the attractor window "
                          "and the two-phase prediction")
    plot.add_argument("files", nargs="+", metavar="RESULT.nc")
    plot.add_argument("-o", "--output", default="k0.png", help="image file (default k0.png)")
    yade = sub.add_parser("import-yade", help="a run of benchmarks/yade_driver.py as a "
                          "debond results file (netCDF)")
    yade.add_argument("dir", help="the driver's output folder")
    yade.add_argument("--out", default="results", help="output folder (default results/)")
    report = sub.add_parser("report", help="figures and report.html of a sweep's folder")
    report.add_argument("dir", help="the sweep's output folder")
    report.add_argument("--out", default=None, help="report folder (default DIR/report)")
    report.add_argument("--phi", type=float, default=None,
                        help="friction angle of the Mohr-Coulomb envelope [deg] "
                             "(default atan(mu), the contact friction)")
    return ap


def _sweep(args):
    from demcore.study.sweep import main as sweep_main

    sweep_main(args)


def _report(args):
    from reports.report import main as report_main

    report_main(args)


def _plot(args):
    from reports.plot import main as plot_main

    plot_main(args)


def _import_yade(args):
    from demcore.yade import import_run

    path = import_run(args.dir, args.out)
    print(f"YADE run {args.dir} written as {path}")


def _terminated(signum, frame):
    """SIGTERM (a batch system's stop, ``kill``) ends a run like Ctrl-C: workers stopped,
    the last snapshot kept."""
    raise KeyboardInterrupt


_NEGATIVE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _join_negative_values(argv):
    """``--pressure -1e6`` as ``--pressure=-1e6``: argparse takes a token that starts with
    '-' and is not a plain decimal for an option, and would refuse the value without saying
    why; joined, the value reaches the range check that names the parameter."""
    out = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE.match(token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv=None):
    argv = _join_negative_values(sys.argv[1:] if argv is None else list(argv))
    args = parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminated)
    try:
        _check_options(args)
        {"run": _run, "demo": _demo, "info": _info, "sweep": _sweep, "report": _report,
         "import-yade": _import_yade, "plot": _plot}[args.command](args)
    except PhysicalStop as exc:  # an outcome of the physics, not a failure of the code
        print(f"debond: stopped: {exc.reason}: {exc}", file=sys.stderr)
        return 3
    except (ParameterError, StateError, OutputError, InstabilityError) as exc:
        print(f"debond: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # a second signal must not break the shutdown with a traceback: a batch system
        # signals the whole process group (this process once more), a user presses Ctrl-C twice
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        print("\ndebond: interrupted; run the same command again to resume from the last "
              "snapshot", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
