"""One oedometric debonding case end to end: prepare (a-h), dissolve (§6), write the results.

The case runs the pipeline of :data:`demcore.protocol.stages.STAGES` (preparation stages e,
g, h, each stored; then the dissolution) and tells its listener what happens through the
typed events of :mod:`demcore.protocol.events`. Files in the output folder, for a case named
``NAME`` (:func:`demcore.protocol.stages.case_name`):

- ``NAME.nc``: the results, an xarray Dataset (:data:`demcore.results.schema.VARIABLES`),
  rewritten atomically with the checkpoint at most every ``save_every`` seconds
  (:data:`SAVE_EVERY`) and when the run ends or is stopped; attribute ``status`` is
  ``running``, then ``complete`` once the last bond is gone (or ``stopped: max_snapshots
  (...)`` if the cap on increments came first);
- ``NAME.lock`` while a process runs the case (host, pid): a second run of the same case
  into the same folder is refused, a lock left by a killed run is taken over;
- ``NAME.checkpoint.npz``: the full state after the last snapshot saved, from which the same
  command resumes a killed case bit for bit; at the end it becomes
- ``NAME.final.npz``: the state once every bond is gone (:func:`load_state` reads it), for
  probes of the debonded rock;
- ``PREP.sample.npz``: the prepared sample after step h with its record, shared by every case
  with the same preparation; ``--from-sample`` starts any case from one with the same
  preparation (the stiffness model may differ);
- ``PREP.after_e.npz``, ``PREP.after_g.npz``: the stored states after steps e and g (with the
  random generator's state), shared by every case with the same parameters up to them
  (:meth:`demcore.protocol.stages.Stage.key`): a study prepares each skeleton once;
- ``vtk/NAME_XXXX_<part>.vtu`` (grains, contacts, bonds, walls) of snapshot 0, every
  ``vtk_every``-th snapshot and the final state, if asked, and ``vtk/NAME.pvd``, the
  collection ParaView opens as one time series (time = snapshot index; xi and the dissolved
  surface are each file's field data: :mod:`demcore.results.vtk`).
"""
from __future__ import annotations

import dataclasses
import inspect
import json
import math
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import xarray as xr

from demcore.engine.state import INTACT
from demcore.errors import ParameterError, StateError
from demcore.protocol import boundary, events
from demcore.protocol.dissolve import Dissolution
from demcore.protocol.events import (Ended, ModelSwitch, Resumed, Snapshot, StageStored,
                                     Started, Waiting)
from demcore.protocol.oedometer import Oedometer
from demcore.protocol.params import CaseParams
from demcore.protocol.phases import first_dissolution
from demcore.protocol.prepare import Sample, flat_record
from demcore.protocol.prediction import split_at_h, stiffness_lost, twin_params
from demcore.protocol.stages import (DISSOLUTION, PROBES, SAMPLE, STAGE, THEORY, TWIN, Stage,
                                     added_upto, asked, case_name, digest, upto)
from demcore.protocol.trackers import contact_young
from demcore.results.checkpoint import load_checkpoint, save_checkpoint
from demcore.results.files import NETCDF_LOCK, Lock, check_writable
from demcore.results.provenance import check_same_code, code_identity
from demcore.results.schema import ResultWriter
from demcore.results.prediction import write_prediction
from demcore.results.strength import Branch, probe_dataset, write_probes
from demcore.results.vtk import SNAPSHOT_FIELDS, Series
from demcore.yade.cases import oedometer_from_yade


STAGE_WAIT = 6 * 3600.0
"""The longest wait [s] for a preparation stage another process is storing: a stage takes
minutes, the whole preparation of 3000 grains under ``paper`` about an hour; a holder still
at it after six hours is taken as stuck (the waiting case stops with a StateError)."""

SAVE_EVERY = 10.0
"""Default wall time [s] between two saves of a dissolving case (results file and checkpoint).

A save rewrites the whole results file and the checkpoint, which costs a small case more
than its increments do (docs/performance.md), so snapshots are gathered in memory between
saves. A run stopped by Ctrl-C, SIGTERM or an error saves its last snapshot before it ends,
so only a run killed outright (SIGKILL, a lost host) loses work: at most this much. 0 saves
after every snapshot."""


