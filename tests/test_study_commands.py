"""The other commands on the surrogate: naive, resample, bandwidth, export, report."""

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from pih_drake.files import atomic_write_text
from pih_drake.study.__main__ import main
from pih_drake.study.config import load_study
from pih_drake.study.rundir import RunDir
from pih_drake.study.samplelog import RunDirError, SampleLog

FAST = ["--executor", "inline", "--no-progress"]


def _study(tmp_path: Path, **over) -> Path:
    cfg = {
        "iterations": 200,
        "simulator": {"backend": "surrogate"},
        "resample": {"candidates": 3, "repeats": 20, "mode": "fixed"},
        "report": {"replays": False},
        "naive": {"repeats": 3, "batch_size": 7},
        "bandwidth": {"repetitions": 2, "samples": 300},
    }
    cfg.update(over)
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return p


@pytest.fixture(scope="module")
def learn_run(tmp_path_factory) -> Path:
    """One finished surrogate learn run shared by the read-only tests below."""
    tmp = tmp_path_factory.mktemp("learn")
    run = tmp / "run"
    assert main(["learn", "--config", str(_study(tmp)), "--run-dir", str(run), *FAST]) == 0
    return run


def test_learn_writes_every_result_file(learn_run):
    run = learn_run
    for name in (
        "config.yaml",
        "run.json",
        "learn.jsonl",
        "learn.ckpt",
        "samples.csv",
        "candidates.csv",
        "resample.csv",
        "progress.png",
        "slices.png",
        "report.md",
        "report.html",
    ):
        assert (run / name).is_file(), name
    report = (run / "report.md").read_text()
    assert "## Chosen parameter set" in report and "![slices](slices.png)" in report
    # paths in a report are relative to the run directory; the chosen set's numbers are filled
    assert str(run) not in report and "`python -m pih_drake.study export .`" in report
    assert re.search(r"`--params -?[\d.]+ [\d.]+ [\d.]+ [\d.]+`", report)
    table = (run / "resample.csv").read_text().splitlines()
    assert table[0].startswith("rank,index,x_mm") and len(table) == 4
    meta = json.loads((run / "run.json").read_text())
    assert meta["sessions"][0]["status"] == "done" and meta["stages"]["learn"]["samples"] == 200


def test_naive_samples_the_chosen_points_and_resumes_without_repeating(tmp_path):
    run = tmp_path / "naive"
    args = ["naive", "--config", str(_study(tmp_path)), "--points", "5,17,2000", *FAST]
    assert main([*args, "--run-dir", str(run)]) == 0
    rows = RunDir(run).log("naive").read()
    assert sorted((r["index"], r["rep"]) for r in rows) == [
        (i, k) for i in (5, 17, 2000) for k in range(3)
    ]
    lines = (run / "naive.csv").read_text().splitlines()
    assert lines[0] == "index,x_mm,theta_deg,phi_deg,y_mm,n,successes,mean,half_width"
    assert len(lines) == 4
    assert "<table>" in (run / "report.html").read_text()  # beside report.md in every run
    # drop the last rows as if killed; resume re-runs exactly those, with the same seeds
    log = RunDir(run).log("naive")
    log.rewrite(rows[:4])
    assert main(["naive", "--resume", str(run), *FAST[:-1], "--no-progress"]) == 0
    again = RunDir(run).log("naive").read()
    key = lambda r: (r["index"], r["rep"], r["seed"], r["success"])  # noqa: E731
    assert sorted(map(key, again)) == sorted(map(key, rows))


def test_naive_slice_samples_only_the_points_of_those_phi_values(tmp_path):
    run = tmp_path / "naive"
    cfg = _study(tmp_path, naive={"repeats": 1, "batch_size": 64})
    args = ["naive", "--config", str(cfg), "--slice", "phi_deg=0,11.25", *FAST]
    assert main([*args, "--run-dir", str(run)]) == 0
    grid = load_study(cfg).grid.build()
    phis = {float(grid.points[r["index"], 2]) for r in RunDir(run).log("naive").read()}
    assert phis == {0.0, 11.25}
    assert len(RunDir(run).log("naive").read()) == 2 * 35 * 23
    assert yaml.safe_load((run / "config.yaml").read_text())["naive"]["slices"] == {
        "phi_deg": [0.0, 11.25]
    }


