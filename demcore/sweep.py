"""Sweeps: every case of a :class:`demcore.study.Study` on local processes or a Dask cluster.

:func:`run_sweep` runs the cases: first the preparation (steps a-h) of each distinct prepared
sample (:func:`demcore.experiment.sample_name`; cases that differ only after step h share
one), then the dissolution of each case as soon as its sample exists. A case whose results
file says ``status = complete`` is skipped; a failed task is retried once, then recorded with
its error while the rest go on. ``DIR/sweep_status.json`` (rewritten atomically after every
task) holds the state of every case and sample; a failed case is tried again by the next run.
Local worker processes by default; dask.distributed (imported only then) with a scheduler's
address or the study's ``[cluster]``.
"""
import concurrent.futures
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

import xarray as xr
from tqdm import tqdm

from . import io
from .errors import ParameterError, StateError
from .experiment import run_case
from .study import AXES, JOBQUEUE, count, load_study, parse_settings

STATUS_FILE = "sweep_status.json"
ATTEMPTS = 2  # a failed task is retried once


class SweepResult(NamedTuple):
    """What a sweep did: names of the ``complete`` cases (run now or before), of those
    ``skipped`` (complete before), the ``failed`` ones (name -> error) and the status file."""

    complete: tuple
    skipped: tuple
    failed: dict
    status_path: Path


def run_sweep(study, out_dir, *, workers=None, scheduler=None, threads=None, runner=None,
              progress=True):
    """Run every case of a study into ``out_dir``; resumable, failures recorded.

    Parameters
    ----------
    study : Study
        The cases (:func:`load_study`).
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
        ``runner(params, out_dir, prepare_only)`` runs one task (default :func:`run_one`);
        it must be picklable for worker processes.
    progress : bool
        Draw a progress bar (tqdm) over the cases.

    Returns
    -------
    SweepResult
    """
    out = io.check_writable(out_dir)
    threads = study.threads if threads is None else count("threads", threads, least=1)
    workers = None if workers is None else count("workers", workers, least=0)
    runner = runner or run_one
    status = _Status(out / STATUS_FILE, study)
    skipped = tuple(case.name for case in study.cases if _complete(out / f"{case.name}.nc"))
    todo = [case for case in study.cases if case.name not in skipped]
    for case in study.cases:
        if case.name in skipped:
            status.case(case, state="complete")
        else:
            status.case(case, state="pending", attempts=0, error=None, traceback=None)
    groups = {}
    for case in todo:
        groups.setdefault(case.sample, []).append(case)
    unprepared = [s for s in groups if not (out / f"{s}.sample.npz").exists()]
    for sample in unprepared:
        status.sample(sample, state="pending", attempts=0)
    status.write()
    failed = {}
    bar = tqdm(total=len(study.cases), initial=len(skipped), unit="case", desc=study.name,
               disable=not progress, dynamic_ncols=True)
    pool = _pool(workers, scheduler, study.cluster, threads, len(todo)) if todo else None
    pending = {}
    # tasks not yet handed to the pool; a prepared sample's cases go to its front, so local
    # workers finish cases as they go instead of preparing every sample first
    queue = [task for sample, cases in groups.items()
             for task in ([("sample", sample, 1)] if sample in unprepared else
                          [("case", case, 1) for case in cases])]
    in_flight = 2 * pool.workers if pool is not None and pool.workers else len(queue)

    def submit(kind, key, attempt):
        params = groups[key][0].params if kind == "sample" else key.params
        future = pool.submit(_task, runner, params, out, kind == "sample", threads)
        pending[future] = (kind, key, attempt)

    def top_up():
        while queue and len(pending) < in_flight:
            submit(*queue.pop(0))

    def show():
        done = sum(status.samples[s]["state"] == "complete" for s in unprepared)
        bar.set_postfix(prepared=f"{done}/{len(unprepared)}", failed=len(failed))

    def finish(cases, error):
        for case in cases:
            if error:
                failed[case.name] = error["error"]
                status.case(case, state="failed", error=error["error"])
        bar.update(len(cases))

    try:
        top_up()
        while pending:
            for future in pool.wait(pending):
                kind, key, attempt = pending.pop(future)
                error = _failure(future, kind, key, out)
                record = status.sample if kind == "sample" else status.case
                record(key, attempts=attempt, **(error or {
                    "state": "complete", "wall_time_s": round(future.result(), 3),
                    "error": None, "traceback": None}))
                if error and attempt < ATTEMPTS:
                    queue.insert(0, (kind, key, attempt + 1))
                elif kind == "sample" and not error:
                    queue[:0] = [("case", case, 1) for case in groups[key]]
                elif kind == "sample":
                    finish(groups[key], {"error": f"preparation failed: {error['error']}"})
                else:
                    finish([key], error)
                status.write()
                show()
            top_up()
    finally:
        bar.close()
        if pool is not None:
            pool.close(wait=not pending)
    complete = tuple(case.name for case in study.cases if case.name not in failed)
    return SweepResult(complete, skipped, failed, status.path)