def state_of(oedo: Oedometer, record: dict, **extra) -> tuple[dict, dict]:
    """(arrays, meta) of a checkpoint: the oedometer's full state
    (:meth:`~demcore.protocol.oedometer.Oedometer.state`), its preparation record, the case
    parameters, the code that made it (:func:`~demcore.results.provenance.code_identity`)
    and ``extra`` metadata (JSON-serialisable)."""
    arrays, meta = oedo.state()
    return arrays, dict(meta, record=record, params=oedo.params.to_attrs(),
                        code=code_identity(), **extra)


def save_state(path, oedo: Oedometer, record: dict, **extra):
    """Store :func:`state_of` the oedometer in one checkpoint file."""
    save_checkpoint(path, *state_of(oedo, record, **extra))


def prepared(params: CaseParams, out: Path, *, until: str = SAMPLE.name):
    """The state after preparation stage ``until`` (a name of
    :data:`~demcore.protocol.stages.PREPARATION`), from the deepest stored stage that this
    case shares, each missing stage run (:attr:`Stage.run`) and stored in ``out`` on the
    way. Every stage is stored and then read back, so a case prepared alone and one whose
    prefix another case prepared go through the same bits; a stage that another process is
    storing is waited for and read. Emits a :class:`~demcore.protocol.events.StageStored`
    for each stage stored.

    Returns (Sample, path of the stored stage)."""
    chain = upto(until)
    have = [i for i, stage in enumerate(chain) if (out / stage.file(params)).exists()]
    start = have[-1] + 1 if have else 0
    sample = _load_stage(out, params, chain[start - 1]) if start else None
    for stage in chain[start:]:
        with _stage_lock(out, params, stage):  # waits while another process stores it
            if not (out / stage.file(params)).exists():
                t0 = time.perf_counter()
                sample = stage.run(params, sample)
                sample.record["wall_time"] = (sample.record.get("wall_time", 0.0)
                                              + time.perf_counter() - t0)
                _store(out, stage, sample)
        sample = _load_stage(out, params, stage)
    return sample, out / chain[-1].file(params)


def finished(status) -> bool:
    """Whether a results file's ``status`` says the case has ended: ``complete`` (every bond
    gone) or ``stopped: REASON`` (e.g. the max_snapshots cap reached with bonds left)."""
    return status == "complete" or str(status).startswith("stopped:")


def _stage_lock(out, params, stage: Stage):
    """The lock of a stored stage; a second process that needs the stage waits for the
    first (a :class:`~demcore.protocol.events.Waiting` event), for at most
    :data:`STAGE_WAIT`, and then reads it."""
    name = stage.file(params)
    return Lock(out / f"{name}.lock", f"the preparation stage '{name}'",
                wait=lambda owner: events.emit(Waiting(stage.name, str(out / name),
                                                       owner.get("pid"))),
                wait_limit=STAGE_WAIT)


def _store(out, stage: Stage, sample: Sample):
    path = out / stage.file(sample.oedo.params)
    save_state(path, sample.oedo, sample.record, stage=stage.name,
               stage_key=stage.key(sample.oedo.params), rng=sample.rng.bit_generator.state)
    events.emit(StageStored(stage.name, str(path)))


def _load_stage(out, params, stage: Stage) -> Sample:
    path = out / stage.file(params)
    oedo, meta = load_state(path, params)
    check_same_code(path, meta)
    if meta.get("stage_key") != json.loads(json.dumps(stage.key(params), default=str)):
        raise StateError(f"stored stage '{path}' was prepared with other parameters than "
                         "its name says; delete it")
    rng = np.random.default_rng()
    rng.bit_generator.state = meta["rng"]
    return Sample(oedo, rng, meta["record"])


def check_sample(path, meta, params: CaseParams):
    """Refuse a prepared sample (``--from-sample``) whose preparation differs from the case's:
    every parameter acting up to step h must agree, but the stiffness model (a sample may be
    dissolved under another model, docs/model.md §6). Names the first difference."""
    theirs = meta.get("params")
    if theirs is None:
        raise StateError(f"'{path}' holds no case parameters: it is not a prepared sample "
                         "of debond")
    differs = SAMPLE.first_difference(params, theirs, allowed=("model",))
    if differs:
        name, stored, asked = differs
        raise StateError(
            f"prepared sample '{path}' does not match the case: {name} = {stored!r} in the "
            f"sample, {asked!r} asked; run the case without --from-sample, or ask for the "
            "sample's values")


