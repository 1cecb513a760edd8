"""The case as a pipeline (demcore.protocol.stages), its typed events
(demcore.protocol.events) and the engine's threads as a case asks for them.

What is checked: each stage's file is named by its declared key (the digest computed here
from the parameters the stage's steps declare, independently of Stage.key); a stage's key
holds the key of every stage before it, so a case never shares a later stage with a case it
does not share an earlier one with; a setting of the run (threads) names no file; the events
of a dissolution come in the order they happen; a second process that needs a stage another
is storing waits for it; and the thread count reaches the engine.
"""
import dataclasses
import hashlib
import json
import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from demcore.errors import ParameterError, StateError
from demcore.experiment import run_case
from demcore.protocol.events import (Check, Ended, PhaseBegan, Snapshot, Started, emit,
                                     listening)
from demcore.protocol.params import CaseParams, make_case
from demcore.protocol.prepare import initial_sample
from demcore.protocol.stages import (ADDED, DISSOLUTION, PREPARATION, PROBES, STAGES, THEORY,
                                     asked, case_name, sample_file, upto)
from demcore.results.files import WAIT_POLL, Lock

ROOT = Path(__file__).resolve().parents[1]
YADE_SAMPLE = ROOT / "validation" / "data" / "yade_after_h_60.npz"


def sha8(values):
    return hashlib.sha1(json.dumps(values, sort_keys=True, default=str).encode()).hexdigest()[:8]


def test_a_case_file_is_named_by_every_parameter_but_the_run_settings():
    """NAME = readable fields, then the SHA-1 of every parameter (as netCDF attributes)
    that acts on the dissolution: threads, the theory's and the probes' parameters
    excluded, so a case run on 2 threads, with its theory, or probed, is the same case, and
    its results file the same file."""
    params = make_case("13MB", 1e6, 0.7, grains=200, preset="fast")
    acts = {f.name: f.metadata["acts"] for f in dataclasses.fields(CaseParams)}
    attrs = {name: value for name, value in params.to_attrs().items()
             if acts[name] not in ("run", "theory", "probe")}
    assert case_name(params) == f"13MB_P1e+06_k0.7_global_N200_s0_fast_{sha8(attrs)}"
    two = dataclasses.replace(params, threads=2)
    probed = dataclasses.replace(params, probe_xi=(0.0, 1.0))
    predicted = dataclasses.replace(params, theory="on")
    for stage in STAGES:
        assert (stage.file(two) == stage.file(params) == stage.file(probed)
                == stage.file(predicted)), stage.name


def test_each_stage_is_keyed_by_the_steps_it_declares_and_holds_the_keys_before_it():
    params = make_case("2T", 1e5, 0.2, grains=100, preset="fast")
    acts = {f.name: f.metadata["acts"] for f in dataclasses.fields(CaseParams)}
    chain = STAGES[:STAGES.index(DISSOLUTION) + 1]
    for before, stage in zip(chain, chain[1:]):
        assert set(before.key(params)) - set(before.derived) <= set(stage.key(params))
    for stage in ADDED:  # the theory and the probes each add to the dissolution, apart
        assert set(DISSOLUTION.key(params)) <= set(stage.key(params))
    for stage in STAGES:
        declared = {name for name, step in acts.items() if step in stage.acts}
        assert set(stage.key(params)) == declared | set(stage.derived), stage.name
    # the skeleton (a-e) does not depend on k0_init nor on the cementation beyond E_cem: the
    # cementations of equal modulus share it, a k0_init apart shares a-g
    other_k0 = dataclasses.replace(params, k0_init=0.7)
    assert [s.file(params) == s.file(other_k0) for s in STAGES] == [True, True, False, False,
                                                                    False, False]
    assert sample_file(params, "e").endswith(".after_e.npz")
    assert [s.name for s in upto("g")] == ["e", "g"]
    assert [s.name for s in PREPARATION] == ["e", "g", "h"] and not DISSOLUTION.stored
    # the probes are asked for by probe_xi, add to the results file, and are keyed by it
    assert [s.name for s in asked(params)] == ["e", "g", "h", "dissolution"]
    probed = dataclasses.replace(params, probe_xi=(0.0,))
    assert asked(probed)[-1] is PROBES and PROBES.file(probed) == DISSOLUTION.file(probed)
    assert PROBES.key(probed) != PROBES.key(dataclasses.replace(probed, probe_xi=(1.0,)))
    # so is the theory, by theory = 'on', before the probes
    both = dataclasses.replace(probed, theory="on")
    assert [s.name for s in asked(both)][-2:] == ["theory", "probes"]
    assert THEORY.file(both) == DISSOLUTION.file(both)


