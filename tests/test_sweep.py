"""Tests of demcore.study.grid and demcore.study.sweep with synthetic runners (no DEM is run).

The runners are module functions (worker processes import them by name). They log every call
to ``calls.log`` in the output folder, so calls are counted across processes, and write a
fake prepared sample or a synthetic complete results file (tests/test_store.py).
"""
import importlib.util
import json
from pathlib import Path

import pytest

from debond import cli
from demcore.study import sweep as sweep_module
from demcore.errors import ParameterError, PhysicalStop, StateError
from demcore.protocol.stages import DISSOLUTION, PREPARATION, case_name, sample_file
from demcore.study.grid import BASE, load_study, parse_settings, study_from_dict
from demcore.study.sweep import STATUS_FILE, run_sweep
from synthetic import write_case

STUDIES = Path(__file__).resolve().parents[1] / "studies"
GRID = {"cementation": ["2T", "13MB"], "pressure": [1e6], "k0_init": [0.2, 0.7]}
FAIL_SEED, FAIL_PREP_SEED = 7, 8
PREPARED = [stage.name for stage in PREPARATION]


def preparation(until):
    """The preparation stage a runner is asked for, None for a case's dissolution."""
    return None if until == DISSOLUTION.name else until


def fake_runner(params, out_dir, until):
    """Log the call; write the sample (preparation) or a complete results file (case).
    Cases of seed FAIL_SEED and preparations of seed FAIL_PREP_SEED always fail."""
    out, prepare_only = Path(out_dir), preparation(until)
    with open(out / "calls.log", "a") as log:
        log.write(f"{prepare_only or 'case'} "
                  f"{sample_file(params, prepare_only) if prepare_only else case_name(params)}\n")
    if prepare_only:
        before = PREPARED[PREPARED.index(prepare_only) - 1] if prepare_only != "e" else None
        if before and not (out / sample_file(params, before)).exists():
            raise RuntimeError(f"stage {prepare_only} started before stage {before}")
        if params.seed == FAIL_PREP_SEED:
            raise RuntimeError("synthetic preparation failure")
        (out / sample_file(params, prepare_only)).write_bytes(b"sample")
        return
    if not (out / sample_file(params)).exists():
        raise RuntimeError("case started before its sample was prepared")
    if params.seed == FAIL_SEED:
        raise RuntimeError("synthetic failure")
    write_case(out, params, steps=3)


def interrupting_runner(params, out_dir, until):
    """fake_runner, but the third dissolution is interrupted (as by Ctrl-C) before it ends."""
    if not preparation(until) and len(calls(out_dir, "case")) == 2:
        with open(Path(out_dir) / "calls.log", "a") as log:
            log.write(f"case {case_name(params)}\n")
        raise KeyboardInterrupt
    fake_runner(params, out_dir, until)


def calls(out_dir, kind):
    log = Path(out_dir) / "calls.log"
    lines = log.read_text().splitlines() if log.exists() else []
    return [line.split()[1] for line in lines if line.split()[0] == kind]


def small_study(**extra):
    return study_from_dict({"grid": dict(GRID, **extra), "common": {"grains": 150}})


def test_study_files_parse():
    quick = load_study(STUDIES / "quick.toml")
    assert quick.name == "quick" and len(quick.cases) == 8 and quick.threads == 1
    p = quick.cases[0].params
    assert (p.grains, p.damping, p.dA_early, p.dA_late, p.min_checks, p.servo_kp) == (
        200, 0.2, 0.1, 0.2, 1, 1e-8)
    assert {c.params.model for c in quick.cases} == {"global", "constant"}
    paper = load_study(STUDIES / "paper.toml")
    variants = {}
    for case in paper.cases:
        variants.setdefault(case.variant, []).append(case.params)
    assert len(variants[BASE]) == 45 and all(p.grains == 3000 for p in variants[BASE])
    assert sorted({p.p_c_override for p in variants["p_c"]}) == [0.5, 0.75, 1.0]
    assert {p.model for p in variants["local"]} == {"local"}
    assert {p.pressure for p in variants["local"]} == {1e5}
    assert {p.young_override for p in variants["E1000"]} == {1e9}
    assert {p.k0_init for p in variants["fabric"]} == {0.4}
    size = load_study(STUDIES / "size.toml")
    assert len(size.cases) == 100 and {c.params.grains for c in size.cases} == {
        200, 500, 1000, 2000, 3000}
    smaller = load_study(STUDIES / "paper.toml", parse_settings(["grains=300"]))
    assert {c.params.grains for c in smaller.cases} == {300}
    part = paper.only(["p_c", BASE])
    assert [c.variant for c in part.cases] == ["p_c"] * 9 + [BASE] * 45
    with pytest.raises(ParameterError, match=r"variants \['pc'\] are not in study 'paper'"):
        paper.only(["pc"])
    fast = load_study(STUDIES / "paper.toml", parse_settings(["grains=300", "preset=fast"]))
    assert {(c.params.preset, c.params.servo_kp) for c in fast.cases} == {("fast", 1e-8)}


