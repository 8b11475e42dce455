import numpy as np
import pytest

from pih_drake.learning import (
    EliminationLearner,
    KDERepresentation,
    NaiveSampling,
    WilsonRepresentation,
    consideration_mask,
    learner_from_state,
    load_learner,
)
from pih_drake.learning.adaptive import AdaptiveKDERepresentation
from pih_drake.learning.binomial import wilson_interval
from pih_drake.learning.history import figure4_metrics, rolling_success
from pih_drake.learning.wilson_kde import WilsonKDERepresentation
from pih_drake.params import GridAxis, ParameterError, ParameterGrid
from pih_drake.sim.surrogate import SurrogateSimulator, full_points


def line_grid(n=5):
    return ParameterGrid((GridAxis("x_mm", -1, 1, n),))


def test_exclusion_uses_best_mean_lower_bound_and_keeps_touching_intervals():
    mean = np.array([0.9, 0.6, 0.5, 0.3, 0.89])
    hw = np.array([0.1, 0.2, 0.29, 0.49, 0.0])
    # best = 0 (lower bound 0.8): 1 reaches 0.8 exactly, 2 reaches 0.79 -> excluded
    assert consideration_mask(mean, hw).tolist() == [True, True, False, False, True]


def test_ties_in_mean_take_the_most_certain_point_as_best():
    mean = np.array([0.8, 0.8, 0.55])
    hw = np.array([0.3, 0.1, 0.2])  # best must be 1 (lower 0.7), so point 2 (0.75) stays
    assert consideration_mask(mean, hw).tolist() == [True, True, True]
    hw2 = np.array([0.3, 0.05, 0.2])  # lower 0.75 -> point 2 (upper 0.75) stays, touching
    assert consideration_mask(mean, hw2).tolist() == [True, True, True]
    hw3 = np.array([0.3, 0.0, 0.2])
    assert consideration_mask(mean, hw3).tolist() == [True, True, False]


def test_when_all_but_the_best_are_excluded_and_widths_are_zero_ask_returns_the_best():
    g = line_grid()
    rep = KDERepresentation(bandwidth=(0.01,)).bind(g)  # no smoothing between points
    learner = EliminationLearner(g, rep, rng=0)
    learner.tell([0, 1, 2, 3, 4], [False, False, True, False, False])
    mean, hw = learner.estimate()
    assert np.all(hw == 0.0)
    assert learner.candidates().tolist() == [2]
    assert {learner.ask() for _ in range(20)} == {2}
    three = learner.ask(3)
    assert three[0] == 2 and len(set(three.tolist())) == 3


def test_excluded_points_are_rejudged_every_iteration():
    g = line_grid(3)
    learner = EliminationLearner(g, WilsonRepresentation(), rng=0)
    learner.tell([0] * 20 + [1] * 20, [True] * 20 + [False] * 20)
    assert 1 not in learner.candidates()
    learner.tell([0] * 40, [False] * 40)  # point 0 turns out bad after all
    assert 1 in learner.candidates()


def test_local_selection_is_proportional_to_interval_width():
    g = line_grid(4)
    learner = EliminationLearner(g, WilsonRepresentation(), rng=np.random.default_rng(5))
    learner.tell(
        [0] * 2 + [1] * 8 + [2] * 30,
        [True, False] + [True] * 4 + [False] * 4 + [True] * 15 + [False] * 15,
    )
    mean, hw = learner.estimate()
    assert learner.candidates().tolist() == [0, 1, 2, 3]
    draws = np.array([learner.ask() for _ in range(20000)])
    freq = np.bincount(draws, minlength=4) / draws.size
    np.testing.assert_allclose(freq, hw / hw.sum(), atol=0.012)


def test_ask_n_returns_distinct_points_weighted_without_replacement():
    g = ParameterGrid.paper()
    learner = EliminationLearner(g, KDERepresentation(), rng=1)
    idx = learner.ask(8)
    assert idx.shape == (8,) and len(set(idx.tolist())) == 8
    # the heavier of two points is drawn first more often
    g2 = line_grid(2)
    l2 = EliminationLearner(g2, WilsonRepresentation(), rng=2)
    l2.tell([1] * 10, [True] * 5 + [False] * 5)  # point 0 unexplored: width 0.5 > point 1
    first = [l2.ask(2)[0] for _ in range(4000)]
    w = l2.estimate()[1]
    assert np.mean(np.array(first) == 0) == pytest.approx(w[0] / w.sum(), abs=0.03)


def test_ask_more_than_in_consideration_fills_up_with_the_highest_upper_bounds():
    g = line_grid(5)
    learner = EliminationLearner(g, KDERepresentation(bandwidth=(0.01,)), rng=0)
    learner.tell([0, 1, 2, 3, 4] * 3, [False, False, True, False, False] * 3)
    learner.tell([1], [True])  # point 1: 1 of 4, upper bound highest among the excluded
    assert learner.candidates().tolist() == [2]
    got = learner.ask(2).tolist()
    assert got == [2, 1]
    with pytest.raises(ParameterError, match=r"n must be an integer in \[1, 5\]"):
        learner.ask(6)