def test_a_dissolution_tells_its_events_in_order(tmp_path):
    """The 60-grain YADE sample dissolved through run_case with a sink: it starts from the
    given state, each increment is a phase with its checks and a snapshot numbered 1, 2,
    ..., and the run ends complete; a sink set around it is back afterwards."""
    params = CaseParams.from_attrs(json.loads(str(np.load(YADE_SAMPLE)["meta"]))["params"])
    seen, outer = [], []
    with listening(outer.append):
        ds = run_case(params, tmp_path, from_yade=YADE_SAMPLE, on_event=seen.append)
        emit(Ended("x", "y"))
    assert outer == [Ended("x", "y")]
    assert isinstance(seen[0], Started) and seen[0].kind == "yade"
    snapshots = [e for e in seen if isinstance(e, Snapshot)]
    assert [e.increments for e in snapshots] == list(range(1, ds.sizes["step"]))
    began = [e.phase for e in seen if isinstance(e, PhaseBegan)]
    assert began == [f"dissolution {k}" for k in range(1, ds.sizes["step"])]
    first = seen.index(snapshots[0])
    checks = [e for e in seen[:first] if isinstance(e, Check)]
    assert checks and [c.check for c in checks] == list(range(1, len(checks) + 1))
    assert seen[-1] == Ended("complete", str(tmp_path / f"{case_name(params)}.nc"))
    again = []
    run_case(params, tmp_path, from_yade=YADE_SAMPLE, on_event=again.append)
    assert again == [Ended("complete", seen[-1].path, before=True)]


def test_a_stage_held_by_a_live_process_is_waited_for(tmp_path):
    """A lock with ``wait`` held by a live process of this host (here: this one, in the
    lock file as another run would leave it) is waited for until it is released, the
    waiter told once; without ``wait`` it is refused."""
    path = tmp_path / "stage.lock"
    owner = Lock(path, "the stage").owner
    path.write_text(json.dumps(owner))
    with pytest.raises(StateError, match="is being written by process"):
        with Lock(path, "the stage"):
            pass
    told = []
    release = threading.Timer(2.5 * WAIT_POLL, path.unlink)
    release.start()
    t0 = time.monotonic()
    with Lock(path, "the stage", wait=told.append):
        waited = time.monotonic() - t0
        assert json.loads(path.read_text())["pid"] == os.getpid()
    release.join()
    assert told == [owner] and waited >= 2.5 * WAIT_POLL - 0.1
    assert not path.exists()


def test_the_engine_runs_the_threads_a_case_asks_for():
    """threads = 2 at 100 grains, under the engine's own default of one below 2000 grains:
    the simulation steps on two (the CLI says they do not pay); a count numba cannot run is
    refused, naming it."""
    import numba

    from debond.cli import threads_note

    params = make_case("13MB", 1e6, 0.7, grains=100, preset="fast", threads=2)
    oedo = initial_sample(params, np.random.default_rng(0))
    assert oedo.sim.threads == 2
    assert "2 threads for 100 grains" in threads_note(params)
    assert threads_note(dataclasses.replace(params, threads=1)) is None
    too_many = dataclasses.replace(params, threads=numba.config.NUMBA_NUM_THREADS + 1)
    with pytest.raises(ParameterError, match="threads = .* must be between 1 and"):
        initial_sample(too_many, np.random.default_rng(0))


def test_an_increment_that_dissolves_no_bond_before_the_cap_is_refused(tmp_path):
    params = make_case("13MB", 1e6, 0.7, grains=60, preset="fast", dA_early=1e-300,
                       dA_late=1e-300)
    with pytest.raises(ParameterError, match=r"dA_early = 1e-300 .*dissolves the smallest "
                                             r"bond .*more than max_snapshots = 10000"):
        run_case(params, tmp_path)
    assert not list(tmp_path.iterdir())


def test_two_runs_that_share_stages_both_complete(tmp_path):
    """Two ``debond run`` started together into one folder, k0_init 0.7 and 0.5 of one
    cementation and pressure (they share the stored stages e and g): the second waits for
    the first's stages and reads them, and both cases end complete."""
    import subprocess
    import sys

    import xarray as xr

    base = ["--cementation", "13MB", "--pressure", "1e6", "--grains", "60", "--preset",
            "fast", "--quiet", "--out", str(tmp_path)]
    runs = [subprocess.Popen([sys.executable, "-m", "debond", "run", "--k0", k0, *base],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for k0 in ("0.7", "0.5")]
    outcomes = [run.communicate(timeout=600) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], [err for _, err in outcomes]
    files = sorted(tmp_path.glob("*.nc"))
    assert len(files) == 2
    assert all(xr.load_dataset(f).attrs["status"] == "complete" for f in files)
    assert len(list(tmp_path.glob("*.after_e.npz"))) == 1  # stored once, read by both


def test_a_stage_held_too_long_is_refused_as_stuck(tmp_path):
    """The wait has a limit: a lock still held after ``wait_limit`` s of waiting is
    refused, naming the holder and what to do."""
    path = tmp_path / "stage.lock"
    owner = Lock(path, "the stage").owner
    path.write_text(json.dumps(owner))
    t0 = time.monotonic()
    with pytest.raises(StateError, match=r"for more than 1.5 s of waiting .*may be stuck"):
        with Lock(path, "the stage", wait=lambda held: None, wait_limit=1.5):
            pass
    assert 1.5 <= time.monotonic() - t0 < 1.5 + 3 * WAIT_POLL
    assert path.exists()  # the holder's lock is left as it is
