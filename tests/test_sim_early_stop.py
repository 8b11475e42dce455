"""The cheaper episode (default settings) against the full one: early success, skipped approach.

tests/data/early_stop_pairs.csv holds the four failures of benchmarks/bench_fidelity.py's 1260
pairs whose whole end face got farthest past the entry face (<= 0.055 mm; the early rule calls
a success at 0.5 mm), two successes, and an episode whose first contact lies off the x_H-z_H
section (the bore's sides), which a section-only start search skipped past; ``full_episode``
is their outcome with the whole episode simulated. They were selected under the earlier
perturbation rule, ``per_axis_mm`` (0.49 mm per axis), which is what displaces their pipes that
far: their episodes are run with it (``PAIR_RULE``), with today's contact.
"""

import csv
import dataclasses
from pathlib import Path

import pytest

from pih_drake.params import ActionParams

pytestmark = pytest.mark.drake

PAIRS = list(csv.DictReader((Path(__file__).parent / "data" / "early_stop_pairs.csv").open()))
#: The perturbation rule the pairs were selected under.
PAIR_RULE = "per_axis_mm"


def _pert(seed: int):
    from pih_drake.sim.perturbation import SIGMA_MM, sample_perturbation, truncation_mm

    return sample_perturbation(seed, SIGMA_MM, truncation_mm(PAIR_RULE, SIGMA_MM))


@pytest.fixture(scope="module")
def runners():
    from pih_drake.sim.runner import EpisodeRunner, load_sim_settings

    fast = load_sim_settings()
    assert fast.early_success_depth_m and fast.start_clearance_m  # the defaults use both
    full = dataclasses.replace(fast, early_success_depth_m=None, start_clearance_m=None)
    return EpisodeRunner(settings=fast), EpisodeRunner(settings=full)


@pytest.mark.parametrize("row", PAIRS, ids=[f"{r['full_episode']}-{r['seed']}" for r in PAIRS])
def test_early_stop_never_calls_a_failing_episode_a_success(runners, row):
    fast, full = runners
    p = ActionParams(*(float(row[k]) for k in ("x_mm", "theta_deg", "phi_deg", "y_mm")))
    seed = int(row["seed"])
    a, b = fast.run(p, seed, perturbation=_pert(seed)), full.run(p, seed, perturbation=_pert(seed))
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
    whole = EpisodeRunner(settings=dataclasses.replace(fast.settings, start_clearance_m=None))
    p, seed = ActionParams(-0.5882352941176467, 28.636363636363633, 0.0, 10.0), 900000160
    b = whole.run(p, seed)
    monkeypatch.setattr(
        InsertionPath, "first_contact_time", lambda self, *a, **k: b.first_contact_s + 0.05
    )
    a = fast.run(p, seed)
    assert a.start_time_s == 0.0
    assert a.outcome_key() == b.outcome_key()  # bit-identical to the whole approach simulated
