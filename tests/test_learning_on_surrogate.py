"""The learner against the analytic surrogate: the paper's qualitative results."""

import numpy as np
import pytest

from pih_drake.learning import (
    EliminationLearner,
    KDERepresentation,
    WilsonRepresentation,
    figure4_metrics,
)
from pih_drake.params import ParameterGrid
from pih_drake.sim.surrogate import SurrogateSimulator, full_points

BUDGET = 3000


def run(rep, seed, iters=BUDGET):
    g = ParameterGrid.paper()
    s = SurrogateSimulator()
    pts = full_points(g)
    learner = EliminationLearner(g, rep, rng=np.random.default_rng(seed))
    uv = s.sample_perturbation(np.random.default_rng(seed + 100), iters)
    for it in range(iters):
        i = learner.ask()
        learner.tell(i, bool(s.success(pts[i : i + 1], uv[it, :1], uv[it, 1:])[0]))
    return learner


@pytest.fixture(scope="module")
def truth():
    return SurrogateSimulator().true_probability_on_grid(ParameterGrid.paper())


@pytest.mark.parametrize("seed", [0, 1])
def test_kde_reaches_90_percent_rolling_success_well_before_wilson(seed, truth):
    kde = run(KDERepresentation(bandwidth=(0.20, 0.93, 8.18)), seed)
    ws = run(WilsonRepresentation(), seed)
    mk, mw = figure4_metrics(kde.history), figure4_metrics(ws.history)
    assert mk["to_90"] is not None and mk["to_90"] < BUDGET / 2
    assert mw["to_90"] is None  # Wilson has not got there within the same budget
    assert mk["to_lt_2000"] < 800 and (mw["to_lt_2000"] is None or mw["to_lt_2000"] > 2000)
    assert truth[kde.best(k=10)[0]] >= 0.99
    assert np.all(truth[kde.best(k=10)] >= 0.95)
    # the final candidate set is a fraction of the grid and mostly good
    cand = kde.candidates()
    assert cand.size < 1000 and np.median(truth[cand]) > 0.95
