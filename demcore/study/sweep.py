"""Sweeps: every case of a :class:`demcore.study.grid.Study` on local processes or a Dask cluster.

:func:`run_sweep` runs the cases as a tree of tasks, one task per stage of the pipeline
(:data:`demcore.protocol.stages.STAGES`): each distinct skeleton (e), each distinct confined
sample (g) on it, each prepared sample (h) on that, then the dissolution of each case as
soon as its sample exists, and after it the stages the case adds to its results (the theory,
the probes), each a task of its own (:func:`plan`). Cases that share a stage's key share its task, so
the three k0_init of a cementation and pressure share a-g, and every cementation with the
same E_cem and pressure shares a-e. A case whose results
file says ``status = complete`` is skipped; a failed task is retried once, then recorded with
its error while the rest go on. ``DIR/sweep_status.json`` (rewritten atomically after every
task) holds the state of every case and sample; a failed case is tried again by the next run.
Local worker processes by default; dask.distributed (imported only then) with a scheduler's
address or the study's ``[cluster]``.
"""
import concurrent.futures
import dataclasses
import datetime
import importlib
import json
import multiprocessing
import os
import time
import traceback
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import NamedTuple

import numba
import xarray as xr
from tqdm import tqdm

from demcore.results.files import NETCDF_LOCK, Lock, atomic_write, check_writable
from demcore.results.provenance import code_identity
from demcore.errors import ParameterError, PhysicalStop, StateError
from demcore.experiment import added_done, finished, run_case
from demcore.protocol.params import AXES, CaseParams
from demcore.protocol.stages import PREPARATION, asked
from demcore.study.grid import JOBQUEUE, Case, count

STATUS_FILE = "sweep_status.json"
LOCK_FILE = "sweep.lock"  # one sweep at a time writes a folder
ATTEMPTS = 2  # a failed task is retried once
SCHEDULER_TIMEOUT = 5.0  # [s] to reach a dask scheduler before the sweep is refused


class SweepResult(NamedTuple):
    """What a sweep did: names of the ``complete`` cases (run now or before), of those
    ``skipped`` (complete before), the ``failed`` ones (name -> error), the ``stopped`` ones
    (name -> the physical stop's message, :class:`demcore.errors.PhysicalStop`: an outcome,
    not a failure) and the status file."""

    complete: tuple
    skipped: tuple
    failed: dict
    status_path: Path
    stopped: dict = {}


def run_sweep(study, out_dir, *, workers=None, scheduler=None, threads=None, runner=None,
              progress=True):
    """Run every case of a study into ``out_dir``; resumable, failures recorded.

    Parameters
    ----------
    study : Study
        The cases (:func:`demcore.study.grid.load_study`).
    out_dir : str or Path
        Output folder of the results, prepared samples and ``sweep_status.json``.
    workers : int, optional
        Local worker processes (default: the CPUs over ``threads``); 0 runs every task in
        this process, one after another.
    scheduler : str, optional
        Address of a running dask.distributed scheduler ('tcp://host:8786'); the workers
        must see ``out_dir``. Without it, ``study.cluster`` (if any) is started.
    threads : int, optional
        Numba threads per task [-] (default ``study.threads``).
    runner : callable, optional
        ``runner(params, out_dir, until)`` runs one task, the case's pipeline up to the
        stage ``until`` (default :func:`run_one`); it must be picklable for worker
        processes.
    progress : bool
        Draw a progress bar (tqdm) over the cases.

    Returns
    -------
    SweepResult
    """
    out = check_writable(out_dir)
    threads = study.threads if threads is None else count("threads", threads, least=1)
    if threads > numba.config.NUMBA_NUM_THREADS:
        raise ParameterError(f"threads = {threads} must be at most "
                             f"{numba.config.NUMBA_NUM_THREADS} (the threads numba may use "
                             "here)")
    workers = None if workers is None else count("workers", workers, least=0)
    with Lock(out / LOCK_FILE, f"the sweep folder '{out}'"):
        return _run_sweep(study, out, workers, scheduler, threads, runner or run_one, progress)


