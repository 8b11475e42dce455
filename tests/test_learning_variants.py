"""Beyond the paper: Wilson-score KDE, ICI adaptive bandwidth, batch-aware selection,
online CV bandwidth."""

import copy

import numpy as np
import pytest

from pih_drake.learning import (
    EliminationLearner,
    KDERepresentation,
    WilsonRepresentation,
)
from pih_drake.learning.adaptive import AdaptiveKDERepresentation, ici_select
from pih_drake.learning.batch import BatchAwareLearner, _Fantasy
from pih_drake.learning.kde import kernel_column
from pih_drake.learning.online_cv import OnlineCVLearner
from pih_drake.learning.wilson_kde import WilsonKDERepresentation, effective_count
from pih_drake.params import GridAxis, ParameterError, ParameterGrid


def grid3():
    return ParameterGrid(
        (GridAxis("x_mm", -2, 2, 9), GridAxis("theta_deg", 0, 12, 7), GridAxis("phi_deg", 0, 45, 4))
    )


def drive(learner, truth, sim, steps):
    """``steps`` ask/tell rounds; outcome Bernoulli(truth[i]) drawn from Generator ``sim``."""
    for _ in range(steps):
        i = learner.ask()
        learner.tell(i, bool(sim.random() < truth[i]))
    return learner


#: The kernel representations beyond the paper, at a bandwidth that pools on grid3.
KERNEL_VARIANTS = [
    lambda: WilsonKDERepresentation(bandwidth=(0.6, 2.5, 12.0)),
    lambda: AdaptiveKDERepresentation(bandwidth=(0.6, 2.5, 12.0)),
]


def random_data(grid, n, seed, p=0.6):
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(grid), n)
    return idx, rng.random(n) < p


def direct_wilson_kde(grid, idx, out, h, z=1.96):
    """O(G n) sums with the normalised-free Gaussian kernel, then the textbook Wilson
    score interval (Agresti & Coull) at p = S/E and n = E^2/Q."""
    x = grid.points
    xs = x[idx]
    o = np.asarray(out, dtype=float)
    mean = np.empty(len(grid))
    hw = np.empty(len(grid))
    for g in range(len(grid)):
        k = np.exp(-0.5 * np.sum(((x[g] - xs) / h) ** 2, axis=1))
        E, S, Q = k.sum(), k @ o, (k * k).sum()
        n = E * E / Q
        p = S / E
        mean[g] = (p + z * z / (2 * n)) / (1 + z * z / n)
        hw[g] = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return mean, hw


def test_wilson_kde_matches_direct_evaluation_to_1e12():
    g = grid3()
    h = np.array([0.6, 2.5, 12.0])
    idx, out = random_data(g, 200, 1)
    rep = WilsonKDERepresentation(bandwidth=tuple(h)).bind(g)
    rep.update(idx, out)
    m, w = rep.estimate()
    dm, dw = direct_wilson_kde(g, idx, out, h)
    np.testing.assert_allclose(m, dm, atol=1e-12, rtol=0)
    np.testing.assert_allclose(w, dw, atol=1e-12, rtol=0)


@pytest.mark.parametrize("rule", ["kish", "k0"])
def test_tiny_bandwidth_gives_exactly_the_per_point_wilson_interval(rule):
    g = grid3()
    idx, out = random_data(g, 400, 2)
    rep = WilsonKDERepresentation(bandwidth=(1e-3, 1e-3, 1e-3), n_eff=rule).bind(g)
    ws = WilsonRepresentation().bind(g)
    rep.update(idx, out)
    ws.update(idx, out)
    for a, b in zip(rep.estimate(), ws.estimate()):
        np.testing.assert_allclose(a, b, atol=1e-14, rtol=0)


def test_kish_count_is_the_number_of_samples_when_they_share_one_point():
    g = grid3()
    rep = WilsonKDERepresentation(bandwidth=(0.8, 3.0, 15.0)).bind(g)
    rep.update([17] * 12, [True] * 12)
    n_eff = rep.effective_count()
    reached = rep.kernel_sums[0] > 1e-300
    np.testing.assert_allclose(n_eff[reached], 12.0, rtol=1e-9)
    # the other rules: sum of weights (k0) and the asymptotic 2^(D/2) E of eq. 8
    E = rep.kernel_sums[0]
    assert np.allclose(effective_count(E, None, 3, "k0"), E)
    assert np.allclose(effective_count(E, None, 3, "asymptotic"), 2**1.5 * E)
    with pytest.raises(ParameterError, match="n_eff"):
        WilsonKDERepresentation(n_eff="bogus")


