"""The stopping rule in the study: where learning ends, resumes, ``status``, ``--stop-now``."""

import hashlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pih_drake.learning.stopping import replay
from pih_drake.study import learners
from pih_drake.study.__main__ import main
from pih_drake.study.rundir import RunDir
from tests.study_runs import FAST, SMALL_STUDY, learn_run, write_study

ROOT = Path(__file__).resolve().parents[1]

#: sha256 of the small study's learn log (300 iterations, seed 3) written by the code before
#: the stopping rule existed (commit 4f00feb): ``learn.stop: {kind: iterations}`` must keep it.
FIXED_BUDGET_LOG_SHA256 = "17a2443f0cf652ca4556b3497f4a6e329e1cba0f85052013318abf51d693e3ed"

#: A rule that can stop the small study (its 165-point grid settles within ~100 outcomes).
EARLY = {"floor": 100, "every": 50}


def _rows(run: Path) -> list[dict]:
    return RunDir(run).log("learn").read()


def _log_digest(run: Path) -> str:
    keep = [
        (r["sample"], r["batch"], r["index"], r["seed"], r["success"], r["reason"], r["candidates"])
        for r in _rows(run)
    ]
    return hashlib.sha256(json.dumps(keep).encode()).hexdigest()


def _learn_stage(run: Path) -> dict:
    return json.loads((run / "run.json").read_text())["stages"]["learn"]


def test_fixed_budget_reproduces_the_learn_log_of_before_the_rule(tmp_path):
    # with the perturbation of before the rule too (the default then): the log is that run's
    before = {"backend": "surrogate", "perturbation": {"rule": "per_axis_mm"}}
    run = learn_run(
        tmp_path, iterations=300, learn={"stop": {"kind": "iterations"}}, simulator=before
    )
    assert len(_rows(run)) == 300
    assert _log_digest(run) == FIXED_BUDGET_LOG_SHA256
    stage = _learn_stage(run)
    assert stage["stop_reason"] == "the budget of 300 simulations"


def test_stable_rule_ends_learning_where_the_pure_rule_on_its_log_stops(tmp_path):
    run = learn_run(tmp_path, iterations=1000, learn={"stop": EARLY})
    stage, rows = _learn_stage(run), _rows(run)
    opened, cfg = RunDir.open(run)
    assert stage["status"] == "done" and stage["stopped_at"] < 1000
    assert stage["stop_reason"].startswith("top 3 unchanged over 2 checks")
    # the queued batch (lookahead 1) is simulated, logged and told after the stop
    batch = cfg.learner.batch_size
    assert len(rows) == stage["samples"] == stage["stopped_at"] + batch
    decision, _, _ = replay(
        cfg.learn.stop,
        lambda: learners.make_learner(cfg, cfg.grid.build()),
        [r["index"] for r in rows],
        [r["success"] for r in rows],
        batch,
        cfg.iterations,
    )
    assert decision.stop and decision.n == stage["stopped_at"]
    assert "Learning stopped after" in (run / "report.md").read_text()
    assert RunDir(run).log("resample").read()  # certification followed in the same command


def test_study_config_ties_the_rule_to_the_race(tmp_path):
    from pih_drake.config import ConfigError
    from pih_drake.study.config import load_study

    cfg = load_study("quick")
    assert (cfg.learn.stop.target, cfg.learn.stop.candidates) == (0.95, 5)
    assert cfg.learn.stop.kind == "stable"
    with pytest.raises(ConfigError, match="learn.stop.target is resample.target"):
        load_study("quick", {"learn.stop.target": 0.9})
    with pytest.raises(ConfigError, match=r"learn.stop.floor must be in \[0, 100000000\]"):
        load_study("quick", {"learn.stop.floor": -1})