@dataclasses.dataclass(frozen=True)
class Task:
    """One task of a sweep: one stage of the pipeline for the cases that share it.

    ``stage``: the stage's name (:data:`~demcore.protocol.stages.STAGES`); ``file``: what it
    leaves in the output folder (:meth:`~demcore.protocol.stages.Stage.file`: a stored
    stage, or the case's results ``NAME.nc``, which its dissolution writes and its theory and
    probes add to); ``params``: what it runs (for a shared stage, the first case that needs
    it: every case sharing a stage has the same key); ``case``: the :class:`Case` of a
    case's own stage. Two tasks of one stage that leave the same file are one."""

    stage: str
    file: str
    params: CaseParams = dataclasses.field(compare=False)
    case: Case | None = dataclasses.field(default=None, compare=False)

    @property
    def is_case(self) -> bool:
        """Whether the task is a case's own (its dissolution, or a stage added to its
        results), else a stored preparation stage."""
        return self.case is not None


class Plan(NamedTuple):
    """The tasks of a sweep as a tree: ``roots`` can start now (in the cases' order),
    ``children`` maps a stage task to the tasks that wait for it, ``stages`` lists every
    stage task."""

    roots: list
    children: dict
    stages: list


def plan(cases, out) -> Plan:
    """The tasks of a sweep, one per stage of :data:`~demcore.protocol.stages.STAGES` that a
    case asks for: each case needs the preparation stages after the deepest one stored in
    ``out``, then its own, one after the other: the dissolution, then the theory (with
    ``theory = 'on'``) and the probes (with ``probe_xi``); a preparation stage that several
    cases share is one task, run with the first case's parameters."""
    roots, children, stages = {}, {}, {}
    for case in cases:
        chain = [Task(stage.name, stage.file(case.params), case.params)
                 for stage in PREPARATION]
        stored = [i for i, task in enumerate(chain) if (out / task.file).exists()]
        chain = chain[stored[-1] + 1:] if stored else chain
        tasks = [stages.setdefault(task, task) for task in chain]
        tasks += [Task(stage.name, stage.file(case.params), case.params, case)
                  for stage in asked(case.params) if not stage.stored]
        for parent, child in zip(tasks, tasks[1:]):
            children.setdefault(parent, {})[child] = None
        roots[tasks[0]] = None
    return Plan(list(roots), {k: list(v) for k, v in children.items()}, list(stages))


def _triage(study, out, status):
    """(names of the cases complete before, {name: stop record} of those stopped before,
    the cases to run), each case's entry in ``status`` set to match. A physical stop of the
    same code is deterministic: such a case is not run again."""
    skipped = tuple(case.name for case in study.cases if _complete(out, case))
    stopped_before = {case.name: status.previous[case.name] for case in study.cases
                      if status.previous.get(case.name, {}).get("state") == "stopped"}
    for case in study.cases:
        ended = _status_of(out / f"{case.name}.nc")
        if finished(ended) and ended != "complete":
            stopped_before[case.name] = _stopped_file(ended)
    todo = [case for case in study.cases
            if case.name not in skipped and case.name not in stopped_before]
    for case in study.cases:
        if case.name in skipped:
            status.case(case, state="complete")
        elif case.name in stopped_before:
            status.case(case)
        else:
            status.case(case, state="pending", attempts=0, error=None, traceback=None)
    return skipped, stopped_before, todo


def _run_sweep(study, out, workers, scheduler, threads, runner, progress):
    """The sweep in the locked folder ``out``: the cases sorted by what their results files
    and the last status say (:func:`_triage`), the plan of the rest (:func:`plan`), then
    every task through the pool (:class:`_Scheduler`)."""
    status = _Status(out / STATUS_FILE, study)
    skipped, stopped_before, todo = _triage(study, out, status)
    tasks = plan(todo, out)
    for task in tasks.stages:
        status.sample(task.file, state="pending", attempts=0)
    # the workers before the status file: a scheduler out of reach leaves nothing behind
    pool = _pool(workers, scheduler, study.cluster, threads, len(todo)) if todo else None
    status.write()
    stopped = {name: entry.get("message", entry.get("stopped")) for name, entry
               in stopped_before.items()}
    bar = tqdm(total=len(study.cases), initial=len(skipped), unit="case", desc=study.name,
               disable=not progress, dynamic_ncols=True)
    run = _Scheduler(pool, tasks, status, bar, stopped, lambda task: (
        _task, runner, task.params, out, task.stage, threads), out)
    try:
        if pool is not None:
            run.all(len(todo))
    finally:
        bar.close()
        if pool is not None:
            pool.close(wait=not run.pending)
    complete = tuple(case.name for case in study.cases
                     if case.name not in run.failed and case.name not in run.stopped)
    return SweepResult(complete, skipped, run.failed, status.path, run.stopped)


