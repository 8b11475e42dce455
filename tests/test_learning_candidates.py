import numpy as np
import pytest

from pih_drake.learning import EliminationLearner, KDERepresentation, separated_best
from pih_drake.params import ParameterError, ParameterGrid


def test_best_skips_border_and_points_within_two_steps_in_x_and_theta():
    g = ParameterGrid.paper()
    mi = g.multi_index(np.arange(len(g)))
    # a smooth bump peaked at x index 10, theta index 10; phi irrelevant
    mean = np.exp(-0.02 * ((mi[:, 0] - 10) ** 2 + (mi[:, 1] - 10) ** 2)) - 0.001 * mi[:, 2]
    best = separated_best(g, mean, k=10)
    assert best.size == 10 and best[0] == g.flat_index([10, 10, 0])
    chosen = g.multi_index(best)
    for a in range(10):
        for b in range(a):
            d = np.abs(chosen[a, :2] - chosen[b, :2])
            assert np.any(d > 2), (chosen[a], chosen[b])
    assert not np.any(g.on_border(("x_mm", "theta_deg"))[best])
    # means are non-increasing
    assert np.all(np.diff(mean[best]) <= 0)


def test_best_never_picks_the_border_even_if_it_is_highest():
    g = ParameterGrid.paper()
    mean = np.zeros(len(g))
    mean[g.flat_index([0, 5, 2])] = 1.0  # x border
    mean[g.flat_index([5, 22, 2])] = 0.9  # theta border
    mean[g.flat_index([5, 5, 4])] = 0.8  # phi border is allowed
    assert separated_best(g, mean, k=1)[0] == g.flat_index([5, 5, 4])


def test_best_separation_zero_allows_neighbours_and_ties_prefer_narrow_intervals():
    g = ParameterGrid.paper()
    mean = np.zeros(len(g))
    a, b = g.flat_index([5, 5, 1]), g.flat_index([5, 6, 1])
    mean[[a, b]] = 1.0
    hw = np.ones(len(g))
    hw[b] = 0.1
    assert separated_best(g, mean, hw, k=2, separation=0).tolist() == [b, a]
    assert separated_best(g, mean, hw, k=2).tolist()[0] == b
    with pytest.raises(ParameterError, match="k must be an integer >= 1"):
        separated_best(g, mean, k=0)


def test_learner_best_uses_the_rule():
    g = ParameterGrid.paper()
    learner = EliminationLearner(g, KDERepresentation(), rng=0)
    learner.tell(g.flat_index([10, 10, 2]), True)
    assert learner.best(k=3)[0] == g.flat_index([10, 10, 2])