def test_the_settled_half_width_follows_the_study_s_race_target():
    """Issue 24: the quick study's 95 % race settles at +-0.15, the paper's 99 % at +-0.03."""
    from pih_drake.config import ConfigError
    from pih_drake.study.config import load_study

    assert load_study("quick").learn.stop.settled_half_width == 0.15
    assert load_study("paper").learn.stop.settled_half_width == 0.03
    assert load_study("quick", {"resample.target": 0.99}).learn.stop.settled_half_width == 0.03
    fixed = load_study("quick", {"learn.stop.max_half_width": 0.03}).learn.stop
    assert fixed.settled_half_width == 0.03
    with pytest.raises(
        ConfigError, match=r"learn\.stop\.max_half_width must be in \(0, 1\] or null, got 2"
    ):
        load_study("quick", {"learn.stop.max_half_width": 2})


def _partial_run(tmp_path: Path, batches: int, **change) -> Path:
    """A learn run of the small study killed after ``batches`` batches (never finished)."""
    from pih_drake.study.config import load_study, resolve

    path = tmp_path / "run"
    cfg = resolve(load_study(write_study(tmp_path, **change), {"execution.executor": "inline"}))
    RunDir.create(path, cfg, "learn", ["test"]).unlock()
    run, cfg = RunDir.open(path)
    _resume(run, cfg, batches)
    return path


def _resume(run: RunDir, cfg, batches: int) -> None:
    """Go on with ``run`` for ``batches`` new batches (a kill after them)."""
    from pih_drake.study.executors import InlineExecutor
    from pih_drake.study.simulators import SimSpec
    from pih_drake.study.stages.learn import run_learn

    run_learn(run, cfg, InlineExecutor(SimSpec("surrogate")), False, batches)


#: The small study with batches of 6 and a checkpoint every 4 batches, stopping early.
STOPPING = {
    "iterations": 1000,
    "learn": {"stop": EARLY},
    "learner": {**SMALL_STUDY["learner"], "batch_size": 6, "checkpoint_every": 4},
}


@pytest.mark.parametrize("cuts", [(3, 100), (24, 1, 100), (25, 100), (23, 1, 1, 100)], ids=str)
def test_a_stopped_run_interrupted_anywhere_resumes_to_the_same_stop(tmp_path, cuts):
    ref = tmp_path / "ref"
    assert (
        main(
            [
                "learn",
                "--config",
                str(write_study(tmp_path, **STOPPING)),
                "--run-dir",
                str(ref),
                *FAST,
            ]
        )
        == 0
    )
    ref_stage = _learn_stage(ref)
    # stopped after batch 24 (150 simulations), then the queued batch 25: the cuts fall
    # before the stop, at it (the queued batch not yet logged) and after it
    assert (ref_stage["stopped_at"], ref_stage["samples"]) == (150, 156)
    run = _partial_run(tmp_path, cuts[0], **STOPPING)
    opened, cfg = RunDir.open(run)
    for stop in cuts[1:]:  # a kill after these many new batches, then a resume
        _resume(opened, cfg, stop)
    assert _log_digest(run) == _log_digest(ref)
    stage = _learn_stage(run)
    assert (stage["stopped_at"], stage["samples"]) == (
        ref_stage["stopped_at"],
        ref_stage["samples"],
    )


@pytest.mark.slow
def test_an_old_run_without_learn_stop_resumes_with_its_fixed_budget(tmp_path):
    run = learn_run(tmp_path, iterations=60, learn={"stop": {"kind": "iterations"}})
    data = yaml.safe_load((run / "config.yaml").read_text())
    del data["learn"]  # a run resolved before the rule existed
    (run / "config.yaml").write_text(yaml.safe_dump(data))
    _, cfg = RunDir.open(run)
    assert cfg.learn.stop.kind == "iterations"
    before = (run / "learn.jsonl").read_bytes()
    assert main(["learn", "--resume", str(run), "--iterations", "80", *FAST]) == 0
    assert (run / "learn.jsonl").read_bytes().startswith(before) and len(_rows(run)) == 80