class _Scheduler:
    """Hands a plan's tasks to a pool and records each outcome in the status file.

    The queue holds the tasks not yet handed over, depth first: a stored stage's children go
    to its front, so local workers finish cases as they go instead of preparing every sample
    first. A failed task goes back to the front until it has had :data:`ATTEMPTS`; a stage
    that fails or stops passes its outcome to every case below it. ``failed`` and ``stopped``
    map a case's name to its error or stop message."""

    def __init__(self, pool, tasks: Plan, status, bar, stopped, work, out):
        self.pool, self.plan, self.status, self.bar = pool, tasks, status, bar
        self.work, self.out = work, out
        self.queue = [(task, 1) for task in tasks.roots]
        self.pending = {}  # future -> (task, attempt)
        self.failed, self.stopped = {}, stopped
        self.spent = {}  # case name -> {stage: wall time [s]} of its own tasks done

    def all(self, n_cases):
        """Run every task of the plan (``n_cases`` cases among them)."""
        in_flight = self.pool.in_flight or len(self.plan.stages) + n_cases
        while True:
            while self.queue and len(self.pending) < in_flight:
                task, attempt = self.queue.pop(0)
                self.pending[self.pool.submit(*self.work(task))] = (task, attempt)
            if not self.pending:
                return
            for future in self.pool.wait(self.pending):
                task, attempt = self.pending.pop(future)
                self.record(task, attempt, future)
                self.status.write()
                self.show()

    def record(self, task, attempt, future):
        """One finished task into the status, and what follows it: its children queued (a
        stage, or a case's stage before its last), a second attempt (a failure), or its
        outcome given to the cases below it. A case is complete when its last stage is; the
        status gives its wall time, and each of its stages' (``stage_wall_time_s``)."""
        error = _failure(future, task, self.out)
        last = not self.plan.children.get(task)
        if task.is_case:
            spent = self.spent.setdefault(task.case.name, {})
            if error is None:
                spent[task.stage] = round(future.result(), 3)
            self.status.case(task.case, attempts=attempt, **(error or {
                "state": "complete" if last else "pending",
                "wall_time_s": round(sum(spent.values()), 3), "stage_wall_time_s": spent,
                "error": None, "traceback": None}))
        else:
            self.status.sample(task.file, attempts=attempt, **(error or {
                "state": "complete", "wall_time_s": round(future.result(), 3)}))
        if error is None and task.is_case and last:
            self.bar.update(1)
        elif error is None:
            self.queue[:0] = [(child, 1) for child in self.plan.children.get(task, [])]
        elif error["state"] == "failed" and attempt < ATTEMPTS:
            self.queue.insert(0, (task, attempt + 1))
        elif error["state"] == "stopped":
            self.end_cases(task, self.stopped, error["message"], error)
        else:
            why = (error["error"] if task.is_case
                   else f"preparation failed at step {task.stage}: {error['error']}")
            self.end_cases(task, self.failed, why, {"state": "failed", "error": why})

    def end_cases(self, task, outcomes, message, fields):
        """Every case below ``task`` ended with ``message`` (into ``outcomes``) and
        ``fields`` (into the status)."""
        cases = self.cases_below(task)
        for case in cases:
            outcomes[case.name] = message
            self.status.case(case, **fields)
        self.bar.update(len(cases))

    def cases_below(self, task):
        """The cases whose dissolution waits on ``task`` (a case's own: that case)."""
        if task.is_case:
            return [task.case]
        return [case for child in self.plan.children.get(task, [])
                for case in self.cases_below(child)]

    def show(self):
        done = sum(self.status.samples[task.file]["state"] == "complete"
                   for task in self.plan.stages)
        self.bar.set_postfix(prepared=f"{done}/{len(self.plan.stages)}",
                             stopped=len(self.stopped), failed=len(self.failed))


def run_one(params, out_dir, until):
    """The default runner: :func:`demcore.experiment.run_case` to the stage ``until`` (its
    Dataset is not sent back to the parent process: the results are on disk)."""
    run_case(params, out_dir, until=until)


def _task(runner, params, out_dir, until, threads):
    """One task in a worker, on ``threads`` engine threads; returns its wall time [s]."""
    start = time.perf_counter()
    runner(dataclasses.replace(params, threads=threads), out_dir, until)
    return time.perf_counter() - start