def test_all_agreeing_neighbours_keep_a_nonzero_width_unlike_the_paper_interval():
    g = grid3()
    idx = np.arange(len(g))
    paper = KDERepresentation(bandwidth=(0.6, 2.5, 12.0)).bind(g)
    wk = WilsonKDERepresentation(bandwidth=(0.6, 2.5, 12.0)).bind(g)
    for rep in (paper, wk):
        rep.update(idx, np.ones(idx.size, dtype=bool))
    assert np.all(paper.estimate()[1] == 0.0)
    m, w = wk.estimate()
    assert np.all(w > 0.01) and np.all(m < 1.0) and np.all(m + w <= 1.0 + 1e-12)
    # no data: the interval [0, 1]
    empty = WilsonKDERepresentation().bind(g)
    assert np.all(empty.estimate()[0] == 0.5) and np.all(empty.estimate()[1] == 0.5)


@pytest.mark.parametrize("make", KERNEL_VARIANTS)
def test_incremental_updates_equal_one_batch_fit(make):
    g = grid3()
    idx, out = random_data(g, 300, 3)
    inc, bat = make().bind(g), make().bind(g)
    for i, o in zip(idx, out):
        inc.update(int(i), bool(o))
    bat.fit(idx, out)
    for a, b in zip(inc.estimate(), bat.estimate()):
        np.testing.assert_allclose(a, b, atol=1e-12, rtol=0)
    for k, v in inc.state_arrays().items():
        np.testing.assert_allclose(v, bat.state_arrays()[k], atol=1e-10, rtol=1e-12)


def test_ici_takes_the_widest_level_whose_running_intersection_is_not_empty():
    # point 0: all consistent -> level 2; point 1: level 1 leaves level 0's interval -> 0;
    # point 2: level 2 inconsistent with the intersection of 0 and 1 -> 1
    means = np.array([[0.5, 0.5, 0.5], [0.55, 0.9, 0.6], [0.52, 0.9, 0.9]])
    hws = np.array([[0.3, 0.1, 0.2], [0.1, 0.05, 0.1], [0.05, 0.02, 0.05]])
    assert ici_select(means, hws).tolist() == [2, 0, 1]


def test_adaptive_bandwidth_is_wide_on_a_plateau_and_narrow_at_a_cliff():
    g = ParameterGrid((GridAxis("x_mm", -5, 5, 35), GridAxis("theta_deg", 0, 30, 23)))
    mi = g.multi_index(np.arange(len(g)))
    truth = np.where(mi[:, 0] < 17, 0.98, 0.02)  # a cliff between x index 16 and 17
    rng = np.random.default_rng(4)
    idx = np.repeat(np.arange(len(g)), 30)
    out = rng.random(idx.size) < truth[idx]
    rep = AdaptiveKDERepresentation(bandwidth=(0.2, 0.93)).bind(g)
    rep.fit(idx, out)
    level = rep.selected_level().reshape(g.shape)
    far = np.r_[0:10, 25:35]
    assert level[far].mean() > 2.5  # mostly the widest of 4 levels
    assert level[15:19].mean() < 1.5  # next to the cliff: narrow
    m, _ = rep.estimate()
    m = m.reshape(g.shape)
    # the fixed wide kernel smears the cliff; the adaptive one keeps it sharp
    wide = WilsonKDERepresentation(bandwidth=(0.8, 3.72)).bind(g)
    wide.fit(idx, out)
    mw = wide.estimate()[0].reshape(g.shape)
    assert np.abs(m[16] - 0.98).max() < np.abs(mw[16] - 0.98).max()


def test_adaptive_with_one_scale_is_the_wilson_kde():
    g = grid3()
    idx, out = random_data(g, 150, 5)
    a = AdaptiveKDERepresentation(bandwidth=(0.6, 2.5, 12.0), scales=(1.0,)).bind(g)
    w = WilsonKDERepresentation(bandwidth=(0.6, 2.5, 12.0)).bind(g)
    a.update(idx, out)
    w.update(idx, out)
    for x, y in zip(a.estimate(), w.estimate()):
        np.testing.assert_array_equal(x, y)
    with pytest.raises(ParameterError, match="scales"):
        AdaptiveKDERepresentation(scales=(2.0, 1.0))