def test_a_list_valued_parameter_is_one_value_not_a_sweep():
    """probe_xi = [0, 0.5, 1] in [common] gives every case those three probes (a list
    sweeps a scalar parameter); a list of lists is refused, naming it: the probes name no
    file, so two sets of them would be one case twice."""
    one = study_from_dict({"grid": GRID, "common": {"grains": 150, "probe_xi": [0, 0.5, 1]}})
    assert len(one.cases) == 4 and {c.params.probe_xi for c in one.cases} == {(0.0, 0.5, 1.0)}
    with pytest.raises(ParameterError, match="probe_xi"):
        study_from_dict({"grid": GRID, "common": {"grains": 150,
                                                  "probe_xi": [[0.0], [0.0, 1.0]]}})
    strength = load_study(STUDIES / "strength.toml")
    assert len(strength.cases) == 80  # 20 a seed in the cell (3 seeds), 20 between walls
    assert {c.params.probe_xi for c in strength.cases} == {(0.0, 0.5, 1.0)}


def test_bad_studies_are_refused_naming_the_key(tmp_path):
    bad = [({"grid": dict(GRID, colour=["red"])}, "colour"),
           ({"grid": {"cementation": ["2T"], "pressure": [1e6]}}, "k0_init"),
           ({"grid": dict(GRID, k0_init=[5.0])}, "k0_init"),
           ({"grid": GRID, "common": {"grians": 100}}, "grians"),
           ({"grid": GRID, "common": {"pressure": 1e5}}, "pressure"),
           ({"grid": GRID, "variants": [{"name": BASE}]}, "name"),
           ({"grid": GRID, "cluster": {"kind": "kubernetes"}}, "kind"),
           ({"grid": GRID, "variants": {"name": "x"}}, "variants"),
           ({"grid": GRID, "extra": {}}, "extra")]
    for spec, word in bad:
        with pytest.raises(ParameterError, match=word):
            study_from_dict(spec)
    path = tmp_path / "broken.toml"
    path.write_text("[grid\n")
    with pytest.raises(ParameterError, match="broken.toml"):
        load_study(path)
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        parse_settings(["grains"])
    assert parse_settings(["grains=300", "shear_form=total", "p_c_override=[0.5, 1.0]"]) == {
        "grains": 300, "shear_form": "total", "p_c_override": [0.5, 1.0]}


def test_cases_differing_after_h_share_one_preparation(tmp_path):
    study = study_from_dict({"grid": dict(GRID, cementation=["2T"]), "common": {"grains": 150},
                             "variants": [{"name": "fast", "set": {"dA_early": [0.1, 0.2]}}]})
    assert len(study.cases) == 6
    result = run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)
    assert len(result.complete) == 6 and not result.failed
    assert sorted(calls(tmp_path, "h")) == sorted({f"{c.sample}.sample.npz" for c in study.cases})
    assert len(calls(tmp_path, "h")) == 2
    assert len(calls(tmp_path, "g")) == len(calls(tmp_path, "e")) == 1  # k0_init acts at h
    assert sorted(calls(tmp_path, "case")) == sorted(c.name for c in study.cases)


def test_preparation_prefixes_are_shared_as_a_tree(tmp_path):
    """a-e depend on E_cem and P_cementation only: 2T with Em = 1000 MPa shares 13MB's
    skeleton; f-g on the cementation and model; h on k0_init."""
    study = study_from_dict({"grid": dict(GRID, model=["global", "constant"]),
                             "common": {"grains": 150},
                             "variants": [{"name": "E1000", "grid": {"cementation": ["2T"]},
                                           "set": {"young_override": 1e9}}]})
    assert len(study.cases) == 12
    result = run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)
    assert len(result.complete) == 12 and not result.failed
    assert len(calls(tmp_path, "e")) == 2            # E_cem 300 and 1000 MPa
    assert len(calls(tmp_path, "g")) == 6            # (2T, 13MB, 2T at 1 GPa) x 2 models
    assert len(calls(tmp_path, "h")) == 12
    order = [line.split()[0] for line in (tmp_path / "calls.log").read_text().splitlines()]
    assert order.index("case") < order.index("e", 1)  # depth first: a case before the next skeleton