def _failure(future, task, out):
    """None if the task succeeded and left its file (a stored stage; a complete results file
    holding the case's stages up to the task's); for a physical stop {'state': 'stopped', 'stopped': reason, 'fields': numbers,
    'message': ...}; else {'state': 'failed', 'error': ..., 'traceback': ...}."""
    try:
        exc = future.exception()
    except Exception as caught:  # noqa: BLE001 - a cancelled or lost task is a failure too
        exc = caught
    if exc is None and not task.is_case and not (out / task.file).exists():
        exc = StateError(f"the runner returned but wrote no prepared state '{task.file}'")
    elif exc is None and task.is_case:
        status = _status_of(out / task.file)
        if finished(status) and status != "complete":
            return _stopped_file(status)
        if status != "complete":
            exc = StateError(f"the runner returned but '{task.file}' does not say "
                             "status = complete")
        elif not _complete(out, task.case, task.stage):
            exc = StateError(f"the runner returned but '{task.file}' does not hold the "
                             f"{task.stage} the case asks for")
    if exc is None:
        return None
    if isinstance(exc, PhysicalStop):
        return _stop_record(str(exc), exc.reason, exc.fields)
    return {"state": "failed", "error": f"{type(exc).__name__}: {exc}",
            "traceback": "".join(traceback.format_exception(exc))}


def _attrs_of(path) -> dict:
    """The attributes of a results file, or {} where there is no readable one."""
    try:
        with NETCDF_LOCK, xr.open_dataset(path, decode_timedelta=False) as ds:
            return dict(ds.attrs)
    except (OSError, ValueError):
        return {}


def _status_of(path):
    """The ``status`` attribute of a results file, or None where there is no readable one."""
    return _attrs_of(path).get("status")


def _complete(out, case, until=None):
    """Whether a case's results file says ``status = complete`` and holds the stages added
    to it that the case asks for, all of them or those up to the stage ``until``
    (:func:`demcore.experiment.added_done`)."""
    attrs = _attrs_of(out / f"{case.name}.nc")
    return attrs.get("status") == "complete" and added_done(case.params, attrs, until)


def _stopped_file(status):
    """The stop record of a results file whose status is ``stopped: REASON (...)``."""
    return _stop_record(status, status.split(":", 1)[1].split()[0])


def _stop_record(message, reason, fields=None):
    return {"state": "stopped", "stopped": reason, "fields": fields or {}, "message": message,
            "error": None, "traceback": None}


class _Status:
    """The state of every case and sample of a sweep, in ``sweep_status.json``, with the
    code that made them (:func:`demcore.engine.jit.source_digest`, and the git commit where known):
    a folder begun by other code is refused, so one study never mixes two versions."""

    def __init__(self, path, study):
        self.path, self.study = path, study.name
        self.cases, self.samples = {}, {}
        self.code = code_identity()
        try:  # a previous run's records are kept (other variants' too) and updated
            old = json.loads(path.read_text())
            self.previous, self.previous_samples = old.get("cases", {}), old.get("samples", {})
        except (OSError, ValueError, AttributeError):
            old, self.previous, self.previous_samples = {}, {}, {}
        made_by = old.get("code", {}).get("source") if isinstance(old, dict) else None
        if made_by is not None and made_by != self.code["source"]:
            raise StateError(
                f"'{path.parent}' holds a sweep made by other debond code (source "
                f"{made_by}, commit {old['code'].get('commit')}); this is source "
                f"{self.code['source']} (commit {self.code['commit']}). Resuming would mix "
                "two versions in one study: use another --out, or go back to that commit")

    def case(self, case, **fields):
        entry = self.cases.setdefault(case.name, {
            **self.previous.get(case.name, {}), "variant": case.variant, "sample": case.sample,
            **{axis: getattr(case.params, axis) for axis in AXES}})
        entry.update(fields)

    def sample(self, sample, **fields):
        self.samples.setdefault(sample, {}).update(fields)

    def write(self):
        now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        text = json.dumps({"study": self.study, "updated": now, "code": self.code,
                           "cases": {**self.previous, **self.cases},
                           "samples": {**self.previous_samples, **self.samples}}, indent=1)
        atomic_write(self.path, lambda tmp: tmp.write_text(text))


