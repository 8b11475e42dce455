"""EpisodeRunner on the default cell: outcomes, determinism, failure handling.

One runner per module (Drake leaks a plant per build); each test runs a few episodes.
"""

import math

import numpy as np
import pytest

from pih_drake.config import ConfigError
from pih_drake.params import ActionParams
from pih_drake.sim.outcome import DECIDERS
from pih_drake.sim.perturbation import GraspPerturbation, sample_perturbation
from pih_drake.sim.runner import REASONS, EpisodeRunner, load_sim_settings
from tests.fixed_model import fixed_runner

pytestmark = pytest.mark.drake

STRAIGHT = ActionParams(x_mm=0.0, theta_deg=0.0, phi_deg=0.0)


@pytest.fixture(scope="module")
def runner():
    """The fixed model (the weld, nothing drawn): these episodes test the cell's geometry."""
    return fixed_runner()


def test_unperturbed_centred_straight_insertion_succeeds(runner):
    r = runner.run(STRAIGHT, seed=0, perturbation=GraspPerturbation())
    assert r.success and r.reason == "inserted"
    # certain once it is past the early-success depth in straight motion (the default)
    assert r.depth_m >= runner.settings.early_success_depth_m
    assert r.lateral_m < 1e-4  # stays on the bore axis
    assert r.peak_force_N < 1.0  # nothing touched
    assert r.perturbation == GraspPerturbation()


@pytest.mark.parametrize("x_mm", [5.0, -5.0])
def test_gross_miss_fails_jammed_or_missed_without_tunnelling(runner, x_mm):
    r = runner.run(ActionParams(x_mm=x_mm, theta_deg=0.0), seed=1)
    assert not r.success
    assert r.reason in ("jammed", "missed")
    # the end face stayed in front of the entry face: it did not pass through the fitting
    assert r.depth_m < 0.2e-3
    assert r.max_penetration_m < 0.2e-3
    assert r.peak_force_N > 10.0  # it really was pushed against the fitting


def test_straight_insertion_fails_for_offsets_beyond_the_clearance(runner):
    # 0.49 mm down and 0.49 mm sideways (radial 0.69 mm against 0.4 mm clearance): the
    # fitting cannot move down or sideways and the square edges give no lead-in.
    r = runner.run(STRAIGHT, seed=0, perturbation=GraspPerturbation(-0.49, 0.49))
    assert not r.success and r.reason == "jammed"


def test_same_params_and_seed_give_identical_results_also_after_other_episodes(runner):
    p = ActionParams(x_mm=-1.7, theta_deg=10.0, phi_deg=0.0)
    first = runner.run(p, seed=5)
    again = runner.run(p, seed=5)
    runner.run(ActionParams(x_mm=5.0, theta_deg=0.0), seed=3)  # a jam in between
    runner.run(STRAIGHT, seed=8)
    later = runner.run(p, seed=5)
    assert first.outcome_key() == again.outcome_key() == later.outcome_key()
    # the runner's own draw is the default rule's: one sigma per axis
    assert first.perturbation == sample_perturbation(5) == sample_perturbation(5, 0.35, 0.35)
    other = runner.run(p, seed=6)
    assert other.perturbation != first.perturbation


def test_nonfinite_arm_command_is_a_sim_error_and_the_runner_stays_usable(runner):
    from pih_drake.trajectory import movements as T

    path = T.plan_insertion(STRAIGHT, runner.scenario, runner.timing)
    times, q = T.joint_path(path, runner.scenario)
    q = q.copy()
    q[len(q) // 2 :, 2] = np.nan  # the elbow command turns NaN halfway
    bad = runner.run_joint_path(STRAIGHT, 0, times, q)
    assert not bad.success and bad.reason == "sim_error"
    assert bad.message
    good = runner.run(STRAIGHT, seed=0, perturbation=GraspPerturbation())
    assert good.success


def test_results_are_complete_and_plain(runner):
    rs = [runner.run(STRAIGHT, 2), runner.run(ActionParams(x_mm=-5.0, theta_deg=0.0), 2)]
    for r in rs:
        assert r.reason in REASONS
        assert r.success == (r.reason == "inserted")
        assert r.decided_by in DECIDERS and r.decided_by  # simulated to an outcome: a rule
        assert r.sim_time_s > 0 and r.wall_time_s > 0
        assert r.peak_travel_m >= 0 and math.isfinite(r.depth_m)
        d = r.to_dict()
        assert d["x_mm"] == r.params.x_mm and "perturbation_dx_mm" in d
    from pih_drake.trajectory import movements as T

    miss = T.plan_insertion(rs[1].params, runner.scenario, runner.timing)
    assert rs[1].sim_time_s < miss.duration  # the jam stopped before the path's end


def test_unreachable_cell_reports_unreachable_without_simulating():
    import dataclasses as dc

    from pih_drake.cell.scenario import Pose, load_scenario

    sc = load_scenario()
    far = dc.replace(sc, poses=dc.replace(sc.poses, X_WH=Pose((1.5, 0.0, 0.2), (0.0, -90.0, 0.0))))
    r = EpisodeRunner(far).run(STRAIGHT, seed=0)
    assert r.reason == "unreachable" and not r.success
    assert "reach" in r.message and r.sim_time_s == 0.0


def test_sim_settings_reject_unknown_keys_and_bad_values(tmp_path):
    p = tmp_path / "sim.yaml"
    p.write_text("success_depth_m: 0.01\njam_timout_s: 0.1\n")
    with pytest.raises(ConfigError, match="jam_timout_s") as e:
        load_sim_settings(p)
    assert "\n" not in str(e.value)
    p.write_text("force_limit_N: -3\n")
    with pytest.raises(ConfigError, match="force_limit_N"):
        load_sim_settings(p)


def test_tilted_insertion_uses_the_fitting_compliance(runner):
    # Tip into the bore, rotate, push: the rotation lifts the fitting on its spring and the
    # pipe follows it in (a grid point that succeeded for 20/20 seeds in the scan).
    p = ActionParams(x_mm=-0.294, theta_deg=21.82, phi_deg=0.0)
    r = runner.run(p, seed=3)
    assert r.success, r
    assert r.peak_travel_m > 0.5e-3  # the fitting moved up
    straight_from_same_x = runner.run(ActionParams(x_mm=-0.294, theta_deg=0.0), seed=3)
    assert straight_from_same_x.peak_travel_m < r.peak_travel_m