def run_one(params, out_dir, prepare_only):
    """The default runner: :func:`demcore.experiment.run_case` (its Dataset is not sent
    back to the parent process: the results are on disk)."""
    run_case(params, out_dir, prepare_only=prepare_only)


def main(args):
    """``debond sweep`` (the CLI's parsed ``args``): run a study and summarise it."""
    study = load_study(args.study, parse_settings(args.set))
    if args.variants:
        study = study.only([v.strip() for v in args.variants.split(",")])
    out = args.out or os.path.join("results", study.name)
    print(f"debond sweep: study '{study.name}', {len(study.cases)} cases into {out}")
    result = run_sweep(study, out, workers=args.workers, scheduler=args.scheduler,
                       threads=args.threads, progress=not args.quiet)
    print(f"{len(result.complete)} complete ({len(result.skipped)} were already), "
          f"{len(result.failed)} failed; status: {result.status_path}")
    if result.failed:
        lines = "\n".join(f"  {name}: {error}" for name, error in result.failed.items())
        raise StateError(f"{len(result.failed)} of {len(study.cases)} cases failed (see "
                         f"{result.status_path}):\n{lines}")


def _task(runner, params, out_dir, prepare_only, threads):
    """One task in a worker: numba limited to ``threads``; returns its wall time [s]."""
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    start = time.perf_counter()
    runner(params, out_dir, prepare_only)
    return time.perf_counter() - start


def _failure(future, kind, key, out):
    """None if the task succeeded and left its file (a complete results file, a prepared
    sample), else {'state': 'failed', 'error': ..., 'traceback': ...}."""
    try:
        exc = future.exception()
    except Exception as caught:  # noqa: BLE001 - a cancelled or lost task is a failure too
        exc = caught
    if exc is None and kind == "case" and not _complete(out / f"{key.name}.nc"):
        exc = StateError(f"the runner returned but '{key.name}.nc' does not say "
                         "status = complete")
    if exc is None and kind == "sample" and not (out / f"{key}.sample.npz").exists():
        exc = StateError(f"the runner returned but wrote no prepared sample '{key}.sample.npz'")
    if exc is None:
        return None
    return {"state": "failed", "error": f"{type(exc).__name__}: {exc}",
            "traceback": "".join(traceback.format_exception(exc))}


def _complete(path):
    """Whether a results file exists and says ``status = complete``."""
    try:
        with xr.open_dataset(path, decode_timedelta=False) as ds:
            return ds.attrs.get("status") == "complete"
    except (OSError, ValueError):
        return False


class _Status:
    """The state of every case and sample of a sweep, in ``sweep_status.json``."""

    def __init__(self, path, study):
        self.path, self.study = path, study.name
        self.cases, self.samples = {}, {}
        try:  # a previous run's records are kept (other variants' too) and updated
            old = json.loads(path.read_text())
            self.previous, self.previous_samples = old.get("cases", {}), old.get("samples", {})
        except (OSError, ValueError, AttributeError):
            self.previous, self.previous_samples = {}, {}

    def case(self, case, **fields):
        entry = self.cases.setdefault(case.name, {
            **self.previous.get(case.name, {}), "variant": case.variant, "sample": case.sample,
            **{axis: getattr(case.params, axis) for axis in AXES}})
        entry.update(fields)

    def sample(self, sample, **fields):
        self.samples.setdefault(sample, {}).update(fields)

    def write(self):
        now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        text = json.dumps({"study": self.study, "updated": now,
                           "cases": {**self.previous, **self.cases},
                           "samples": {**self.previous_samples, **self.samples}}, indent=1)
        io._atomic_write(self.path, lambda tmp: tmp.write_text(text))


def _pool(workers, scheduler, cluster, threads, n_tasks):
    if scheduler or cluster:
        return _DaskPool(scheduler, cluster, workers)
    if workers is None:
        workers = max(1, _cpus() // threads)
    return _InlinePool() if workers == 0 else _ProcessPool(min(workers, n_tasks))


class _InlinePool:
    """Runs the tasks in this process, one at a time, as they are waited for (workers = 0)."""

    workers = 1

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
    """Local worker processes (spawned: numba's threading layers are not fork-safe)."""

    def __init__(self, workers):
        self.workers = workers
        self.pool = self._start()

    def _start(self):
        return concurrent.futures.ProcessPoolExecutor(
            self.workers, mp_context=multiprocessing.get_context("spawn"))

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
            processes = getattr(self.pool, "_processes", None) or {}
            for process in list(processes.values()):
                process.terminate()
        self.pool.shutdown(wait=wait, cancel_futures=True)


class _DaskPool:
    """Tasks on dask.distributed: a scheduler's address, or a cluster of ``[cluster]``."""

    workers = None  # the scheduler spreads every task: hand it all of them

    def __init__(self, scheduler, cluster, workers):
        distributed = _require("distributed", "dask[distributed]",
                               "--scheduler" if scheduler else "[cluster]")
        self.wait_fn = distributed.wait
        self.cluster = None if scheduler else _start_cluster(distributed, cluster, workers)
        self.client = distributed.Client(scheduler or self.cluster)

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


