"""A study's ``simulator.uncertainty``: the model's unknowns drawn per episode, stated in the
run's config, status, report and episodes."""

import json

import pytest
import yaml

from pih_drake.sim.settings import load_sim_settings
from pih_drake.study.__main__ import main
from pih_drake.study.config import ConfigError, load_study
from pih_drake.study.rundir import RunDir
from pih_drake.study.simulators import SimSpec
from tests.study_runs import SMALL_STUDY, learn_run


def test_a_study_states_what_differs_and_gets_every_range_of_the_sim_settings():
    cfg = load_study("paper", {"simulator.uncertainty.mode": "nominal"})
    unc = cfg.simulator.uncertainty
    assert unc.mode == "nominal"
    assert unc.mu == load_sim_settings().uncertainty.mu == (0.19, 0.51)
    assert SimSpec.from_config(cfg.simulator).uncertainty == unc
    # no field: the sim settings' own, every unknown drawn, stored whole
    assert load_study("paper").simulator.uncertainty == load_sim_settings().uncertainty
    assert load_study("paper").simulator.uncertainty.mode == "drawn"


@pytest.mark.parametrize(
    "name, grasp", [("paper_fixed_model", "weld"), ("paper_compliant_grasp", "scenario")]
)
def test_the_cost_studies_differ_from_the_paper_study_only_in_the_model(name, grasp):
    # benchmarks/studies: the fixed model, and the compliant grasp with nothing drawn
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    mine = load_study(root / "benchmarks" / "studies" / f"{name}.yaml")
    paper = load_study("paper")
    assert (mine.simulator.grasp, mine.simulator.uncertainty.mode) == (grasp, "nominal")
    assert (mine.learner, mine.learn, mine.resample) == (paper.learner, paper.learn, paper.resample)
    assert mine.seed == paper.seed


def test_the_fixed_model_is_one_line_each_and_a_run_before_the_fields_reads_as_it():
    from pih_drake.study.rundir import legacy_defaults

    fixed = load_study(
        "paper", {"simulator.grasp": "weld", "simulator.uncertainty.mode": "nominal"}
    )
    assert (fixed.simulator.grasp, fixed.simulator.uncertainty.ranges()) == ("weld", {})
    assert load_study("paper").simulator.grasp == "scenario"
    # the stored configs of runs before the real-cell defaults name neither field
    old = legacy_defaults({"simulator": {"backend": "drake", "scenario": None}})["simulator"]
    assert (old["grasp"], old["uncertainty"]) == ("weld", {"mode": "nominal"})
    mine = {"simulator": {"scenario": "mine.yaml", "uncertainty": None}}
    assert legacy_defaults(json.loads(json.dumps(mine)))["simulator"]["grasp"] == "weld"
    # a scenario file's grasp is the one its run recorded: a mapping is the compliant grasp
    meta = {"provenance": {"scenario": {"gripper": {"grasp": {"grip_force_N": 80.0}}}}}
    read = legacy_defaults(mine, meta)["simulator"]
    assert (read["grasp"], read["uncertainty"]) == ("scenario", {"mode": "nominal"})


