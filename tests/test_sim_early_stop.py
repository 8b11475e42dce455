"""The cheaper episode (default settings) against the full one: early success, skipped approach.

tests/data/early_stop_pairs.csv holds, for each of two selections, the four failures of
benchmarks/bench_fidelity.py's 1260 pairs whose whole end face got farthest past the entry face
(the early rule calls a success at 0.5 mm): those of the first set under the earlier
perturbation rule, ``per_axis_mm`` (0.49 mm per axis; <= 0.055 mm with the 0.1 mm margins of
then), with two successes and an episode whose first contact lies off the x_H-z_H section (the
bore's sides), which a section-only start search skipped past; and those of today's set at
today's defaults (``per_axis_sigma``; 0.154, 0.032, 0.025, 0.025 mm: `python -m
benchmarks.bench_fidelity early-check`). ``rule`` is the perturbation rule a pair's episodes
are run with, with today's contact; ``full_episode`` is their outcome with the whole episode
simulated.
"""

import csv
import dataclasses
from pathlib import Path

import pytest

from pih_drake.params import ActionParams
from tests.fixed_model import fixed_setup

pytestmark = pytest.mark.drake

PAIRS = list(csv.DictReader((Path(__file__).parent / "data" / "early_stop_pairs.csv").open()))


def _pert(seed: int, rule: str):
    """The grasp perturbation of ``seed`` under the perturbation rule the pair was selected
    with."""
    from pih_drake.sim.perturbation import SIGMA_MM, sample_perturbation, truncation_mm

    return sample_perturbation(seed, SIGMA_MM, truncation_mm(rule, SIGMA_MM))


@pytest.fixture(scope="module")
def runners():
    from pih_drake.sim.runner import EpisodeRunner

    # the fixed model the pairs were made on (the weld, nothing drawn)
    scenario, fast = fixed_setup()
    assert fast.early_success_depth_m and fast.start_clearance_m  # the defaults use both
    # no wall-time limit: on a busy machine a whole episode may take longer than max_wall_s
    fast = dataclasses.replace(fast, max_wall_s=3600.0)
    full = dataclasses.replace(
        fast, early_success_depth_m=None, deep_success_depth_m=None, start_clearance_m=None
    )
    return EpisodeRunner(scenario, fast), EpisodeRunner(scenario, full)


@pytest.mark.parametrize(
    "row", PAIRS, ids=[f"{r['full_episode']}-{r['seed']}-{r['rule']}" for r in PAIRS]
)
def test_early_stop_never_calls_a_failing_episode_a_success(runners, row):
    fast, full = runners
    p = ActionParams(*(float(row[k]) for k in ("x_mm", "theta_deg", "phi_deg", "y_mm")))
    seed = int(row["seed"])
    pert = _pert(seed, row["rule"])
    a, b = fast.run(p, seed, perturbation=pert), full.run(p, seed, perturbation=pert)
    assert b.reason == row["full_episode"]
    assert a.success == b.success and a.reason == b.reason
    # the skipped approach ended before the whole episode's first contact, without a restart
    assert 0 < a.start_time_s < b.first_contact_s
    # (started on the commanded path, not lagging it by the PD's few micrometres: the first
    # contact may come a step or two apart)
    assert a.first_contact_s == pytest.approx(b.first_contact_s, abs=0.0041)
    if a.success:
        # stopped early, the end face short of the success depth
        assert a.sim_time_s < b.sim_time_s
        assert a.depth_m < fast.settings.success_depth_m


def test_a_start_found_in_contact_is_simulated_again_from_the_start(runners, monkeypatch):
    # The safety net of the skipped approach: a start search that overshoots into contact
    # (injected here) is caught at the first step, and the whole approach is simulated.
    from pih_drake.sim.runner import EpisodeRunner
    from pih_drake.trajectory.movements import InsertionPath

    fast, _ = runners
    whole = EpisodeRunner(fast.scenario, dataclasses.replace(fast.settings, start_clearance_m=None))
    p, seed = ActionParams(-0.5882352941176467, 28.636363636363633, 0.0, 10.0), 900000160
    b = whole.run(p, seed)
    monkeypatch.setattr(
        InsertionPath, "first_contact_time", lambda self, *a, **k: b.first_contact_s + 0.05
    )
    a = fast.run(p, seed)
    assert a.start_time_s == 0.0
    assert a.outcome_key() == b.outcome_key()  # bit-identical to the whole approach simulated


TILTED = ActionParams(-0.5882352941176472, 28.636363636363637, 0.0, 10.0)


@pytest.fixture(scope="module")
def rule_runners(runners):
    """Runners that watch both early rules (stopping at the success depth), that stop at the
    calm rule alone and at the early rule alone."""
    from pih_drake.sim.runner import EpisodeRunner

    fast = runners[0].settings
    assert fast.deep_success_depth_m == 0.001  # the default has the calm rule on
    watch = dataclasses.replace(fast, early_rules_stop=False)
    calm = dataclasses.replace(fast, early_success_depth_m=None)
    early = dataclasses.replace(fast, deep_success_depth_m=None)
    scenario = runners[0].scenario
    return tuple(EpisodeRunner(scenario, s) for s in (watch, calm, early))


def test_each_success_names_its_rule_and_a_watched_rule_fires_where_it_would_stop(
    runners, rule_runners
):
    fast, _ = runners
    a, w, c, e = (r.run(TILTED, 0) for r in (fast, *rule_runners))
    assert a.success and w.success and c.success and e.success
    got = (a.decided_by, w.decided_by, c.decided_by, e.decided_by)
    assert got == ("deep_calm", "success_depth", "deep_calm", "early_rim")
    # the same physics up to each stop: the watched rules held on the steps the others stopped
    assert w.early_rule_s == pytest.approx(e.sim_time_s, abs=1e-9) == e.early_rule_s
    assert w.deep_rule_s == pytest.approx(c.sim_time_s, abs=1e-9) == c.deep_rule_s
    # the default stops at the first rule to hold: here the calm one, before the rim is in
    assert a.sim_time_s == c.sim_time_s < e.sim_time_s
    assert c.sim_time_s < w.sim_time_s and w.depth_m >= fast.settings.success_depth_m


def test_watched_rules_stay_silent_on_a_wedged_failure(rule_runners):
    watch = rule_runners[0]
    row = next(r for r in PAIRS if r["full_episode"] == "excessive_force")  # 0.055 mm deep
    p = ActionParams(*(float(row[k]) for k in ("x_mm", "theta_deg", "phi_deg", "y_mm")))
    r = watch.run(p, int(row["seed"]), perturbation=_pert(int(row["seed"]), row["rule"]))
    assert r.reason == row["full_episode"]
    assert r.early_rule_s != r.early_rule_s and r.deep_rule_s != r.deep_rule_s  # NaN: never
    assert r.decided_by in ("force_stop", "jam_lag", "path_end")
