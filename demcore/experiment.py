"""One oedometric debonding case end to end: prepare (a-h), dissolve (§6), write the results.

Files in the output folder, for a case named ``NAME`` (:func:`case_name`):

- ``NAME.nc``: the results, an xarray Dataset (``io.VARIABLES``), rewritten atomically after
  every snapshot; attribute ``status`` is ``running`` until the last bond is gone;
- ``NAME.checkpoint.npz``: the full state after the last snapshot, from which the same command
  resumes a killed case bit for bit; at the end it becomes
- ``NAME.final.npz``: the state once every bond is gone (:func:`load_state` reads it), for
  probes of the debonded skeleton;
- ``PREP.sample.npz``: the prepared sample after step h with its record, shared by every case
  with the same preparation (:func:`sample_name`); ``--from-sample`` starts any case from one;
- ``vtk/NAME_XXXX.vtk`` every ``vtk_every`` snapshots, if asked.
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np
import xarray as xr

from . import io
from .dissolve import Dissolution
from .engine import Simulation
from .errors import StateError
from .oedometer import Oedometer
from .params import CaseParams
from .prepare import flat_record, prepare
from .vtk import write_vtk

#: parameters that act only after step h: cases differing in them share a prepared sample
DISSOLUTION_ONLY = ("dA_early", "dA_late", "dA_switch", "max_snapshots", "min_checks")


def _digest(attrs: dict) -> str:
    return hashlib.sha1(json.dumps(attrs, sort_keys=True, default=str).encode()).hexdigest()[:8]


def case_name(p: CaseParams) -> str:
    """Readable, unique file stem of a case (a digest of every parameter ends it)."""
    return (f"{p.cementation}_P{p.pressure:g}_k{p.k0_init:g}_{p.model}_N{p.grains}_s{p.seed}_"
            f"{p.preset}_{_digest(p.to_attrs())}")


def sample_name(p: CaseParams) -> str:
    """File stem of the prepared sample: every parameter that acts up to step h."""
    attrs = {k: v for k, v in p.to_attrs().items() if k not in DISSOLUTION_ONLY}
    return f"{p.cementation}_P{p.pressure:g}_k{p.k0_init:g}_N{p.grains}_s{p.seed}_{_digest(attrs)}"


def _oedo_meta(oedo: Oedometer) -> dict:
    return dict(cemented=oedo.cemented, n_bond_f=oedo.n_bond_f, a_ref=oedo.a_ref)


def save_sample(path, oedo: Oedometer, record: dict):
    arrays, meta = oedo.sim.state()
    io.save_checkpoint(path, arrays, dict(sim=meta, oedo=_oedo_meta(oedo), record=record,
                                          params=oedo.params.to_attrs()))


def _save_state(path, oedo: Oedometer, diss: Dissolution, record: dict, n_snapshots: int):
    arrays, meta = oedo.sim.state()
    io.save_checkpoint(path, arrays, dict(sim=meta, oedo=_oedo_meta(oedo), record=record,
                                          dissolution=diss.as_meta(), n_snapshots=n_snapshots))


def load_state(path, params: CaseParams):
    """(Oedometer, meta) from a sample or checkpoint file."""
    arrays, meta = io.load_checkpoint(path)
    oedo = Oedometer(Simulation.from_state(arrays, meta["sim"]), params)
    for key, value in meta["oedo"].items():
        setattr(oedo, key, value)
    return oedo, meta


def run_case(params: CaseParams, out_dir, *, prepare_only=False, from_sample=None,
             vtk_every=None, progress=None) -> xr.Dataset | None:
    """Run one case into ``out_dir`` (resuming it if a checkpoint is there) and return its
    Dataset (None with ``prepare_only``). ``progress(event, **info)`` is told of every
    equilibrium check and snapshot (the CLI draws its progress bar from it)."""
    out = io.check_writable(out_dir)
    name = case_name(params)
    nc, ckpt = out / f"{name}.nc", out / f"{name}.checkpoint.npz"
    sample = Path(from_sample) if from_sample else out / f"{sample_name(params)}.sample.npz"
    tell = progress or (lambda event, **info: None)

    def on_check(phase, check, unbalanced):
        tell("check", phase=phase, check=check, unbalanced=unbalanced)

    if nc.exists() and not ckpt.exists() and not prepare_only:
        done = xr.load_dataset(nc)
        if done.attrs.get("status") == "complete":
            tell("complete", path=str(nc))
            return done
    if ckpt.exists() and nc.exists():
        oedo, meta = load_state(ckpt, params)
        diss = Dissolution(**meta["dissolution"])
        writer = io.ResultWriter.resume(nc, params)
        writer.snapshots = writer.snapshots[:meta["n_snapshots"]]
        record = meta["record"]
        tell("resume", snapshots=len(writer.snapshots))
    else:
        if sample.exists():
            oedo, meta = load_state(sample, params)
            record = meta["record"]
            tell("sample", path=str(sample))
        elif from_sample:
            raise StateError(f"prepared sample '{sample}' does not exist")
        else:
            oedo, record = prepare(params, progress=on_check)
            save_sample(sample, oedo, record)
            tell("prepared", path=str(sample), record=record)
        if prepare_only:
            return None
        diss = Dissolution.start(oedo)
        writer = io.ResultWriter.for_case(nc, params, flat_record(record))
        writer.attrs["prepared_sample"] = sample.name
        writer.attrs["status"] = "running"
        writer.append(diss.snapshot(oedo))
    if prepare_only:
        return None
    while not diss.done(oedo):
        snap = diss.increment(oedo, progress=on_check)
        writer.append(snap)
        if vtk_every and diss.increments % vtk_every == 0:
            (out / "vtk").mkdir(exist_ok=True)
            write_vtk(out / "vtk" / f"{name}_{diss.increments:04d}.vtk", oedo.sim)
        _save_state(ckpt, oedo, diss, record, len(writer.snapshots))
        tell("snapshot", snapshot=snap, increments=diss.increments)
    writer.attrs["status"] = "complete"
    writer.write()
    _save_state(out / f"{name}.final.npz", oedo, diss, record, len(writer.snapshots))
    ckpt.unlink(missing_ok=True)
    return xr.load_dataset(nc)


def run(cementation, pressure, k0_init, *, out_dir="results", **options) -> xr.Dataset:
    """Python entry point: ``run('13MB', 1e6, 0.7, grains=500, out_dir='results')``.

    Keyword options are :class:`CaseParams` fields (``preset`` included) or the options of
    :func:`run_case`. Returns the results Dataset.
    """
    from .params import make_case

    case_opts = {k: options.pop(k) for k in list(options)
                 if k not in ("prepare_only", "from_sample", "vtk_every", "progress")}
    params = make_case(cementation, pressure, k0_init, **case_opts)
    return run_case(params, out_dir, **options)