def stiffness_switch(oedo: Oedometer, sample_params: dict) -> dict | None:
    """What changes when a prepared sample is dissolved under another stiffness model than
    it was prepared under (docs/model.md §6): its contacts keep the moduli of the sample's model
    until the first increment applies the case's (:meth:`Oedometer.update_moduli`), so k0
    moves there with no bond broken. None when the models agree; else ``sample_model``,
    ``young_mean_sample`` [Pa], the mean modulus of the real sphere-sphere contacts now
    (from their kn, :func:`demcore.protocol.trackers.contact_young`), and
    ``young_mean_model`` [Pa], their mean under the case's model on the same state (before
    the first increment's dA)."""
    theirs = CaseParams.with_older(sample_params).get("model")
    if theirs == oedo.params.model:
        return None
    on = oedo.sim.pairs.active != 0
    return dict(sample_model=str(theirs),
                young_mean_sample=float(contact_young(oedo.sim).mean()) if on.any() else 0.0,
                young_mean_model=float(oedo.moduli()[0][on].mean()) if on.any() else 0.0)


def load_state(path, params: CaseParams):
    """(Oedometer, meta) from a sample or checkpoint file."""
    arrays, meta = load_checkpoint(path)
    return Oedometer.restore(arrays, meta, params), meta


class Source(NamedTuple):
    """A state a case's dissolution can start from, read and checked: ``kind`` (one of
    :data:`SOURCES`), ``path`` (the file it was read from: the checkpoint, the YADE state,
    the prepared sample given or the one this case's preparation stored), the ``oedo`` and
    its preparation ``record``, and ``meta``, the metadata of the file read: a checkpoint's
    (its dissolution's progress and saved snapshots) when resuming, a prepared sample's
    (the case it was prepared for)."""

    kind: str
    path: Path
    oedo: Oedometer
    record: dict
    meta: dict | None = None


SOURCES = ("checkpoint", "yade", "sample", "preparation")
"""Where a case starts from, first match first: its own checkpoint (resumed), a YADE state
after h (``--from-yade``), a prepared sample of debond (``--from-sample``), or a preparation
(from the deepest stage stored)."""


def given_source(params: CaseParams, from_sample=None, from_yade=None) -> Source | None:
    """The state a case is told to start from, read once and checked against ``params``
    (StateError naming the first difference): a YADE state after h
    (:func:`demcore.yade.cases.oedometer_from_yade`) or a prepared sample of debond
    (:func:`check_sample`); None if neither is given. Writes nothing, so a refusal leaves no
    trace."""
    if from_sample and from_yade:
        raise StateError("give --from-sample or --from-yade, not both")
    if from_yade:
        path = Path(from_yade)
        return Source("yade", path, *oedometer_from_yade(path, params))
    if from_sample:
        path = Path(from_sample)
        if not path.exists():
            raise StateError(f"prepared sample '{path}' does not exist")
        arrays, meta = load_checkpoint(path)
        check_sample(path, meta, params)
        return Source("sample", path, Oedometer.restore(arrays, meta, params), meta["record"],
                      meta)
    return None


