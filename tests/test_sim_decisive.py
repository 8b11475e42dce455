"""Decisive episodes again at the reference's physics: which, at what physics, and the log."""

from __future__ import annotations

import dataclasses

import pytest

from pih_drake.cell.scenario import load_scenario
from pih_drake.params import ActionParams
from pih_drake.sim.decisive import (
    DecisiveRule,
    decided_again,
    default_outcome,
    is_decisive,
    reference_scenario,
)
from pih_drake.sim.outcome import EpisodeResult
from pih_drake.sim.settings import load_sim_settings
from tests.fixed_model import fixed_setup

RULE = DecisiveRule(band_share=0.1, time_step_s=0.0005, resolution_hint_m=0.00025)
P = ActionParams(-1.176470588235294, 28.636363636363633, 0.0, 10.0)


def _result(**kw) -> EpisodeResult:
    base = dict(params=P, seed=1, success=False, reason="jammed", peak_force_N=150.2)
    return EpisodeResult(**{**base, **kw})


def test_the_force_stop_and_a_success_near_it_are_decisive_a_jam_outside_the_bore_is_not():
    assert is_decisive(_result(reason="excessive_force"), 150.0, 0.1)
    assert is_decisive(_result(success=True, reason="inserted", peak_force_N=135.0), 150.0, 0.1)
    assert not is_decisive(_result(success=True, reason="inserted", peak_force_N=134.9), 150, 0.1)
    assert not is_decisive(_result(reason="jammed", peak_force_N=151.0), 150.0, 0.1)
    assert not is_decisive(_result(reason="missed", peak_force_N=0.0), 150.0, 0.1)


def test_the_reference_scenario_changes_only_the_step_and_the_pipe_mesh():
    sc = load_scenario()
    ref = reference_scenario(sc, RULE)
    assert ref.sim.time_step_s == 0.0005
    assert ref.contact.pipe.resolution_hint_m == 0.00025
    back = dataclasses.replace(
        ref,
        sim=sc.sim,
        contact=dataclasses.replace(ref.contact, pipe=sc.contact.pipe),
    )
    assert back == sc


def test_the_reference_s_result_counts_and_the_default_s_is_kept():
    default = _result(reason="excessive_force", wall_time_s=1.0, sim_time_s=0.7)
    ref = _result(success=True, reason="inserted", peak_force_N=120.0, wall_time_s=3.0)
    got = decided_again(default, ref)
    assert got.success and got.reason == "inserted" and got.wall_time_s == 4.0
    assert got.diagnostics["decisive"] == {
        "decided_at": "reference",
        "default": default_outcome(default),
    }
    assert got.diagnostics["decisive"]["default"]["reason"] == "excessive_force"


def test_the_default_settings_run_decisive_episodes_again_and_a_bad_band_names_the_field(
    tmp_path,
):
    from pih_drake.config import ConfigError

    assert load_sim_settings().decisive.band_share == 0.1
    bad = tmp_path / "sim.yaml"
    bad.write_text("decisive:\n  band_share: 1.5\n")
    with pytest.raises(ConfigError, match=r"decisive\.band_share must be in \[0, 1\]"):
        load_sim_settings(bad)


@pytest.mark.drake
def test_a_wedged_episode_runs_again_at_the_reference_and_the_log_keeps_both():
    from pih_drake.sim.decisive import DecisiveRunner

    runner = DecisiveRunner(*fixed_setup(decisive=RULE))  # the fixed model of the pinned seed
    seed = 2256092403  # a force stop at the default physics (tests/data/weld_episodes_*.json)
    r = runner.run(P, seed=seed)
    d = r.diagnostics["decisive"]
    assert d["default"]["reason"] == "excessive_force"
    assert runner.reference.scenario.sim.time_step_s == 0.0005
    again = runner.reference.run(P, seed=seed)
    assert (r.success, r.reason, r.peak_force_N) == (
        again.success,
        again.reason,
        again.peak_force_N,
    )
    off = DecisiveRunner(*fixed_setup(decisive=dataclasses.replace(RULE, band_share=None)))
    plain = off.run(P, seed=seed)
    assert "decisive" not in plain.diagnostics and off._reference is None
    assert plain.reason == "excessive_force"


def test_a_decided_again_result_logs_as_a_valid_row_with_both_outcomes():
    from pih_drake.study.rows import field_problem, make_row
    from pih_drake.study.simulators import result_to_dict

    default = _result(reason="excessive_force", wall_time_s=1.0, sim_time_s=0.7)
    ref = _result(success=True, reason="inserted", peak_force_N=120.0, wall_time_s=3.0)
    result = result_to_dict(decided_again(default, ref))
    result.update(wall_s=4.0, worker=1, sample=0)
    task = {"sample": 0, "params": P.as_dict(), "seed": 1}
    row = make_row(task, result, {"index": 3, "rep": 0})
    assert field_problem("resample", row) is None
    assert row["success"] and row["diag"]["decisive.default.reason"] == "excessive_force"
    assert row["diag"]["decisive.decided_at"] == "reference"
