"""The ``debond`` command: every subcommand's handler, each calling the rooms' functions.

    debond run --cementation 13MB --pressure 1e6 --k0 0.7 --grains 200 --preset fast
    debond demo
    debond info results/FILE.nc
    debond params [NAME]
    debond plot results/*.nc -o k0.png
    debond sweep studies/quick.toml [--out DIR] [--workers N] [--scheduler ADDRESS]
    debond report DIR
    debond import-yade YADE_RUN_DIR
    debond probe results/NAME.sample.npz --path active,triaxial

A handler reads the parsed options, refuses what is wrong before any computation (a
:class:`~demcore.errors.ParameterError` or :class:`~demcore.errors.StateError`, printed as
``debond: error: ...`` with exit status 2), calls the library that does the work
(:mod:`demcore.experiment`, :mod:`demcore.study`, :mod:`demcore.results`, :mod:`reports`)
and prints what it did; a running case's events are drawn by :mod:`debond.progress`.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import re
import signal
import sys
import time
from pathlib import Path

import numpy as np

from demcore.experiment import SAVE_EVERY
from demcore.errors import InstabilityError, OutputError, ParameterError, PhysicalStop, StateError
from demcore.protocol.params import PRESETS, CaseParams
from demcore.protocol.stages import PREPARATION, SAMPLE
from demcore.results.provenance import debond_version
from debond.progress import Progress

DEMO = dict(cementation="13MB", pressure=1e6, k0_init=0.7, grains=200, model="global",
            preset="fast")

_DEFAULT = {f.name: f.default for f in dataclasses.fields(CaseParams)}
_UNITS = {f.name: f.metadata["units"] for f in dataclasses.fields(CaseParams)}

# The options of `debond run` that are case parameters (option -> parameter): given with
# --set too they must agree.
_CASE_OPTIONS = {"cementation": "cementation", "pressure": "pressure", "k0": "k0_init",
                 "grains": "grains", "model": "model", "preset": "preset", "seed": "seed"}

# Expected wall time of one case on one core, for the line printed before a long run. Basis:
# a 3000-grain case with preset 'fast' takes about a minute (13MB, 1 MPa, from 0.7: 55 s,
# README), 'paper' about 20 times as long (benchmarks/time_vs_error.py: 'fast' is ~20x
# faster within the seed scatter of k0); 'script' has no measurement and shares 'paper''s
# servo gains and check interval, so it is taken as 'paper'. The cost is taken as linear in
# the grains (the cost per step is; the steps per phase vary little with N).
FAST_3000_S = 60.0
SLOWER_THAN_FAST = {"fast": 1.0, "paper": 20.0, "script": 20.0}
LONG_RUN_S = 600.0


def expected_seconds(params: CaseParams) -> float:
    """Rough wall time [s] of one case on one core: FAST_3000_S (N / 3000) x the preset's
    factor of SLOWER_THAN_FAST."""
    return FAST_3000_S * params.grains / 3000.0 * SLOWER_THAN_FAST.get(params.preset, 20.0)


def _minutes(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 5400 else f"{max(1, round(seconds / 60))} min"


def long_run_note(params: CaseParams) -> str | None:
    """The line printed before a case expected to run longer than LONG_RUN_S, saying how to
    go faster; None for a shorter one."""
    seconds = expected_seconds(params)
    if seconds <= LONG_RUN_S:
        return None
    fast = expected_seconds(dataclasses.replace(params, preset="fast"))
    grains = int(LONG_RUN_S / seconds * params.grains) // 100 * 100
    faster = [f"--preset fast: about {_minutes(fast)}"] if params.preset != "fast" else []
    faster += [f"--grains {grains} or fewer: under {_minutes(LONG_RUN_S)}"] if grains >= 10 else []
    return (f"debond: this case is expected to take about {_minutes(seconds)} on one core "
            f"({params.grains} grains, preset '{params.preset}'); to go faster: "
            + "; ".join(faster))


def _pascal(value: float) -> str:
    """A stress in words: 1e6 -> '1 MPa', 1e5 -> '100 kPa'."""
    for factor, unit in ((1e9, "GPa"), (1e6, "MPa"), (1e3, "kPa")):
        if abs(value) >= factor:
            return f"{value / factor:g} {unit}"
    return f"{value:g} Pa"


def _case_from_args(args) -> CaseParams:
    """The case of ``debond run``: its options and ``--set NAME=VALUE`` (any parameter); a
    parameter given twice (by an option and --set, or by two --set) with two values is
    refused."""
    from demcore.protocol.params import make_case
    from demcore.study.grid import parse_settings

    names = [item.partition("=")[0].strip() for item in args.set or []]
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise ParameterError(f"--set gives {twice[0]} more than once; give it once")
    settings = parse_settings(args.set)
    values = {}
    for option, name in _CASE_OPTIONS.items():
        given = getattr(args, option)
        if given is None:
            continue
        if name in settings and settings[name] != given:
            raise ParameterError(f"{name} is given two values: --{option} {given} and --set "
                                 f"{name}={settings[name]}; give one")
        values[name] = given
    values.update(settings)
    if args.threads is not None:
        if "threads" in settings and settings["threads"] != args.threads:
            raise ParameterError(f"threads is given two values: --threads {args.threads} and "
                                 f"--set threads={settings['threads']}; give one")
        values["threads"] = args.threads
    for name in ("cementation", "pressure", "k0_init"):
        if name not in values:
            option = next(o for o, n in _CASE_OPTIONS.items() if n == name)
            raise ParameterError(f"--{option} is required (or --set {name}=VALUE)")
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


#: below this many grains one engine thread steps a case fastest (a parallel launch costs
#: more than it saves: demcore.engine.simulation.Simulation's default)
ONE_THREAD_BELOW = 2000


def threads_note(params: CaseParams) -> str | None:
    """The line printed when a case runs on more threads than pay at its size; None when
    they pay or only one is asked."""
    if params.threads > 1 and params.grains < ONE_THREAD_BELOW:
        return (f"debond: note: {params.threads} threads for {params.grains} grains: they are "
                f"used as asked, but below {ONE_THREAD_BELOW} grains one thread steps a case "
                "faster (a parallel step's launch costs more than it saves; the results are "
                "the same bits)")
    return None


def _run(args, params: CaseParams | None = None) -> str | None:
    """``debond run`` (and the demo's case): the case, a note if it is long or asks for
    threads that do not pay, the progress bars, then its summary; returns the results
    file's path (None with --prepare-only)."""
    from demcore.experiment import run_case
    from demcore.protocol.stages import case_name

    params = params or _case_from_args(args)
    for note in (long_run_note(params), threads_note(params)):
        if note:
            print(note, file=sys.stderr)
    bar = Progress(params, not args.quiet)
    try:
        ds = run_case(params, args.out, until=args.prepare_only,
                      from_sample=args.from_sample, from_yade=args.from_yade,
                      vtk_every=args.vtk_every, on_event=bar,
                      save_every=SAVE_EVERY if args.save_every is None else args.save_every)
        bar.finish()
    finally:
        bar.close()
    if ds is None:
        print(f"the state after step {args.prepare_only} is stored in {args.out}")
        return None
    path = f"{args.out.rstrip('/')}/{case_name(params)}.nc"
    print(summary(ds))
    print(f"\nresults: {path}\nopen them with:  python -c \"import xarray as xr; "
          f"ds = xr.open_dataset('{path}'); print(ds)\"")
    return path


#: the boundary of a case in words (``CaseParams.boundary``)
BOUNDARY_WORDS = {"walls": "between six walls", "periodic": "in a periodic cell"}


def summary(ds, path=None) -> str:
    """A readable summary of one result Dataset; with the file's ``path``, its status as
    :func:`~demcore.results.schema.case_state` tells it (a 'running' file whose run is gone
    reads 'interrupted')."""
    from demcore.results.schema import case_state

    a = ds.attrs
    k0 = ds["k0"].values
    status = a.get("status", "?") if path is None else case_state(path, a, ds.sizes["step"])
    boundary = BOUNDARY_WORDS.get(a.get("boundary", "walls"), a.get("boundary"))
    lines = [f"case: {a.get('cementation')} at {a.get('pressure', float('nan')):g} Pa, "
             f"k0_init {a.get('k0_init')}, model {a.get('model')}, {a.get('grains')} grains, "
             f"seed {a.get('seed')}, preset {a.get('preset')}, {boundary} (debond "
             f"{a.get('debond_version')})",
             f"status: {status}, {ds.sizes['step']} snapshots, "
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
    if "sample_model" in a:
        lines.append(f"stiffness model switched: sample prepared under '{a['sample_model']}', "
                     f"mean contact modulus {a['young_mean_sample']:.4g} Pa -> "
                     f"{a['young_mean_model']:.4g} Pa at the first increment")
    return "\n".join(lines + probe_lines(ds))


def probe_lines(ds) -> list[str]:
    """The strength probes of a results file in words: per probe_xi, the branch's k0
    inside its window [K_a, K_p] and the envelope phi', c (none: no line)."""
    if "probe_xi" not in ds.dims:
        return []
    status = f"{ds.attrs['probe_status']}; " if "probe_status" in ds.attrs else ""
    lines = [f"strength probes ({status}inertial number {ds.attrs.get('probe_inertial')}, "
             f"strain limit {ds.attrs.get('probe_strain')}):"]
    for i, xi in enumerate(ds["probe_xi"].values):
        k_a, k_p = float(ds["K_a"].values[i]), float(ds["K_p"].values[i])
        k0 = float(ds["probe_branch_k0"].values[i])
        phi, c = float(ds["friction_angle"].values[i]), float(ds["cohesion"].values[i])
        if np.isnan(k_a) and np.isnan(k_p):
            window = "(K_a, K_p not measured)"
        else:
            inside = (np.isnan(k_a) or k_a <= k0) and (np.isnan(k_p) or k0 <= k_p)
            where = "inside" if inside else "OUTSIDE"
            window = f"{where} [K_a {k_a:.4f}, K_p {k_p:.4f}]"
        note = str(ds["envelope_note"].values[i]) if "envelope_note" in ds else ""
        envelope = (f"phi' = {phi:.1f} deg, c = {_pascal(c)}" if np.isfinite(phi)
                    else f"no envelope ({note})" if note else "no envelope")
        outcomes = ", ".join(f"{p} {o}" for p, o in zip(ds["path"].values,
                                                          ds["probe_outcome"].values[i]) if o)
        lines.append(f"  xi = {xi:g} (branch xi {float(ds['probe_branch_xi'].values[i]):.3f}): "
                     f"k0 {k0:.4f} {window}; {envelope}; "
                     f"{outcomes}")
    return lines


def _info(args):
    """``debond info FILE``: the summary, parameters (with units) and variables of one
    results file."""
    from demcore.results.schema import VARIABLES, read_results

    ds = read_results(args.file)
    missing = sorted(set(VARIABLES) - set(ds.data_vars))
    if missing or ds.sizes.get("step", 0) == 0:
        lacks = missing[:4] + ["..."] if len(missing) > 4 else missing or "snapshots"
        raise StateError(f"'{args.file}' is a netCDF file but not a debond result (it lacks "
                         f"{lacks})")
    print(summary(ds, args.file))
    print("\n" + "\n".join(parameter_lines(ds.attrs)))
    print("\nvariables: " + ", ".join(f"{n} [{ds[n].attrs.get('units', '?')}]"
                                     for n in ds.data_vars))


STEP_WORDS = {"a": "the preparation, from step a (box, grains, growth, packing)",
              "f": "the cementation, step f", "g": "the confinement, step g",
              "h": "the lateral loading, step h", "dissolution": "the dissolution",
              "label": "no step: a label (it names the case's files)",
              "theory": "the two-phase theory measured beside the dissolution",
              "probe": "the strength probes that branch from the dissolution",
              "run": "no step: a setting of the run (how fast, not what; it names no file)"}
"""Each step a parameter may first act in (``demcore.protocol.params.STEPS``), in words."""


def _wrapped(items, head, indent="      ", width=100) -> list[str]:
    """``items`` joined by ', ' in lines of at most ``width`` characters where they fit (an
    item is never cut), the first starting with ``head``, the others with ``indent``."""
    lines, line, fresh = [], head, True
    for n, item in enumerate(items):
        text = item + ("," if n < len(items) - 1 else "")
        if not fresh and len(line) + 1 + len(text) > width:
            lines.append(line)
            line, fresh = indent, True
        line += text if fresh else " " + text
        fresh = False
    return lines + [line]


def _value_text(value) -> str:
    """A parameter's value as the command line takes it: 1e-05, 'none', '0,0.5' (a list),
    '(empty)' for an empty list."""
    if value is dataclasses.MISSING:
        return "none (required)"
    if value is None:
        return "none"
    if isinstance(value, tuple):
        value = ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    if isinstance(value, (float, np.floating)):
        return f"{value:g}"
    return str(value) if str(value) else "(empty)"


def parameter_lines(attrs) -> list[str]:
    """The case parameters among a results file's attributes ``attrs``, with their units
    (:func:`~demcore.results.schema.units_of`), a line group per step they first act in."""
    from demcore.protocol.params import STEPS
    from demcore.results.schema import units_of

    units = units_of(attrs)
    groups = {step: [] for step in STEPS}
    for f in dataclasses.fields(CaseParams):
        if f.name in attrs:
            value, unit = _value_text(attrs[f.name]), units.get(f.name, "1")
            groups[f.metadata["acts"]].append(
                f"{f.name} = {value}" + ("" if unit in ("1", "") or value == "none"
                                         else f" {unit}"))
    lines = ["parameters, by the step they first act in (debond params: what each means):"]
    for step, items in groups.items():
        if items:
            lines += _wrapped(items, f"  {step}: ")
    return lines


def _allowed(f) -> str:
    """The values a parameter takes, in words: its range or choices (a list: comma-separated
    items, each in the range or among the choices), 'or none' where it is optional."""
    meta = f.metadata
    check, units = meta["check"], meta["units"]
    if hasattr(check, "text"):  # a range
        text = check.text(f.name, units)
        if meta["kind"] is tuple:
            text = f"increasing values, comma-separated (empty for none), each {text}"
    else:
        choices = ", ".join(map(str, check))
        text = (f"some of {choices}, comma-separated" if meta["kind"] is tuple
                else f"one of {choices}")
    return text + ("; or none" if meta["optional"] else "")


def _param_words(f) -> list[str]:
    """One parameter's lines of ``debond params NAME``."""
    meta = f.metadata
    presets = [f"{name} {_value_text(values.get(f.name, f.default))}"
               for name, values in PRESETS.items()]
    option = next((o for o, n in _CASE_OPTIONS.items() if n == f.name), None)
    where = f"--{option} VALUE or --set {f.name}=VALUE" if option else f"--set {f.name}=VALUE"
    return [f"{f.name} [{meta['units'] or '-'}]",
            f"  default: {_value_text(f.default)}",
            f"  allowed: {_allowed(f)}",
            f"  acts from: {meta['acts']}, {STEP_WORDS.get(meta['acts'], meta['acts'])}",
            *([f"  presets: {', '.join(presets)}"] if f.default is not dataclasses.MISSING
              else []),
            f"  set it: debond run ... {where} (or in a study file)"]


def _params(args):
    """``debond params [NAME]``: every case parameter (units, allowed values, default, the
    step it first acts in) grouped by that step, and the presets; with NAME one parameter,
    or one preset's values."""
    import difflib
    import textwrap

    from demcore.protocol.params import STEPS

    fields = {f.name: f for f in dataclasses.fields(CaseParams)}
    if args.name is not None:
        if args.name in fields:
            print("\n".join(_param_words(fields[args.name])))
            return
        if args.name in PRESETS:
            print("\n".join(_wrapped(_preset_words(args.name).split(", "),
                                      f"preset {args.name}: ", "  ")))
            return
        names = [*fields, *PRESETS]
        close = [n for n in names if args.name.lower() in n.lower()]
        close += [n for n in difflib.get_close_matches(args.name, names, n=3, cutoff=0.6)
                  if n not in close]
        raise ParameterError(f"unknown parameter '{args.name}'; "
                             + (f"did you mean {', '.join(close[:5])}?" if close else
                                "no parameter or preset is close to it;")
                             + " debond params lists them all")
    print("case parameters, set with debond run --set NAME=VALUE or in a study file; SI units "
          "unless given ([-]: a\npure number); by the step each first acts in (debond params "
          "NAME: one parameter, or a preset)")
    for step in STEPS:
        chosen = [f for f in fields.values() if f.metadata["acts"] == step]
        if chosen:
            print(f"\n{step}: {STEP_WORDS.get(step, step)}")
        for f in chosen:
            print(textwrap.fill(f"{f.name} [{f.metadata['units'] or '-'}]: default "
                                f"{_value_text(f.default)}; allowed {_allowed(f)}", 100,
                                initial_indent="  ", subsequent_indent="      ",
                                break_on_hyphens=False))
    print("\npresets (--preset NAME: the values that differ from the defaults):")
    for name in PRESETS:
        print("\n".join(_wrapped(_preset_words(name).split(", "), f"  {name}: ")))


def _preset_words(name: str) -> str:
    """A preset's values in words: 'servo_kp = 1e-08 m/N, damping = 0.2, ...'."""
    values = PRESETS[name]
    if not values:
        return "the paper's values"
    return ", ".join(f"{k} = " + (v if isinstance(v, str) else f"{v:g}")
                     + (f" {_UNITS[k]}" if _UNITS[k] else "") for k, v in values.items())


def _demo(args):
    """``debond demo``: a small case, its summary and its k0(xi) drawn beside the theory."""
    from demcore.protocol.params import make_case
    from reports.plot import plot_files

    d = DEMO
    params = make_case(d["cementation"], d["pressure"], d["k0_init"], grains=d["grains"],
                       model=d["model"], preset=d["preset"], threads=args.threads or 1)
    print(f"debond demo: a small case to try the code. Cementation {d['cementation']} at a "
          f"confining pressure of {_pascal(d['pressure'])}, from k0 = {d['k0_init']}, "
          f"{d['grains']} grains, the {d['model']} stiffness model, preset '{d['preset']}' "
          f"({_preset_words(d['preset'])}; about 20x faster than the paper's settings, "
          "within their seed scatter). The paper's settings: debond run --preset paper.")
    path = _run(args, params)
    if path is not None:
        picture = plot_files([path], str(path)[:-3] + ".k0.png")
        print(f"k0(xi) drawn in {picture}")


def _plot(args):
    """``debond plot FILES -o IMAGE``: k0(xi) of result files in one figure."""
    from matplotlib.backend_bases import FigureCanvasBase

    from reports.plot import plot_files

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = Path(args.output).suffix.lstrip(".").lower()
    if suffix not in formats:
        what = f"format '{suffix}'" if suffix else "no format (the file name has no suffix)"
        raise ParameterError(f"-o {args.output}: {what} is not an image format matplotlib "
                             f"writes; name the file with one of: {', '.join(formats)}")
    path = plot_files(args.files, args.output)
    print(f"k0(xi) of {len(args.files)} run{'s' * (len(args.files) > 1)}: {path}")


def _sweep(args):
    """``debond sweep STUDY``: run every case of a study file and summarise the sweep."""
    import os

    from demcore.study.grid import MAX_CASES, load_study, parse_settings
    from demcore.study.sweep import run_sweep

    study = load_study(args.study, parse_settings(args.set),
                       max_cases=None if args.force else MAX_CASES)
    if args.variants is not None:
        names = [v.strip() for v in args.variants.split(",")]
        if not all(names):
            raise ParameterError(f"--variants = {args.variants!r} names an empty variant; "
                                 "give names separated by commas, e.g. base,p_c")
        study = study.only(names)
    out = args.out or os.path.join("results", study.name)
    print(f"debond sweep: study '{study.name}', {len(study.cases)} cases into {out}")
    result = run_sweep(study, out, workers=args.workers, scheduler=args.scheduler,
                       threads=args.threads, progress=not args.quiet)
    print(f"{len(result.complete)} complete ({len(result.skipped)} were already), "
          f"{len(result.stopped)} stopped (a physical outcome, see the status file), "
          f"{len(result.failed)} failed; status: {result.status_path}")
    if result.failed:
        lines = "\n".join(f"  {name}: {error}" for name, error in result.failed.items())
        raise StateError(f"{len(result.failed)} of {len(study.cases)} cases failed (see "
                         f"{result.status_path}):\n{lines}")


def _report(args):
    """``debond report DIR``: the figures, tables and report.html of a sweep's folder."""
    from reports.fault import parse_friction
    from reports.report import FIGURES, build_report

    path = build_report(args.dir, args.out, phi_deg=args.phi, fault_dip=args.fault_dip,
                        fault_friction=parse_friction(args.fault_friction))
    print(f"report: {path} ({len(FIGURES)} figures as PNG and PDF beside it)")


def _import_yade(args):
    """``debond import-yade DIR``: a run of benchmarks/yade_driver.py as a results file."""
    from demcore.yade.cases import import_run

    path = import_run(args.dir, args.out)
    print(f"YADE run {args.dir} written as {path}")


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

_EXAMPLES = {
    "run": """examples:
  debond run --cementation 13MB --pressure 1e6 --k0 0.7 --grains 200 --preset fast
  debond run --cementation 2T --pressure 1e5 --k0 0.2 --grains 60 --preset fast --out results/
  debond run --cementation 13MB --pressure 1e6 --k0 0.7 --prepare-only      # steps a-h only
  debond run --cementation 13MB --pressure 1e6 --k0 0.7 --prepare-only e    # steps a-e only
  debond run --cementation 13MB --pressure 1e6 --k0 0.7 --model constant \\
             --from-sample results/NAME.sample.npz                   # dissolve a stored sample
  debond run --cementation 13MB --pressure 1e6 --k0 0.7 --set young_override=1e9 --set seed=3""",
    "demo": """examples:
  debond demo                      # 200 grains, preset fast: about a minute on one core
  debond demo --out /tmp/demo --vtk-every 5""",
    "info": """examples:
  debond info results/13MB_P1e+06_k0.7_global_N200_s0_fast_1a2b3c4d.nc""",
    "params": """examples:
  debond params                    # every parameter, by the step it first acts in
  debond params vmax_top           # one: units, allowed values, default, presets
  debond params fast               # one preset's values""",
    "plot": """examples:
  debond plot results/*.nc                       # k0.png
  debond plot results/a.nc results/b.nc -o k0.pdf""",
    "sweep": """examples:
  debond sweep studies/quick.toml
  debond sweep studies/quick.toml --out results/quick --workers 2 --set grains=100
  debond sweep studies/paper.toml --variants base --scheduler tcp://head-node:8786""",
    "report": """examples:
  debond report results/quick                   # results/quick/report/report.html
  debond report results/quick --out /tmp/report --phi 30
  debond report results/quick --fault-dip 30 --fault-friction 0.4,0.6,0.85""",
    "import-yade": """examples:
  debond import-yade yade_runs/13MB_1e6_0.7/ --out results/""",
    "probe": """examples:
  debond probe results/NAME.sample.npz --path active,triaxial      # the prepared sample
  debond probe results/NAME.nc --xi 1 --path triaxial --confinement 2e5
  debond probe results/NAME.final.npz --set probe_inertial=5e-4""",
}


def parser() -> argparse.ArgumentParser:
    """The ``debond`` argument parser: every option's help gives its default and units, and
    each subcommand's help ends with examples."""
    d = _DEFAULT
    ap = _Parser(prog="debond", formatter_class=argparse.RawDescriptionHelpFormatter,
                 description="DEM of a cemented granular sample whose bonds dissolve in an "
                             "oedometer: k0(xi).",
                 epilog="examples:\n  debond demo\n  debond run --cementation 13MB "
                        "--pressure 1e6 --k0 0.7 --grains 200 --preset fast\n  debond sweep "
                        "studies/quick.toml && debond report results/quick\n\n"
                        "debond COMMAND -h: the options of one command")
    ap.add_argument("--version", action="version", version=f"debond {debond_version()}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name, help):
        return sub.add_parser(name, help=help, description=help, epilog=_EXAMPLES[name],
                              formatter_class=argparse.RawDescriptionHelpFormatter)

    def common(p):
        p.add_argument("--out", default="results", help="output folder (default: results)")
        p.add_argument("--threads", type=int, default=None,
                       help="the engine's threads (default: 1, whose step loop is cached on "
                            "disk; more threads step a 3000-grain sample a little faster "
                            f"but compile their loop in every run; below {ONE_THREAD_BELOW} "
                            "grains one is faster); the same results on any count")
        p.add_argument("--quiet", action="store_true", help="no progress bars")
        stages = [stage.name for stage in PREPARATION]
        p.add_argument("--prepare-only", nargs="?", const=SAMPLE.name, default=None,
                       choices=stages, metavar="STAGE",
                       help="run the preparation until this stage and store its state: "
                            f"{', '.join(stages)} (default without STAGE: {SAMPLE.name}, the "
                            f"prepared sample NAME{SAMPLE.suffix})")
        p.add_argument("--from-sample", default=None, metavar="NAME.sample.npz",
                       help="dissolve this prepared sample of debond (default: prepare one); "
                            "its stiffness model may differ from the case's")
        p.add_argument("--from-yade", default=None, metavar="STATE.npz",
                       help="dissolve a YADE sample after step h (default: none; written by "
                            "benchmarks/yade_driver.py or benchmarks/yade_export.py)")
        p.add_argument("--vtk-every", type=int, default=None, metavar="N",
                       help="write ParaView files of snapshot 0, every N-th snapshot and the "
                            "final state into OUT/vtk (default: none)")
        p.add_argument("--save-every", type=float, default=None, metavar="SECONDS",
                       help="longest wall time [s] between two saves of the results file and "
                            f"checkpoint during the dissolution (default: {SAVE_EVERY:g}; "
                            "0: after every snapshot). Ctrl-C or SIGTERM saves the last snapshot; only a "
                            "run killed outright loses work, at most this much")

    run = command("run", "run one case")
    run.add_argument("--cementation", default=None,
                     help="cementation (required): untreated, 2T, 2MB, 11BB, 13BT or 13MB")
    run.add_argument("--pressure", type=float, default=None,
                     help="confining pressure P_confinement [Pa] (required), e.g. 1e6")
    run.add_argument("--k0", type=float, default=None,
                     help="initial k0 = sigma_x / sigma_z of step h [-] (required), e.g. 0.7")
    run.add_argument("--grains", type=_whole, default=None,
                     help=f"grains in the sample [-] (default: {d['grains']}, the paper's; "
                          "200 gives the trends in minutes, 2000 k0 within about 0.01 of 3000)")
    run.add_argument("--model", default=None,
                     help=f"stiffness model of the dissolution: global, local or constant "
                          f"(default: {d['model']})")
    run.add_argument("--preset", default=None,
                     help=f"parameter preset: paper, script or fast (default: {d['preset']}; "
                          "fast is about 20x faster within the seed scatter of k0)")
    run.add_argument("--seed", type=_whole, default=None,
                     help=f"seed of the random generator [-] (default: {d['seed']})")
    run.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="set any case parameter, SI units (default: none; e.g. --set "
                          "young_override=1e9); repeat for more")
    common(run)
    demo = command("demo", f"a small default case ({DEMO['grains']} grains, preset "
                           f"{DEMO['preset']}) and its k0(xi) picture")
    common(demo)
    info = command("info", "summarise a results file")
    info.add_argument("file", metavar="RESULT.nc", help="a results file of debond run")
    params = command("params", "the case parameters: units, allowed values, default and the "
                               "step each first acts in; the presets")
    params.add_argument("name", nargs="?", default=None, metavar="NAME",
                        help="one parameter or preset (default: all of them)")
    plot = command("plot", "k0(xi) of result files, with the elastic window and the "
                           "two-phase prediction")
    plot.add_argument("files", nargs="+", metavar="RESULT.nc", help="results files")
    plot.add_argument("-o", "--output", default="k0.png", metavar="IMAGE",
                      help="image file, its format by its suffix: png, pdf, svg, ... "
                           "(default: k0.png)")
    sweep = command("sweep", "run every case of a study file (TOML)")
    sweep.add_argument("study", help="study file, e.g. studies/quick.toml")
    sweep.add_argument("--out", default=None,
                       help="output folder (default: results/STUDY, STUDY the study's name)")
    sweep.add_argument("--workers", type=int, default=None,
                       help="local worker processes (default: the CPUs / threads; 0: every "
                            "case in this process)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="a running dask.distributed scheduler to run the cases on, e.g. "
                            "tcp://host:8786 (default: none: local processes, or the "
                            "study's [cluster])")
    sweep.add_argument("--threads", type=int, default=None,
                       help="numba threads per worker (default: the study's, else 1)")
    sweep.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="set a parameter of every case, SI units (default: none; e.g. "
                            "--set grains=300)")
    sweep.add_argument("--variants", default=None, metavar="NAMES",
                       help="run only these variants, comma-separated (default: all; "
                            "'base': the grid)")
    sweep.add_argument("--force", action="store_true",
                       help="run a study of more cases than the sweep takes by default")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    probe = command("probe", "strength probes (active, passive, triaxial) of a stored state "
                             "or of a results file's kept state")
    probe.add_argument("file", metavar="FILE",
                       help="a state of debond (NAME.sample.npz, NAME.final.npz, a checkpoint "
                            "or NAME.branch_xiXI.npz) or a results file NAME.nc with --xi")
    probe.add_argument("--xi", type=float, default=None,
                       help="with a results file (required there): the debonding factor "
                            "[-] of the kept state to probe (0: the prepared sample, 1: the "
                            "final state, or a probe_xi the case kept)")
    probe.add_argument("--path", default=None, metavar="PATHS",
                       help="paths, comma-separated: active, passive, triaxial (default: "
                            "the state's case's probe_paths, all three)")
    probe.add_argument("--confinement", type=float, default=None, metavar="PA",
                       help="the triaxial's sigma_x = sigma_y [Pa] (default: the state's "
                            "sigma_x)")
    probe.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="a probe parameter: probe_inertial, probe_strain, probe_window "
                            "(default: the state's case's)")
    probe.add_argument("--out", default=None,
                       help="folder of the probes' file FILE_STEM.probe.nc (default: the "
                            "file's folder)")
    probe.add_argument("--quiet", action="store_true", help="no progress lines")
    yade = command("import-yade", "a run of benchmarks/yade_driver.py as a debond results "
                                  "file (netCDF)")
    yade.add_argument("dir", help="the driver's output folder")
    yade.add_argument("--out", default="results", help="output folder (default: results)")
    report = command("report", "figures and report.html of a sweep's folder")
    report.add_argument("dir", help="the sweep's output folder")
    report.add_argument("--out", default=None, help="report folder (default: DIR/report)")
    report.add_argument("--phi", type=float, default=None,
                        help="friction angle of the Mohr-Coulomb envelope [deg] "
                             "(default: atan(mu), the contact friction)")
    report.add_argument("--fault-dip", type=float, default=60.0, metavar="DEG",
                        help="dip of the pre-existing fault of the fault table, from the "
                             "horizontal, strike along y [deg], 0-90 (default: 60, a normal "
                             "fault)")
    report.add_argument("--fault-friction", default="0.6,0.85", metavar="MU[,MU...]",
                        help="friction coefficients mu_f of the fault [-], comma-separated "
                             "(default: 0.6,0.85, Byerlee's 1978 range)")
    return ap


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


