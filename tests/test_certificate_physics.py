"""investigations.certificate_physics: a run's certificate as fidelity pairs (no simulation)."""

from pathlib import Path

import pytest

from investigations import certificate_physics as cp

ROOT = Path(__file__).resolve().parents[1]


def test_the_chosen_sets_resampling_episodes_of_the_paper_run_are_its_certificate():
    chosen, pairs = cp.chosen_episodes(ROOT / "docs" / "runs" / "paper")
    assert chosen["index"] == 1585
    assert len(pairs) == 408 and all(p["logged"] for p in pairs)  # 408 of 408, certified
    (point,) = {(p["x_mm"], p["theta_deg"], p["phi_deg"]) for p in pairs}
    assert point == pytest.approx((-1.1764705882, 24.5454545454, 0.0))
    assert len({p["seed"] for p in pairs}) == 408  # fresh episodes, one seed each


def test_a_run_of_other_physics_is_refused():
    # a run of the first releases' defaults: the wider per_axis_mm perturbation
    with pytest.raises(SystemExit, match="not a run of the simulator's defaults"):
        cp.chosen_episodes(ROOT / "tests" / "data" / "old_paper_run")