@pytest.mark.parametrize(
    "overrides, needle",
    [
        ({"simulator.uncertainty.mu": [0.6, 0.2]}, "mu must be [low, high] with low <= high"),
        ({"simulator.uncertainty.mu": [0.1, 5]}, "simulator.uncertainty.mu[1] must be in [0, 2]"),
        ({"simulator.uncertainty.mode": "sometimes"}, "simulator.uncertainty.mode must be one"),
        ({"simulator.uncertainty.friction": [0, 1]}, "uncertainty.friction is not a known key"),
    ],
)
def test_a_bad_range_is_a_one_line_error_naming_the_field(overrides, needle):
    with pytest.raises(ConfigError) as e:
        load_study("paper", overrides)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_a_run_with_drawn_unknowns_stores_them_and_status_and_report_list_the_ranges(
    tmp_path, capsys
):
    sim = {**SMALL_STUDY["simulator"], "uncertainty": {"mode": "drawn", "mu": [0.2, 0.4]}}
    run = learn_run(tmp_path, iterations=20, simulator=sim)
    stored = yaml.safe_load((run / "config.yaml").read_text())["simulator"]["uncertainty"]
    assert stored["mode"] == "drawn" and stored["mu"] == [0.2, 0.4]
    assert stored["grasp_tilt_deg"] == [-0.5, 0.5]  # the rest from models/default_sim.yaml
    _, cfg = RunDir.open(run)
    assert cfg.simulator.uncertainty.mu == (0.2, 0.4)
    # the provenance records the settings the episodes use: the study's unknowns
    prov = json.loads((run / "run.json").read_text())["provenance"]
    assert prov["sim_settings"]["uncertainty"]["mu"] == [0.2, 0.4]
    # the lines of status and report (a Drake run's; this one ran the surrogate)
    from dataclasses import replace

    from pih_drake.study import report, status

    drake = replace(cfg, simulator=replace(cfg.simulator, backend="drake"))
    (grasp, line) = status._unknowns_lines(drake)
    assert grasp == "grasp: compliant, by friction in the pads (the default cell's gripper.grasp)"
    assert line.startswith("unknowns: drawn per episode, uniform: mu 0.2 to 0.4, grasp_stiff")
    assert report._unknowns_lines(drake)[1].startswith("- Unknowns: drawn per episode, uniform:")
    # a scenario file's grasp is named from what the run recorded, the file unread
    mine = replace(drake.simulator, scenario="/elsewhere/mine.yaml")
    assert mine.describe_grasp("weld") == "welded (the gripper.grasp of mine.yaml)"
    assert mine.describe_grasp("scenario").startswith("compliant, by friction in the pads (")
    assert mine.describe_grasp() == "the gripper.grasp of mine.yaml"
    weld = replace(drake, simulator=replace(drake.simulator, grasp="weld"))
    assert report._unknowns_lines(weld)[0] == (
        "- Grasp: welded to the gripper (simulator.grasp: weld)."
    )


def test_a_surrogate_run_lists_no_grasp_and_no_unknowns(tmp_path, capsys):
    run = learn_run(tmp_path, iterations=20)
    capsys.readouterr()
    assert main(["status", str(run)]) == 0
    out = capsys.readouterr().out
    assert "unknowns" not in out and "grasp:" not in out
    report = (run / "report.md").read_text()
    assert "Unknowns" not in report and "Grasp" not in report


@pytest.mark.drake
def test_the_drake_backend_draws_the_studys_unknowns_and_the_row_records_the_draw():
    from pih_drake.study.rows import make_row
    from pih_drake.study.simulators import build_simulator, run_task

    cfg = load_study("paper", {"simulator.uncertainty": {"mode": "drawn", "mu": [0.25, 0.25]}})
    sim = build_simulator(SimSpec.from_config(cfg.simulator))
    task = {"sample": 0, "params": {"x_mm": 5.0, "theta_deg": 0.0, "phi_deg": 0.0, "y_mm": 10.0}}
    result = run_task(sim, {**task, "seed": 11})
    row = make_row({**task, "seed": 11}, result, {"index": 0, "rep": 0})
    assert row["diag"]["draw.mu"] == 0.25
    assert -0.5 <= row["diag"]["draw.grasp_tilt_deg"] <= 0.5


@pytest.mark.drake
def test_the_drake_backend_of_a_welded_study_simulates_the_weld_and_draws_nothing():
    from pih_drake.study.simulators import build_simulator, run_task

    cfg = load_study("paper", {"simulator.grasp": "weld", "simulator.uncertainty.mode": "nominal"})
    sim = build_simulator(SimSpec.from_config(cfg.simulator))
    assert sim.runner.scenario.gripper.grasp is None
    task = {"sample": 0, "params": {"x_mm": 5.0, "theta_deg": 0.0, "phi_deg": 0.0, "y_mm": 10.0}}
    result = run_task(sim, {**task, "seed": 11})
    assert not any(k.startswith(("draw.", "grasp_slip")) for k in result)