@pytest.mark.parametrize(
    "slice_arg, message",
    [
        ("phi_deg=3", "naive.slices.phi_deg must hold grid values of phi_deg (0 to 45 in 5 steps)"),
        ("phi=0", "naive.slices: 'phi' must be a grid axis (x_mm, theta_deg, phi_deg)"),
        ("phi_deg=", "--slice: must look like AXIS=V1,V2"),
    ],
)
def test_naive_slice_outside_the_grid_is_a_one_line_error(tmp_path, capsys, slice_arg, message):
    out = tmp_path / "never"
    args = ["naive", "--config", str(_study(tmp_path)), "--slice", slice_arg, "--run-dir", str(out)]
    assert main([*args, *FAST]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()


def test_naive_slices_with_points_keep_only_the_points_on_the_slices(tmp_path):
    from pih_drake.study.config import naive_points

    cfg = load_study(_study(tmp_path, naive={"points": [0, 1, 4024], "slices": {"phi_deg": [0]}}))
    grid = cfg.grid.build()
    expect = [i for i in (0, 1, 4024) if grid.points[i, 2] == 0.0]
    assert expect and 4024 not in expect  # the last grid point is at phi = 45
    assert naive_points(grid, cfg.naive).tolist() == expect


def test_archived_run_with_a_gzipped_log_reports_and_refuses_to_resume(tmp_path, capsys):
    import gzip

    run = tmp_path / "naive"
    args = ["naive", "--config", str(_study(tmp_path)), "--points", "5,17,2000", *FAST]
    assert main([*args, "--run-dir", str(run)]) == 0
    table = (run / "naive.csv").read_text()
    rows = RunDir(run).log("naive").read()
    log = run / "naive.jsonl"
    (run / "naive.jsonl.gz").write_bytes(gzip.compress(log.read_bytes()))
    log.unlink()
    (run / "naive.samples.csv").unlink()
    (run / "naive.csv").unlink()
    assert RunDir(run).log("naive").read() == rows
    assert main(["report", str(run)]) == 0
    assert (run / "naive.csv").read_text() == table  # rebuilt from the compressed log
    report = (run / "report.md").read_text()
    assert "[naive.jsonl.gz](naive.jsonl.gz)." in report and "naive.samples.csv" not in report
    assert not (run / "naive.jsonl").exists() and not (run / "naive.samples.csv").exists()
    # an archived run that is not finished cannot go on before its log is gunzipped
    lines = gzip.decompress((run / "naive.jsonl.gz").read_bytes()).splitlines(keepends=True)
    (run / "naive.jsonl.gz").write_bytes(gzip.compress(b"".join(lines[:4])))
    capsys.readouterr()
    assert main(["naive", "--resume", str(run), "--executor", "inline", "--no-progress"]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].endswith("gunzip it to continue the run")
    assert not (run / "naive.jsonl").exists() and len(RunDir(run).log("naive").read()) == 4


@pytest.mark.slow
def test_resample_command_adds_repetitions_and_keeps_the_old_ones(learn_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(learn_run, run)
    before = RunDir(run).log("resample").read()
    assert (
        main(
            [
                "resample",
                str(run),
                "--mode",
                "fixed",
                "--repeats",
                "30",
                "--executor",
                "inline",
                "--no-progress",
            ]
        )
        == 0
    )
    after = RunDir(run).log("resample").read()
    assert after[: len(before)] == before and len(after) == 3 * 30
    assert "n=30" in (run / "report.md").read_text()


def test_bandwidth_writes_a_loadable_study_config_with_the_cv_bandwidth(tmp_path):
    out = tmp_path / "with_bw.yaml"
    run = tmp_path / "bw"
    args = [
        "bandwidth",
        "--config",
        str(_study(tmp_path)),
        "--run-dir",
        str(run),
        "--write-config",
        str(out),
    ]
    assert main([*args, *FAST]) == 0
    cfg = load_study(out)
    table = (run / "bandwidth.csv").read_text().splitlines()
    mean = [float(v) for v in table[-1].split(",")[1:]]
    np.testing.assert_allclose(cfg.learner.bandwidth, mean, rtol=1e-3)
    assert all(0 < h for h in cfg.learner.bandwidth) and len(table) == 4
    assert '<a href="bandwidth.yaml">' in (run / "report.html").read_text()
    assert cfg.learner.bandwidth_selection == "fixed"  # not re-selected away online


def test_export_of_a_run_writes_the_robot_files_of_its_chosen_set(learn_run, tmp_path):
    run = learn_run
    assert main(["export", str(run), "--export-dir", str(tmp_path / "export")]) == 0
    meta = yaml.safe_load((tmp_path / "export" / "params.yaml").read_text())
    chosen = [
        line for line in (run / "report.md").read_text().splitlines() if line.startswith("**x =")
    ]
    assert chosen and f"x = {meta['params']['x_mm']:.3f} mm" in chosen[0]
    assert (tmp_path / "export" / "insertion.script").read_text().startswith("def pih_insertion")
    assert json.loads((tmp_path / "export" / "insertion.json").read_text())
    assert meta["run"] == str(run.resolve()) and meta["resampled_n"] == 20
    # a surrogate run: the rate holds for no grasp model and no drawn unknowns
    assert meta["certified"] in (True, False) and meta["grasp"] is None and meta["unknowns"] is None


@pytest.mark.slow
def test_export_of_a_run_arms_the_robot_at_the_runs_own_force_limit(tmp_path):
    cfg = _study(tmp_path, iterations=60, simulator={"backend": "surrogate", "force_limit_N": 120})
    run = tmp_path / "run"
    assert main(["learn", "--config", str(cfg), "--run-dir", str(run), *FAST]) == 0
    assert main(["export", str(run), "--export-dir", str(tmp_path / "export")]) == 0
    data = json.loads((tmp_path / "export" / "insertion.json").read_text())
    meta = yaml.safe_load((tmp_path / "export" / "params.yaml").read_text())
    assert data["safety"]["force_limit_N"] == 120.0 == meta["force_limit_N"]
    assert "global pih_force_limit = 120" in (tmp_path / "export" / "insertion.script").read_text()


def test_export_to_an_unwritable_file_is_one_line_and_exit_2(capsys):
    from pih_drake.robot.export import main as export_main

    assert (
        export_main(["--params", "-0.5", "20", "0", "--format", "json", "--export-dir", "/proc/x"])
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        err[-1].startswith("error: --export-dir: cannot write /proc/x") and "Traceback" not in err
    )


def test_report_rebuild_gives_the_same_tables(learn_run):
    run = learn_run
    first = [(run / n).read_text() for n in ("candidates.csv", "resample.csv", "samples.csv")]
    assert main(["report", str(run)]) == 0
    assert [
        (run / n).read_text() for n in ("candidates.csv", "resample.csv", "samples.csv")
    ] == first


def test_sample_log_drops_a_torn_last_line_and_rejects_an_edited_middle(tmp_path):
    log = SampleLog(tmp_path / "x.jsonl")
    a, b = (_full_row(i) for i in (0, 1))
    log.append([a, b])
    text = log.path.read_bytes()
    with open(log.path, "ab") as f:
        f.write(b'{"sample": 2')
    assert log.read(repair=True) == [a, b]
    assert log.path.read_bytes() == text
    log.path.write_bytes(text.replace(b"\n", b"\nnot json\n", 1))
    with pytest.raises(Exception, match="line 2 is not valid JSON"):
        log.read()


def _full_row(i: int) -> dict:
    """A row with every field a row of any stage has (the one row schema's)."""
    params = {"x_mm": 0.0, "theta_deg": 0.0, "phi_deg": 0.0, "y_mm": 0.0}
    return {"sample": i, "index": i, **params, "seed": i, "success": True, "reason": "ok"} | {
        "wall_s": 0.1,
        "worker": None,
        "t": 1.0,
    }


def test_a_log_without_its_run_is_checked_by_the_one_row_schema(tmp_path):
    log = SampleLog(tmp_path / "naive.jsonl")
    log.path.write_text('{"sample": 0, "seed": 0, "success": true}\n')
    with pytest.raises(RunDirError, match="line 1: index is missing"):
        log.read()
    log.path.write_text(json.dumps(_full_row(0) | {"rep": 0, "seed": 2**63}) + "\n")
    with pytest.raises(RunDirError, match=r"seed must be an integer in \[0, 2\*\*63\)"):
        log.read()


def test_atomic_write_leaves_no_temporary_file(tmp_path):
    p = tmp_path / "f.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two" and [q.name for q in tmp_path.iterdir()] == ["f.txt"]


@pytest.mark.slow
def test_export_of_an_uncertified_set_says_so_and_names_what_its_rate_holds_over(tmp_path, capsys):
    run = Path(__file__).resolve().parents[1] / "docs" / "runs" / "real-cell"
    capsys.readouterr()
    assert main(["export", str(run), "--export-dir", str(tmp_path / "export")]) == 0
    err = capsys.readouterr().err
    assert "note: grid index 1830 is not certified (confirmation failed after 120)" in err
    meta = yaml.safe_load((tmp_path / "export" / "params.yaml").read_text())
    assert meta["certified"] is False and meta["resampled_n"] == 130
    assert meta["grasp"].startswith("compliant") and meta["unknowns"].startswith("drawn")