def case_start(params: CaseParams, out: Path, name: str, given: Source | None = None):
    """The dissolution of case ``name`` in ``out`` ready to run, from the first of
    :data:`SOURCES` there is: its checkpoint (with its results file: the run goes on where it
    was saved), else ``given`` (:func:`given_source`), else the prepared sample
    (:func:`prepared`, which computes and stores what is missing). Returns (Source,
    Dissolution, ResultWriter): a resumed writer holds the snapshots the checkpoint saw, a
    new one the first snapshot (xi = 0). Emits which: :class:`~demcore.protocol.events.Resumed`
    or :class:`~demcore.protocol.events.Started` (and a
    :class:`~demcore.protocol.events.ModelSwitch` where the models differ)."""
    nc, ckpt = out / f"{name}.nc", out / f"{name}.checkpoint.npz"
    if ckpt.exists() and nc.exists():
        oedo, meta = load_state(ckpt, params)
        check_same_code(ckpt, meta)
        writer = ResultWriter.resume(nc, params)
        if len(writer.snapshots) < meta["n_snapshots"]:
            raise StateError(
                f"'{nc.name}' holds {len(writer.snapshots)} snapshots but its checkpoint "
                f"'{ckpt.name}' was taken after {meta['n_snapshots']}: they are not of one run "
                f"(two runs wrote here at once?); delete both to run the case again")
        writer.snapshots = writer.snapshots[:meta["n_snapshots"]]
        writer.attrs["threads"] = params.threads  # a setting of this run
        events.emit(Resumed(len(writer.snapshots)))
        source = Source("checkpoint", ckpt, oedo, meta["record"], meta)
        return source, Dissolution(**meta["dissolution"]), writer
    if given is not None:
        source = given
        events.emit(Started(source.kind, str(source.path)))
    else:
        (oedo, _, record), path = prepared(params, out)
        source = Source("preparation", path, oedo, record)
    diss = Dissolution.start(source.oedo)
    writer = ResultWriter.for_case(nc, params, flat_record(source.record))
    writer.attrs["prepared_sample"] = source.path.name
    writer.attrs["status"] = "running"
    switch = (stiffness_switch(source.oedo, source.meta["params"]) if source.kind == "sample"
              else None)
    if switch:
        writer.attrs.update(switch)
        events.emit(ModelSwitch(**switch))
    writer.append(diss.snapshot(source.oedo))
    return source, diss, writer


def run_case(params: CaseParams, out_dir, *, until: str | None = None, from_sample=None,
             from_yade=None, vtk_every=None, on_event=None,
             save_every=SAVE_EVERY) -> xr.Dataset | None:
    """Run one case into ``out_dir`` (resuming it if a checkpoint is there) and return its
    Dataset. ``until``: the last stage to run (:data:`~demcore.protocol.stages.STAGES`): a
    preparation stage ('e', 'g', 'h') stores it and returns None; 'dissolution' runs the
    case to its last bond; 'theory' and 'probes' then add the two-phase predictions
    (:func:`theory_case`) and the strength probes (:func:`probe_case`), those of them the
    case asks for. Default: the last stage the case asks for.
    ``from_sample``: a prepared sample of debond; ``from_yade``: a YADE state after h
    (:func:`demcore.yade.cases.oedometer_from_yade`), whose dissolution debond runs.
    ``on_event(event)`` receives every event of the run (:mod:`demcore.protocol.events`:
    each phase, equilibrium check, stored stage, snapshot, probe and the end; the CLI draws
    its progress bars from them). ``save_every`` [s]: the longest wall time between two
    saves of the results file and checkpoint (:data:`SAVE_EVERY`). Every refusal comes
    before anything is written."""
    if not save_every >= 0:
        raise ParameterError(f"save_every = {save_every!r} s must be >= 0 (0: save after "
                             "every snapshot)")
    until = asked(params)[-1].name if until is None else until
    if until not in STAGE:
        raise ParameterError(f"until = {until!r}: expected one of {list(STAGE)}")
    first = first_dissolution(params)
    if first > params.max_snapshots:
        raise ParameterError(
            f"dA_early = {params.dA_early!r} e^m_log um^2 dissolves the smallest bond "
            f"(area_min = {params.area_min!r} m^2) in {first:.3g} increments, more than "
            f"max_snapshots = {params.max_snapshots}: the case would dissolve no bond at "
            "all before its cap; take a larger dA_early or a larger max_snapshots")
    if not STAGE[until].asked(params):
        raise ParameterError(f"until = {until!r}: the case asks for no {until} (probe_xi is "
                             "empty); set probe_xi, e.g. 0,1")
    if from_yade and params.theory == "on":
        raise ParameterError("theory = 'on' measures its constants on debond's preparation "
                             "of the case (its sample at h, its untreated twin): a case "
                             "dissolved from a YADE state has neither; leave theory out")
    if (from_sample and params.theory == "on"
            and Path(from_sample).resolve().parent != Path(out_dir).resolve()):
        raise ParameterError(f"theory = 'on' splits the stresses of the case's sample at h: "
                             f"'{from_sample}' must lie in the output folder '{out_dir}' "
                             "(copy it there), or leave theory out")
    given = given_source(params, from_sample, from_yade)
    out = check_writable(out_dir)
    name = case_name(params)
    with events.listening(on_event):
        if STAGE[until].stored:
            prepared(params, out, until=until)
            return None
        with Lock(out / f"{name}.lock", f"case '{name}'"):
            ds, before = _dissolve(params, out, name, given, vtk_every, save_every)
            for stage in added_upto(until):
                if stage.asked(params):
                    ds, ran = _ADD[stage.name](params, out, name, ds)
                    before = before and not ran
        events.emit(Ended(ds.attrs["status"], str(out / f"{name}.nc"), before=before))
        return ds