def _probe(args):
    """``debond probe FILE``: strength probes of a stored state, written beside it as
    FILE_STEM.probe.nc, then summarised."""
    from debond.progress import event_line
    from demcore.experiment import probe_source, probe_state
    from demcore.protocol import events
    from demcore.results.files import check_writable
    from demcore.results.strength import write_dataset
    from demcore.study.grid import parse_settings

    settings = parse_settings(args.set)
    if args.path is not None:
        settings["probe_paths"] = args.path
    source = probe_source(args.file, args.xi)
    out = check_writable(Path(args.out) if args.out else source.parent)
    def sink(event):
        line = event_line(event)
        if line and not args.quiet:
            print(line, file=sys.stderr)

    with events.listening(sink):
        ds = probe_state(source, settings, args.confinement)
    stem = source.name.rsplit(".npz", 1)[0]
    path = out / f"{stem}.probe.nc"
    write_dataset(path, ds)
    print("\n".join(probe_lines(ds)))
    print(f"\nprobes: {path}")


HANDLERS = {"run": _run, "demo": _demo, "info": _info, "params": _params, "plot": _plot,
            "sweep": _sweep, "report": _report, "import-yade": _import_yade,
            "probe": _probe}


def main(argv: list[str] | None = None) -> int:
    """Run ``debond ARGV``; returns the exit status (0 done, 2 refused, 3 a physical stop or
    a case of ``debond run`` stopped with bonds left, ``stopped: max_snapshots``: its summary
    printed, then ``debond: stopped: REASON: ...`` on stderr; 130 interrupted; 141 its
    output's reader gone, as a command killed by SIGPIPE)."""
    argv = _join_negative_values(sys.argv[1:] if argv is None else list(argv))
    args = parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminated)
    try:
        _check_options(args)
        done = HANDLERS[args.command](args)
        if args.command == "run" and done is not None:
            from demcore.results.schema import read_results

            status = str(read_results(done).attrs.get("status", ""))
            if status.startswith("stopped:"):
                reason, _, detail = status[len("stopped:"):].strip().partition(" (")
                detail = detail[:-1] if detail.endswith(")") else detail
                print(f"debond: stopped: {reason}" + (f": {detail}" if detail else ""),
                      file=sys.stderr)
                return 3
    except PhysicalStop as exc:  # an outcome of the physics, not a failure of the code
        print(f"debond: stopped: {exc.reason}: {exc}", file=sys.stderr)
        return 3
    except (ParameterError, StateError, OutputError, InstabilityError) as exc:
        print(f"debond: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _interrupted()
    except BrokenPipeError:  # the reader went away (debond info ... | head): no traceback
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's flush at exit finds no pipe
        return 141
    except SystemError as exc:
        # the signal landed while a numba kernel handed its result back: numba wraps the
        # KeyboardInterrupt (Simulation.run unwraps it for the kernels it calls)
        if not isinstance(exc.__cause__, KeyboardInterrupt):
            raise
        return _interrupted()
    return 0


def _interrupted() -> int:
    """Say how to resume an interrupted run; exit status 130. A second signal must not break
    the shutdown with a traceback: a batch system signals the whole process group (this
    process once more), a user presses Ctrl-C twice."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    print("\ndebond: interrupted; run the same command again to resume from the last "
          "snapshot", file=sys.stderr)
    return 130


if __name__ == "__main__":
    sys.exit(main())