def test_interrupted_sweep_resumes_without_redoing_finished_cases(tmp_path):
    study = small_study()
    with pytest.raises(KeyboardInterrupt):
        run_sweep(study, tmp_path, workers=0, runner=interrupting_runner, progress=False)
    first = calls(tmp_path, "case")
    finished, interrupted = first[:2], first[2]
    status = json.loads((tmp_path / STATUS_FILE).read_text())
    assert {name: entry["state"] for name, entry in status["cases"].items()
            if name in finished} == dict.fromkeys(finished, "complete")
    assert status["cases"][interrupted]["state"] == "pending"
    result = run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)
    second = calls(tmp_path, "case")[len(first):]
    assert sorted(second) == sorted(set(c.name for c in study.cases) - set(finished))
    assert interrupted in second and not set(finished) & set(second)
    assert sorted(result.skipped) == sorted(finished) and len(result.complete) == 4
    assert [len(calls(tmp_path, s)) for s in PREPARED] == [2, 2, 4]  # nothing prepared twice
    status = json.loads((tmp_path / STATUS_FILE).read_text())
    assert all(status["cases"][name]["wall_time_s"] >= 0 for name in finished)  # kept
    again = run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)
    assert len(again.skipped) == 4 and len(calls(tmp_path, "case")) == len(first) + 2


def test_part_of_a_study_keeps_the_other_parts_records(tmp_path):
    """A second sweep into the same folder with other cases (e.g. --variants) adds its
    records to sweep_status.json; the first run's failure stays recorded."""
    run_sweep(small_study(seed=[FAIL_SEED]), tmp_path, workers=0, runner=fake_runner,
              progress=False)
    run_sweep(small_study(seed=[0]), tmp_path, workers=0, runner=fake_runner, progress=False)
    states = [e["state"] for e in json.loads((tmp_path / STATUS_FILE).read_text())["cases"]
              .values()]
    assert sorted(states) == ["complete"] * 4 + ["failed"] * 4


def test_failing_case_is_retried_once_then_recorded_while_the_rest_complete(tmp_path):
    study = small_study(seed=[0, FAIL_SEED])
    result = run_sweep(study, tmp_path, workers=2, runner=fake_runner, progress=False)
    bad = {c.name for c in study.cases if c.params.seed == FAIL_SEED}
    assert set(result.failed) == bad and len(result.complete) == 4
    assert all("synthetic failure" in error for error in result.failed.values())
    case_calls = calls(tmp_path, "case")
    assert all(case_calls.count(name) == 2 for name in bad)
    assert all(case_calls.count(c.name) == 1 for c in study.cases if c.name not in bad)
    status = json.loads((tmp_path / STATUS_FILE).read_text())
    for name in bad:
        entry = status["cases"][name]
        assert entry["state"] == "failed" and entry["attempts"] == 2
        assert "RuntimeError: synthetic failure" in entry["error"]
        assert "Traceback" in entry["traceback"]
    assert sum(e["state"] == "complete" for e in status["cases"].values()) == 4


def test_failed_preparation_fails_only_its_cases(tmp_path):
    study = small_study(seed=[0, FAIL_PREP_SEED])
    result = run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)
    bad = {c.name for c in study.cases if c.params.seed == FAIL_PREP_SEED}
    assert set(result.failed) == bad and len(result.complete) == 4
    assert all(e.startswith("preparation failed at step e: RuntimeError")
               for e in result.failed.values())
    assert not set(calls(tmp_path, "case")) & bad
    assert len(calls(tmp_path, "e")) == 2 + 2 * 2  # each bad skeleton tried twice
    assert len(calls(tmp_path, "h")) == 4
    status = json.loads((tmp_path / STATUS_FILE).read_text())
    assert sum(s["state"] == "failed" for s in status["samples"].values()) == 2


def test_runner_that_leaves_no_complete_file_is_a_failure(tmp_path):
    result = run_sweep(small_study(), tmp_path, workers=0, runner=lambda *args: None,
                       progress=False)
    assert len(result.failed) == 4
    assert all("wrote no prepared state" in error for error in result.failed.values())


def test_cli_sweep(tmp_path, monkeypatch, capsys):
    study = tmp_path / "tiny.toml"
    study.write_text('[grid]\ncementation = ["2T"]\npressure = [1e6]\nk0_init = [0.2, 0.7]\n'
                     f'seed = [0, {FAIL_SEED}]\n[common]\ngrains = 150\n')
    monkeypatch.setattr(sweep_module, "run_one", fake_runner)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(study), "--out", str(out), "--workers", "0", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "2 of 4 cases failed" in err and "synthetic failure" in err
    assert len(list(out.glob("*.nc"))) == 2
    assert cli.main(["sweep", str(study), "--out", str(out), "--workers", "-1"]) == 2
    assert "workers = -1" in capsys.readouterr().err
    assert cli.main(["sweep", str(study), "--out", str(out), "--variants", "E1000"]) == 2
    assert "variants ['E1000'] are not in study" in capsys.readouterr().err