@pytest.mark.slow
def test_stop_now_ends_learning_at_the_logged_simulations_and_certifies(tmp_path, capsys):
    run = _partial_run(tmp_path, 30, iterations=1000, learn={"stop": {"kind": "iterations"}})
    n = len(_rows(run))
    assert n == 60 and not RunDir(run).log("resample").read()
    assert main(["learn", "--resume", str(run), "--stop-now", *FAST]) == 0
    stage = _learn_stage(run)
    assert stage["user_stop"] == stage["samples"] == n and len(_rows(run)) == n
    assert stage["stop_reason"] == f"stopped by the user at {n} simulations (learn --stop-now)"
    assert RunDir(run).log("resample").read()  # certification followed
    assert (
        f"Learning stopped after {n} simulations: stopped by the user"
        in (run / "report.md").read_text()
    )
    before = (run / "learn.jsonl").read_bytes()
    assert main(["learn", "--resume", str(run), *FAST]) == 0  # the record holds: no more learning
    assert (run / "learn.jsonl").read_bytes() == before
    capsys.readouterr()
    assert main(["status", str(run)]) == 0
    assert f"learning stopped after {n}: stopped by the user" in capsys.readouterr().out


def test_stop_now_without_resume_is_refused_in_one_line(tmp_path, capsys):
    assert main(["learn", "--config", str(write_study(tmp_path)), "--stop-now", *FAST]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: --stop-now needs --resume RUN_DIR (the run whose learning ends)"
    assert not (tmp_path / "runs").exists()


def _candidate_line(out: str, rank: int) -> str:
    return next(line for line in out.splitlines() if line.startswith(f"  {rank} "))


def test_status_of_the_real_cell_run_says_why_its_best_set_is_not_certified(capsys):
    # docs/runs/real-cell: both confirmations failed, so the race is over without a set
    assert main(["status", str(ROOT / "docs" / "runs" / "real-cell")]) == 0
    out = capsys.readouterr().out
    assert "grasp: compliant, by friction in the pads" in out
    assert out.rstrip().endswith(
        "(grid index 1830; re-sampled 99.2 % (129 of 130; 95 % Clopper-Pearson interval"
        " [95.8, 100.0] %), not certified (confirmation failed after 120))"
    )


def test_status_of_the_archived_paper_run_shows_its_certified_set(capsys):
    # docs/runs/paper: stopped by the rule; its leader failed confirmation, the second certified
    assert main(["status", str(ROOT / "docs" / "runs" / "paper")]) == 0
    out = capsys.readouterr().out
    assert "604 learning simulations of at most 3000" in out.splitlines()[0]
    assert "re-sampled: k/n, rate [%] (95 % Clopper-Pearson)" in out  # the interval named
    assert (
        "learning stopped after 604: top 3 unchanged over 2 checks; leader 1600 at 1.000 +- 0.010"
        in out
    )
    first = _candidate_line(out, 1)
    assert " 1600 " in first and first.endswith(
        "137/140, 97.9 [93.9, 99.6] confirmation failed after 100"
    )
    second = _candidate_line(out, 2)
    assert " 1585 " in second and second.endswith(
        "408/408, 100.0 [99.1, 100.0] certified (368 fresh)"
    )
    assert "best so far: x_mm = -1.176, theta_deg = 24.545, phi_deg = 0.000" in out
    assert "(grid index 1585; certified: success >= 99.0 % with 95.0 % confidence)" in out
    # the run it replaced, from before the stopping rule: the fixed budget of 3000
    assert main(["status", str(ROOT / "tests" / "data" / "old_paper_run")]) == 0
    out = capsys.readouterr().out
    assert "learning stopped after 3000: the budget of 3000 simulations" in out
    first = _candidate_line(out, 1)
    assert " 1830 " in first and first.endswith(
        "388/388, 100.0 [99.1, 100.0] certified (368 fresh)"
    )
    assert "best so far: x_mm = -0.588, theta_deg = 28.636, phi_deg = 0.000" in out


def _lines(path: Path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


@pytest.mark.slow
def test_status_of_a_live_run_reads_it_without_stopping_it(tmp_path, capsys):
    study = write_study(
        tmp_path,
        iterations=100000,
        learn={"stop": {"kind": "iterations"}},
        simulator={"backend": "surrogate", "surrogate": {"cost_s": 0.005}},
        execution={"executor": "local", "workers": 1},
    )
    run = tmp_path / "run"
    cmd = [sys.executable, "-m", "pih_drake.study", "learn", "--config", str(study)]
    proc = subprocess.Popen([*cmd, "--run-dir", str(run), "--no-progress"], cwd=ROOT)
    try:
        deadline = time.monotonic() + 120
        while _lines(run / "learn.jsonl") < 40:  # wait on the state: 40 logged simulations
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        assert main(["status", str(run)]) == 0  # the writer holds the lock: status needs none
        out = capsys.readouterr().out
        assert proc.poll() is None  # and the run goes on
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(60)
    first = out.splitlines()[0]
    n = int(first.split("learn running, ")[1].split()[0])
    assert n >= 40 and "of at most 100000" in first
    assert "learning goes on; the rule waits for:" in out
    assert f"  - the budget: {100000 - n} more simulations" in out
    assert "not re-sampled yet" in out.splitlines()[-1]


def test_the_stop_flag_sets_the_fixed_budget_and_is_recorded_in_the_run(tmp_path):
    cfg = write_study(tmp_path, iterations=120, learn={"stop": EARLY})
    out = tmp_path / "run"
    argv = [
        "learn",
        "--config",
        str(cfg),
        "--set",
        "learn.stop.kind=iterations",
        "--run-dir",
        str(out),
        *FAST,
    ]
    assert main(argv) == 0
    assert len(_rows(out)) == 120
    assert _learn_stage(out)["stop_reason"] == "the budget of 120 simulations"
    assert yaml.safe_load((out / "config.yaml").read_text())["learn"]["stop"]["kind"] == (
        "iterations"
    )


def test_the_benchmark_studies_differ_from_the_shipped_ones_in_contact_alone(monkeypatch):
    """benchmarks/studies: the stopping issue's targets timed at the contact they were set
    for, and the paper study at the fidelity benchmark's converged reference."""
    from dataclasses import replace

    from pih_drake.cell.scenario import load_scenario
    from pih_drake.study.config import load_study

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)  # their scenario path is relative to the repository's root
    for name, contact in (
        ("paper", "first_releases"),
        ("quick", "first_releases"),
        ("paper", "reference"),
    ):
        mine = load_study(root / "benchmarks" / "studies" / f"{name}_{contact}_contact.yaml")
        shipped = load_study(name)
        assert mine.simulator.scenario == f"benchmarks/studies/{contact}_contact.yaml"
        assert replace(mine, name=shipped.name, simulator=shipped.simulator) == shipped
        # and the fixed model of their day: the weld, nothing drawn
        assert (mine.simulator.grasp, mine.simulator.uncertainty.mode) == ("weld", "nominal")
        fixed = replace(shipped.simulator.uncertainty, mode="nominal")
        assert replace(mine.simulator, scenario=None, grasp="scenario") == replace(
            shipped.simulator, uncertainty=fixed
        )
    sc = load_scenario(root / "benchmarks" / "studies" / "first_releases_contact.yaml")
    assert (sc.contact.pipe.margin_m, sc.contact.fitting.margin_m) == (1e-4, 1e-4)
    assert sc.contact.pipe.resolution_hint_m == 1e-3 and sc.sim.time_step_s == 0.002
    # the converged reference of benchmarks/bench_fidelity.py, as a scenario
    from benchmarks import bench_fidelity as bf

    ref = load_scenario(root / "benchmarks" / "studies" / "reference_contact.yaml")
    hint = "contact.pipe.resolution_hint_m"
    assert ref.contact.pipe.resolution_hint_m == bf.REFERENCE["scenario"][hint]
    assert ref.sim.time_step_s == bf.REFERENCE["sim"]["time_step_s"]
    assert ref.contact.pipe.margin_m == ref.contact.fitting.margin_m == 0.0