@pytest.mark.parametrize("make", KERNEL_VARIANTS)
def test_seeded_learning_runs_are_identical_and_state_round_trips(make):
    g = grid3()
    truth = np.linspace(0.1, 0.99, len(g))

    a = drive(EliminationLearner(g, make(), rng=7), truth, np.random.default_rng(1), 200)
    b = drive(EliminationLearner(g, make(), rng=7), truth, np.random.default_rng(1), 200)
    assert np.array_equal(a.history.index, b.history.index)
    # state arrays round trip: a copy continues exactly like the original
    rep = make().bind(g)
    rep.load_state_arrays(a.representation.state_arrays())
    for x, y in zip(rep.estimate(), a.estimate()):
        np.testing.assert_array_equal(x, y)
    rep.update(3, True)
    a.representation.update(3, True)
    for x, y in zip(rep.estimate(), a.estimate()):
        np.testing.assert_array_equal(x, y)


def _trained(rep, grid, n=300, seed=2):
    learner = BatchAwareLearner(grid, rep, rng=seed)
    idx, out = random_data(grid, n, seed, p=0.7)
    learner.tell(idx, out)
    return learner


def test_fantasy_widths_equal_a_mean_preserving_update_of_the_paper_kde():
    g = grid3()
    learner = _trained(KDERepresentation(bandwidth=(0.6, 2.5, 12.0)), g)
    rep = learner.representation
    cand = np.arange(len(g))
    f = _Fantasy(rep, cand)
    f.add(40)
    # the paper interval after one more sample at 40 with the current mean everywhere
    E, S = rep.kernel_sums
    col = kernel_column(rep.tables, np.unravel_index(40, g.shape))
    mu = np.clip(S / E, 0, 1)
    hw = 1.96 * np.sqrt(mu * (1 - mu) / (2**1.5 * (E + col)))
    np.testing.assert_allclose(f.hw, np.minimum(hw, 1.0), atol=1e-12, rtol=0)


def test_fantasy_widths_equal_a_mean_preserving_wilson_kde_update_within_the_guards():
    g = grid3()
    learner = _trained(WilsonKDERepresentation(bandwidth=(0.6, 2.5, 12.0)), g)
    rep = learner.representation
    f = _Fantasy(rep, np.arange(len(g)))
    f.add(40)
    E, S = rep.kernel_sums
    col = kernel_column(rep.tables, np.unravel_index(40, g.shape))
    Q = rep.state_arrays()["Q"]
    z = 1.96
    mu = S / E
    n_new = np.minimum((E + col) ** 2 / (Q + col**2), E * E / Q + col)
    # textbook Wilson half-width at n_new, capped at the current width
    hw = z / (1 + z * z / n_new) * np.sqrt(mu * (1 - mu) / n_new + z * z / (4 * n_new**2))
    old = rep.estimate()[1]
    np.testing.assert_allclose(f.hw, np.minimum(hw, old), atol=1e-12, rtol=0)
    assert np.sum(f.hw < old - 1e-6) > 10  # the neighbourhood of the pick got narrower


@pytest.mark.parametrize("scales", [(0.5, 1.0, 2.0, 4.0), (0.25, 0.5, 1.0), (1.0, 2.0)])
def test_fantasy_of_an_adaptive_ladder_uses_its_level_at_the_base_bandwidth(scales):
    g = grid3()
    h = (0.6, 2.5, 12.0)
    learner = _trained(AdaptiveKDERepresentation(bandwidth=h, scales=scales), g)
    f = _Fantasy(learner.representation, np.arange(len(g)))
    assert f.kernel.bandwidth == h


@pytest.mark.parametrize(
    "make",
    [
        lambda: KDERepresentation(bandwidth=(0.6, 2.5, 12.0)),
        lambda: WilsonKDERepresentation(bandwidth=(0.6, 2.5, 12.0)),
        lambda: AdaptiveKDERepresentation(bandwidth=(0.6, 2.5, 12.0)),
        lambda: WilsonRepresentation(),
    ],
)
def test_batch_aware_ask_gives_distinct_candidates_and_batch_of_one_is_the_paper_rule(make):
    g = ParameterGrid.paper()
    rng = np.random.default_rng(3)
    idx = rng.integers(0, len(g), 400)
    out = rng.random(400) < 0.5
    aware = BatchAwareLearner(g, make(), rng=1)
    aware.tell(idx, out)
    cand = set(aware.candidates().tolist())

    for _ in range(20):
        a = aware.ask(8)
        assert len(set(a.tolist())) == 8 and set(a.tolist()) <= cand
    # a batch of one is the paper's selection, draw for draw
    a1 = BatchAwareLearner(g, make(), rng=5)
    p1 = EliminationLearner(g, make(), rng=5)
    a1.tell(idx, out)
    p1.tell(idx, out)
    assert [a1.ask() for _ in range(5)] == [p1.ask() for _ in range(5)]