def _dissolve(params, out, name, given, vtk_every, save_every):
    """run_case from where the case starts (:func:`case_start`) to the last bond: the
    dissolution stage's increments (:attr:`Stage.run`), each snapshot written, the state
    saved at most every ``save_every`` s and when the run stops; with ``probe_xi``, the
    state at the first snapshot at or past each of its values kept for the probes
    (:func:`branch_file`). Returns (Dataset, whether the case had ended before)."""
    nc, ckpt = out / f"{name}.nc", out / f"{name}.checkpoint.npz"
    if nc.exists() and not ckpt.exists():
        with NETCDF_LOCK:
            done = xr.load_dataset(nc)
        if finished(done.attrs.get("status")):
            return done, True
    source, diss, writer = case_start(params, out, name, given)
    oedo, record = source.oedo, source.record
    series = Series(out / "vtk", name, before=len(writer.snapshots)) if vtk_every else None
    pending = [xi for xi in params.probe_xi if not (out / branch_file(name, xi)).exists()]

    def to_vtk(final=False):
        if series is not None:
            series.snapshot(len(writer.snapshots) - 1, vtk_every, oedo.sim, final=final,
                            **{k: writer.snapshots[-1][k] for k in SNAPSHOT_FIELDS})

    def keep_branches():
        """The state of this snapshot for every probe_xi it reaches first."""
        snap = writer.snapshots[-1]
        while pending and snap["xi"] >= pending[0]:
            save_state(out / branch_file(name, pending.pop(0)), oedo, record,
                       dissolution=diss.as_meta(), n_snapshots=len(writer.snapshots),
                       branch=Branch(len(writer.snapshots) - 1, float(snap["xi"]),
                                     float(snap["k0"]), float(snap["sigma_z"]))._asdict())

    to_vtk()  # snapshot 0 (or the checkpoint's snapshot of a resumed run)
    if source.kind != "checkpoint":
        keep_branches()
    unsaved, saved_at = None, time.monotonic()  # the newest snapshot's state, not on disk yet

    def save():
        nonlocal unsaved, saved_at
        writer.write()  # before the checkpoint: a results file ahead of it is cut on resume
        save_checkpoint(ckpt, *unsaved)
        unsaved, saved_at = None, time.monotonic()

    try:
        for snap in DISSOLUTION.run(diss, oedo):
            writer.append(snap, write=False)
            to_vtk(final=diss.done(oedo))
            keep_branches()
            unsaved = state_of(oedo, record, dissolution=diss.as_meta(),
                               n_snapshots=len(writer.snapshots))
            if time.monotonic() - saved_at >= save_every:
                save()
            events.emit(Snapshot(snap, diss.increments))
    except BaseException:
        if unsaved is not None:  # stopped (Ctrl-C, SIGTERM, an error): keep what was computed
            save()
        raise
    left = oedo.sim.bonds.count(INTACT)
    writer.attrs["status"] = "complete" if left == 0 else (
        f"stopped: max_snapshots ({left} of {diss.n_bond0} bonds left after "
        f"{diss.increments} increments)")
    writer.write()
    save_state(out / f"{name}.final.npz", oedo, record, dissolution=diss.as_meta(),
               n_snapshots=len(writer.snapshots))
    ckpt.unlink(missing_ok=True)
    with NETCDF_LOCK:
        return xr.load_dataset(nc), False


def branch_file(name: str, xi: float) -> str:
    """The file of the state a case's probes at ``xi`` branch from: its first snapshot at
    or past xi (``NAME.branch_xiXI.npz``; ``meta['branch']``: the snapshot, its xi, k0 and
    sigma_z [Pa])."""
    return f"{name}.branch_xi{xi:g}.npz"


def added_done(params: CaseParams, attrs: dict, until: str | None = None) -> bool:
    """Whether a results file's attributes hold the stages added to the dissolution that
    the case asks for (the theory, the probes; :meth:`Stage.done`): every one, or those up
    to the stage ``until`` (:func:`~demcore.protocol.stages.added_upto`)."""
    return all(stage.done(params, attrs) for stage in added_upto(until))