def test_batched_tell_equals_one_by_one_and_history_records_each_iteration():
    g = ParameterGrid.paper()
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(g), 40)
    out = rng.random(40) < 0.5
    a = EliminationLearner(g, KDERepresentation(), rng=0)
    b = EliminationLearner(g, KDERepresentation(), rng=0)
    a.tell(idx, out)
    for i, o in zip(idx, out):
        b.tell(int(i), bool(o))
    assert np.array_equal(a.estimate()[0], b.estimate()[0])
    assert np.array_equal(a.history.n_candidates, b.history.n_candidates)
    assert a.history.index.tolist() == idx.tolist()
    assert a.history.outcome.tolist() == out.tolist()
    assert a.history.n_candidates[0] == len(g)  # nothing excluded before any outcome


def test_rolling_success_averages_the_last_window():
    o = np.array([1, 0, 1, 1, 0, 0, 1], dtype=bool)
    np.testing.assert_allclose(rolling_success(o, 3), [1, 0.5, 2 / 3, 2 / 3, 2 / 3, 1 / 3, 1 / 3])


def _drive(learner, sim_points, surrogate, start, iters):
    """Run iterations with episode seed = iteration number; return the asked indices."""
    asked = []
    for it in range(start, start + iters):
        i = learner.ask()
        asked.append(i)
        learner.tell(i, surrogate.simulate(sim_points[i], seed=it))
    return asked


@pytest.mark.parametrize(
    "rep",
    [
        KDERepresentation,
        WilsonRepresentation,
        lambda: KDERepresentation(interval="wilson"),
        WilsonKDERepresentation,
        lambda: AdaptiveKDERepresentation(scales=(0.5, 1.0)),
    ],
    ids=["kde", "wilson", "kde-wilson-interval", "wilson-kde", "adaptive-kde"],
)
def test_seeded_runs_are_identical_and_save_load_continues_identically(rep, tmp_path):
    g = ParameterGrid.paper()
    s = SurrogateSimulator()
    pts = full_points(g)
    a = EliminationLearner(g, rep(), rng=np.random.default_rng(7))
    b = EliminationLearner(g, rep(), rng=np.random.default_rng(7))
    assert _drive(a, pts, s, 0, 150) == _drive(b, pts, s, 0, 150)
    path = a.save(tmp_path / "state.npz")
    c = EliminationLearner.load(path)
    assert c.representation.config() == a.representation.config()
    np.testing.assert_array_equal(c.estimate()[0], a.estimate()[0])
    assert _drive(a, pts, s, 150, 150) == _drive(c, pts, s, 150, 150)
    np.testing.assert_array_equal(a.estimate()[1], c.estimate()[1])
    np.testing.assert_array_equal(a.history.n_candidates, c.history.n_candidates)
    assert a.ask(5).tolist() == c.ask(5).tolist()
    d = EliminationLearner(g, rep(), rng=np.random.default_rng(8))
    assert _drive(d, pts, s, 0, 150) != _drive(b, pts, s, 150, 150)


def test_load_rejects_a_foreign_state():
    learner = EliminationLearner(line_grid(), WilsonRepresentation(), rng=0)
    st = learner.state_dict()
    st["meta"]["format"] = "something/else"
    with pytest.raises(ParameterError, match="unknown learner state format"):
        EliminationLearner.from_state(st)


def test_naive_sampling_saves_in_the_learners_format_and_continues_identically(tmp_path):
    g = ParameterGrid.paper()
    s = SurrogateSimulator()
    pts = full_points(g)
    a = NaiveSampling(g, rng=5)
    _drive(a, pts, s, 0, 100)
    c = load_learner(a.save(tmp_path / "naive.npz"))
    assert type(c) is NaiveSampling and c.representation.config() == {"kind": "naive", "z": 1.96}
    assert _drive(a, pts, s, 100, 50) == _drive(c, pts, s, 100, 50)
    np.testing.assert_array_equal(a.estimate()[1], c.estimate()[1])
    with pytest.raises(ParameterError, match="the saved state is a NaiveSampling"):
        EliminationLearner.load(tmp_path / "naive.npz")


def test_a_state_saved_with_the_earlier_kind_names_loads():
    learner = NaiveSampling(line_grid(), rng=0)
    st = learner.state_dict()
    st["meta"]["representation"]["kind"] = "normal"  # written before the names agreed
    assert learner_from_state(st).representation.config()["kind"] == "naive"


def test_naive_sampling_visits_every_point_once_per_sweep():
    g = line_grid(7)
    ns = NaiveSampling(g, rng=3)
    first = [ns.ask() for _ in range(7)]
    ns.tell(first, [True] * 7)
    second = ns.ask(7)
    assert sorted(first) == list(range(7)) and sorted(second.tolist()) == list(range(7))
    ns.tell([3], [True])
    assert ns.best(k=1, separation=0).tolist() == [3]  # most evidence among the ties
    mean, hw = ns.estimate()
    assert np.all(mean == 1.0) and np.all(hw == 0.0)
    assert ns.history.n_candidates.tolist() == [7] * 8


def test_figure4_metrics_report_first_crossings():
    g = line_grid(3)
    learner = EliminationLearner(g, WilsonRepresentation(), rng=0)
    learner.tell([0] * 300, [False] * 100 + [True] * 200)
    m = figure4_metrics(learner.history, window=150)
    assert m["to_80"] == 220 and m["to_90"] == 235 and m["to_lt_2000"] == 1
    mean, hw = wilson_interval(300, 200)
    assert learner.estimate()[0][0] == pytest.approx(float(mean))