@pytest.mark.parametrize(
    "make",
    [
        lambda: WilsonKDERepresentation(bandwidth=(0.6, 2.5, 12.0), n_eff="k0"),
        lambda: AdaptiveKDERepresentation(bandwidth=(0.6, 2.5, 12.0), scales=(0.5, 1.0)),
    ],
)
def test_config_rebuilds_the_same_representation(make):
    g = grid3()
    idx, out = random_data(g, 120, 6)
    a = make().bind(g)
    a.update(idx, out)
    cfg = a.config()
    kind = cfg.pop("kind")
    assert kind == a.kind
    b = type(a)(**cfg).bind(g)
    b.load_state_arrays(a.state_arrays())
    for x, y in zip(a.estimate(), b.estimate()):
        np.testing.assert_array_equal(x, y)


def _run_cv(seed=0, steps=260, first=60):
    g = grid3()
    truth = np.where(g.multi_index(np.arange(len(g)))[:, 0] < 4, 0.95, 0.1)
    learner = OnlineCVLearner(
        g, KDERepresentation(bandwidth=(0.5, 2.0, 15.0)), rng=seed, first=first
    )
    return drive(learner, truth, np.random.default_rng(seed + 100), steps)


def test_online_cv_reselects_on_a_doubling_schedule_and_refits_on_all_data():
    learner = _run_cv()
    assert [n for n, _ in learner.bandwidth_history] == [60, 120, 240]
    n_last, h = learner.bandwidth_history[-1]
    # the representation is the one a fresh KDE with that bandwidth gives on all the data
    ref = KDERepresentation(bandwidth=h).bind(learner.grid)
    ref.fit(learner.history.index, learner.history.outcome)
    assert learner.representation.bandwidth == tuple(h)
    for x, y in zip(learner.estimate(), ref.estimate()):
        np.testing.assert_allclose(x, y, atol=1e-9, rtol=0)
    # the CV moved the bandwidth away from the start on at least one axis
    assert any(abs(a - b) > 1e-6 for a, b in zip(h, (0.5, 2.0, 15.0)))


def test_online_cv_runs_are_seeded_and_need_a_bandwidth():
    a, b = _run_cv(seed=3), _run_cv(seed=3)
    assert np.array_equal(a.history.index, b.history.index)
    assert a.bandwidth_history == b.bandwidth_history
    with pytest.raises(ParameterError, match="bandwidth"):
        OnlineCVLearner(grid3(), WilsonRepresentation())


def test_online_cv_save_load_keeps_the_schedule_and_continues_identically(tmp_path):
    g = grid3()
    truth = np.where(g.multi_index(np.arange(len(g)))[:, 0] < 4, 0.95, 0.1)

    a = OnlineCVLearner(g, KDERepresentation(bandwidth=(0.5, 2.0, 15.0)), rng=5, first=60)
    sim_a = np.random.default_rng(105)
    drive(a, truth, sim_a, 90)  # after the first re-selection (60), before the second (120)
    b = EliminationLearner.load(a.save(tmp_path / "cv.npz"))
    assert type(b) is OnlineCVLearner
    assert b.bandwidth_history == a.bandwidth_history
    assert b.representation.bandwidth == a.representation.bandwidth
    sim_b = copy.deepcopy(sim_a)
    drive(a, truth, sim_a, 60)
    drive(b, truth, sim_b, 60)
    assert [n for n, _ in b.bandwidth_history] == [60, 120]
    assert b.bandwidth_history == a.bandwidth_history
    np.testing.assert_array_equal(a.history.index, b.history.index)
    for x, y in zip(a.estimate(), b.estimate()):
        np.testing.assert_array_equal(x, y)
    with pytest.raises(ParameterError, match="saved state is a OnlineCVLearner"):
        BatchAwareLearner.from_state(a.state_dict())