def twin_record(params: CaseParams, out: Path) -> dict:
    """The record of the case's untreated twin (:data:`~demcore.protocol.stages.TWIN`,
    :func:`demcore.protocol.prediction.virgin_line`): read where it is stored in ``out``,
    else run from the twin's stage g (:func:`prepared`, stored on the way) and stored; a
    twin another process is storing is waited for."""
    twin = twin_params(params)
    with _stage_lock(out, twin, TWIN):
        if not (out / TWIN.file(twin)).exists():
            sample, _ = prepared(twin, out, until="g")
            _store(out, TWIN, TWIN.run(twin, sample))
    return _load_stage(out, twin, TWIN).record["twin"]


def theory_case(params: CaseParams, out: Path, name: str, ds: xr.Dataset):
    """The theory stage of a dissolved case: the two-phase predictions
    (:func:`demcore.protocol.prediction.predict`) from the split of its prepared sample at
    h, K_c of its preparation record and its twin (:func:`twin_record`), added to its
    results file (``theory_status`` complete, ``theory_key``). A case that stopped before
    its last bond is not predicted. Returns (Dataset, whether the theory ran now)."""
    if ds.attrs.get("status") != "complete" or THEORY.done(params, ds.attrs):
        return ds, False
    sample = out / ds.attrs["prepared_sample"]
    if not sample.exists():
        raise StateError(f"case '{name}' started from '{sample.name}', which is not in "
                         f"'{out}': its theory splits the stresses of that state at h")
    t0 = time.perf_counter()
    oedo, _ = load_state(sample, params)
    twin = twin_record(params, out)
    k_c = ds.attrs["prep_after_e_sigma_x"] / ds.attrs["prep_after_e_sigma_z"]
    lost = stiffness_lost(ds.young_mean.values, ds.xi.values, params)
    made = THEORY.run(params, split_at_h(oedo, params), k_c, twin, lost)
    made["wall_time"] = time.perf_counter() - t0
    ds = write_prediction(out / f"{name}.nc", ds, made, key=digest(THEORY.key(params)),
                          attrs=dict(twin_file=TWIN.file(twin_params(params))))
    return ds, True


def probe_case(params: CaseParams, out: Path, name: str, ds: xr.Dataset):
    """The probes stage of a dissolved case (:func:`demcore.protocol.probes.probe` from
    each branch state the dissolution kept), added to its results file after each branch
    (``probe_status`` ``running (k of n)``, then ``complete``). A case that stopped before
    its last bond is not probed (its status says why). Returns (Dataset, whether probes
    ran now)."""
    nc = out / f"{name}.nc"
    if ds.attrs.get("status") != "complete" or PROBES.done(params, ds.attrs):
        return ds, False
    key, branches, sets = digest(PROBES.key(params)), [], []
    for k, xi in enumerate(params.probe_xi, start=1):
        path = out / branch_file(name, xi)
        if not path.exists():
            raise StateError(
                f"case '{name}' was dissolved without keeping its state at xi = {xi:g} "
                f"('{path.name}' is missing): its probes cannot branch there. Delete "
                f"'{nc.name}' and '{name}.final.npz' to run the dissolution again with "
                "probe_xi set (the same bits), or probe at xi values it kept")
        oedo, meta = load_state(path, params)
        check_same_code(path, meta)
        sets.append(PROBES.run(oedo, xi))
        branches.append(Branch(**meta["branch"]))
        ds = write_probes(nc, ds, params.probe_xi, branches, sets,
                          status="complete" if k == len(params.probe_xi)
                          else f"running ({k} of {len(params.probe_xi)})", key=key,
                          attrs=params.acting(("probe",)))
    return ds, True


_ADD = {THEORY.name: theory_case, PROBES.name: probe_case}
"""The runner of each stage added to the dissolution's results file."""