def _pool(workers, scheduler, cluster, threads, n_tasks):
    if scheduler or cluster:
        return _DaskPool(scheduler, cluster, workers)
    if workers is None:
        workers = max(1, _cpus() // threads)
    return _InlinePool() if workers == 0 else _ProcessPool(min(workers, n_tasks))


class _InlinePool:
    """Runs the tasks in this process, one at a time, as they are waited for (workers = 0)."""

    in_flight = 1  # tasks handed over at a time: one, so the queue's depth-first order holds

    def __init__(self):
        self.queue = {}

    def submit(self, fn, *args):
        future = concurrent.futures.Future()
        self.queue[future] = (fn, args)
        return future

    def wait(self, futures):
        future = next(f for f in futures if f in self.queue)
        fn, args = self.queue.pop(future)
        try:
            future.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - recorded like a worker's failure
            future.set_exception(exc)
        return {future}

    def close(self, wait):
        self.queue.clear()


class _ProcessPool:
    """Local worker processes (spawned: numba's threading layers are not fork-safe). Each
    worker reports its pid when it starts, so an interrupted sweep can stop the cases it is
    running: the executor stops only idle workers."""

    def __init__(self, workers):
        self.workers = workers
        self.in_flight = 2 * workers  # a worker finds its next task waiting
        self.context = multiprocessing.get_context("spawn")
        self.pool = self._start()

    def _start(self):
        self.pids = self.context.SimpleQueue()
        return concurrent.futures.ProcessPoolExecutor(
            self.workers, mp_context=self.context, initializer=_report_pid,
            initargs=(self.pids,))

    def submit(self, fn, *args):
        try:
            return self.pool.submit(fn, *args)
        except BrokenProcessPool:  # a worker died (killed, out of memory): start anew
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._start()
            return self.pool.submit(fn, *args)

    def wait(self, futures):
        return concurrent.futures.wait(list(futures),
                                       return_when=concurrent.futures.FIRST_COMPLETED).done

    def close(self, wait):
        if not wait:  # interrupted: stop the running cases too (they resume from checkpoints)
            workers = set()
            while not self.pids.empty():
                workers.add(self.pids.get())
            for process in multiprocessing.active_children():  # a pid of a live child only
                if process.pid in workers:
                    process.terminate()
        self.pool.shutdown(wait=wait, cancel_futures=True)


def _report_pid(pids):
    """A worker's initializer: its pid to the parent (:meth:`_ProcessPool.close`)."""
    pids.put(os.getpid())


class _DaskPool:
    """Tasks on dask.distributed: a scheduler's address, or a cluster of ``[cluster]``."""

    in_flight = None  # the scheduler spreads every task: hand it all of them

    def __init__(self, scheduler, cluster, workers):
        distributed = _require("distributed", "dask[distributed]",
                               "--scheduler" if scheduler else "[cluster]")
        self.wait_fn = distributed.wait
        self.cluster = None if scheduler else _start_cluster(distributed, cluster, workers)
        try:
            self.client = distributed.Client(scheduler or self.cluster,
                                             timeout=SCHEDULER_TIMEOUT)
        except OSError as exc:  # distributed's connection timeout is an OSError
            if self.cluster is not None:
                self.cluster.close()
            raise StateError(f"cannot reach the dask scheduler at '{scheduler or self.cluster}' "
                             f"within {SCHEDULER_TIMEOUT:g} s ({exc}): start it ('dask "
                             "scheduler' on that host) or check the address, or leave out "
                             "--scheduler to run on local processes") from None

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)

    def wait(self, futures):
        return self.wait_fn(list(futures), return_when="FIRST_COMPLETED").done

    def close(self, wait):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _start_cluster(distributed, spec, workers):
    options = dict(spec.get("options", {}))
    if spec.get("kind", "local") == "local":
        options.setdefault("n_workers", workers or _cpus())
        options.setdefault("threads_per_worker", 1)
        return distributed.LocalCluster(**options)
    jobqueue = _require("dask_jobqueue", "dask-jobqueue", "[cluster] kind")
    cluster = getattr(jobqueue, JOBQUEUE[spec["kind"]])(**options)
    cluster.scale(jobs=spec.get("jobs", 1))
    return cluster


def _cpus():
    """CPUs this process may use (all of them where the OS cannot say)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _require(module, package, option):
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ParameterError(f"{option} needs {module}, which is not installed: "
                             f"pip install '{package}' (or 'debond[cluster]')") from None