def test_dask_is_needed_only_for_a_scheduler_or_cluster(tmp_path):
    if importlib.util.find_spec("distributed") is None:
        with pytest.raises(ParameterError, match="pip install"):
            run_sweep(small_study(), tmp_path, scheduler="tcp://127.0.0.1:1",
                      runner=fake_runner, progress=False)
        return
    study = study_from_dict({"grid": GRID, "common": {"grains": 150},
                             "cluster": {"kind": "local", "options": {"processes": False,
                                                                      "n_workers": 2}}})
    result = run_sweep(study, tmp_path, runner=fake_runner, progress=False)
    assert len(result.complete) == 4 and not result.failed


def test_sweep_refuses_a_folder_begun_by_other_code(tmp_path):
    """A long run records the code that made it; resuming under other code is refused."""
    study = small_study()
    run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)
    status = json.loads((tmp_path / STATUS_FILE).read_text())
    assert len(status["code"]["source"]) == 12
    status["code"]["source"] = "0" * 12
    (tmp_path / STATUS_FILE).write_text(json.dumps(status))
    with pytest.raises(StateError, match="other debond code"):
        run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)


def stopping_runner(params, out_dir, until):
    """fake_runner, but step h of k0_init 0.2 is out of reach (a physical stop)."""
    if until == "h" and params.k0_init == 0.2:
        raise PhysicalStop("phase 'h': the servo target is out of reach", "k0_init out of reach",
                           {"phase": "h", "n_bond_intact": 3, "n_bond_f": 10})
    fake_runner(params, out_dir, until)


def test_physical_stop_is_an_outcome_not_a_failure(tmp_path):
    """A stop is recorded with its reason and numbers, not retried, not run again."""
    study = small_study()
    result = run_sweep(study, tmp_path, workers=2, runner=stopping_runner, progress=False)
    low = {c.name for c in study.cases if c.params.k0_init == 0.2}
    assert set(result.stopped) == low and not result.failed and len(result.complete) == 2
    status = json.loads((tmp_path / STATUS_FILE).read_text())
    for name in low:
        entry = status["cases"][name]
        assert entry["state"] == "stopped" and entry["stopped"] == "k0_init out of reach"
        assert entry["fields"] == {"phase": "h", "n_bond_intact": 3, "n_bond_f": 10}
    again = run_sweep(study, tmp_path, workers=0, runner=fake_runner, progress=False)
    assert set(again.stopped) == low and len(again.skipped) == 2


@pytest.mark.parametrize("path", sorted(STUDIES.glob("*.toml")), ids=lambda p: p.name)
def test_every_study_file_loads(path):
    """Each study in studies/ still reads with today's parameters and presets: a preset that
    takes on a variant's value makes the variant add no case, which load_study refuses
    (studies/check_interval.toml once `fast` checked every 100 steps itself)."""
    study = load_study(path)
    assert study.cases


def test_a_cases_added_stages_are_tasks_of_their_own(tmp_path):
    """A case with theory and probes: its dissolution, its theory and its probes are three
    tasks, one after the other (the real engine, 60 grains); the case is complete when the
    last is, and the status gives each stage's wall time."""
    study = study_from_dict({"study": {"preset": "fast"},
                             "grid": {"cementation": ["13MB"], "pressure": [1e6],
                                      "k0_init": [0.7]},
                             "common": {"grains": 60, "theory": "on",
                                        "probe_xi": [1.0], "probe_paths": ["triaxial"],
                                        "probe_strain": 0.02}})
    (case,) = study.cases
    tasks = sweep_module.plan(study.cases, tmp_path)
    own = [t for t in tasks.roots + [c for cs in tasks.children.values() for c in cs]
           if t.is_case]
    assert [t.stage for t in own] == ["dissolution", "theory", "probes"]
    assert len({t.file for t in own}) == 1  # they all write the case's results file
    result = run_sweep(study, tmp_path, workers=0, progress=False)
    assert result.complete == (case.name,) and not result.failed
    entry = json.loads((tmp_path / STATUS_FILE).read_text())["cases"][case.name]
    assert entry["state"] == "complete"
    assert set(entry["stage_wall_time_s"]) == {"dissolution", "theory", "probes"}
    assert entry["wall_time_s"] == pytest.approx(sum(entry["stage_wall_time_s"].values()),
                                                 abs=0.01)