def probe_source(path, xi: float | None = None) -> Path:
    """The stored state a probe of ``path`` starts from: ``path`` itself (a state of
    debond: a prepared sample, a checkpoint, a final or a branch state), or, for a results
    file ``NAME.nc``, the state at ``xi`` its case kept beside it: the branch
    ``NAME.branch_xiXI.npz``, the final state for xi = 1, the prepared sample for xi = 0."""
    path = Path(path)
    if path.suffix != ".nc":
        if xi is not None:
            raise ParameterError(f"--xi = {xi:g} is for a results file; '{path.name}' is a "
                                 "state already: leave --xi out")
        return path
    if xi is None:
        raise ParameterError(f"'{path.name}' is a results file: give --xi, the debonding "
                             "factor of the state to probe (0, 1, or a probe_xi its case kept)")
    name = path.name[:-len(".nc")]
    candidates = [path.with_name(branch_file(name, xi))]
    if xi == 1.0:
        candidates.append(path.with_name(f"{name}.final.npz"))
    if xi == 0.0 and path.exists():
        with NETCDF_LOCK:
            attrs = xr.open_dataset(path).attrs
        if "prepared_sample" in attrs:
            candidates.append(path.with_name(attrs["prepared_sample"]))
    found = next((c for c in candidates if c.exists()), None)
    if found is None:
        raise StateError(f"no state of '{path.name}' at xi = {xi:g} is kept beside it (looked "
                         f"for {', '.join(c.name for c in candidates)}); run the case with "
                         f"--set probe_xi={xi:g} to keep it")
    return found


def probe_state(path, settings: dict | None = None, confinement: float | None = None):
    """Strength probes (:func:`demcore.protocol.probes.probe`) from a stored state of
    debond (:func:`probe_source`), its case's probe parameters replaced by ``settings``
    (``probe_paths``, ``probe_inertial``, ``probe_strain``, ``probe_window``; any other is
    refused: it would not be the state's case), the triaxial at ``confinement`` [Pa] if
    given. Returns the probes as a Dataset (:func:`demcore.results.strength.probe_dataset`)
    with the case's parameters and the source as attributes; nothing is written."""
    settings = dict(settings or {})
    probe_names = {f.name for f in dataclasses.fields(CaseParams)
                   if f.metadata["acts"] == "probe"} - {"probe_xi"}
    other = sorted(set(settings) - probe_names)
    if other:
        raise ParameterError(f"{other[0]} cannot be set for a probe of a stored state (it "
                             "would not be the state's case); set one of "
                             f"{sorted(probe_names)}")
    if confinement is not None and not (math.isfinite(confinement) and confinement > 0):
        raise ParameterError(f"--confinement = {confinement!r} Pa must be > 0")
    arrays, meta = load_checkpoint(path)
    if "params" not in meta:
        raise StateError(f"'{path}' holds no case parameters: not a state of debond")
    params = CaseParams.from_attrs({**meta["params"], **settings})
    oedo = Oedometer.restore(arrays, meta, params)
    n_bond0 = meta.get("dissolution", {}).get("n_bond0")
    intact = oedo.sim.bonds.count(INTACT)
    xi = 0.0 if n_bond0 is None else (1.0 - intact / n_bond0 if n_bond0 else 1.0)
    sx, sz = boundary.stresses(oedo.sim)
    branch = Branch(int(meta.get("n_snapshots", 1)) - 1, xi, sx / sz, sz)
    probes = PROBES.run(oedo, xi, confinement)
    code = code_identity()
    attrs = {**params.to_attrs(), "probe_source": Path(path).name,
             "probe_confinement": "none" if confinement is None else confinement,
             "made_by": "debond probe", "code_source": code["source"],
             "code_commit": code["commit"] or "unknown"}
    return probe_dataset([xi], [branch], [probes], attrs)


def run(cementation, pressure, k0_init, *, out_dir="results", **options) -> xr.Dataset:
    """Python entry point: ``run('13MB', 1e6, 0.7, grains=500, out_dir='results')``.

    Keyword options are the keyword options of :func:`run_case` (every one, read from its
    signature: ``until``, ``from_sample``, ``from_yade``, ``on_event`` ...) or
    :class:`CaseParams` fields (``preset`` included). Returns the results Dataset.
    """
    from demcore.protocol.params import make_case

    names = [name for name, p in inspect.signature(run_case).parameters.items()
             if p.kind is p.KEYWORD_ONLY]
    run_options = {name: options.pop(name) for name in names if name in options}
    params = make_case(cementation, pressure, k0_init, **options)
    return run_case(params, out_dir, **run_options)
