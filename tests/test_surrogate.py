import numpy as np
import pytest

from pih_drake.params import ActionParams, ParameterError, ParameterGrid
from pih_drake.sim.surrogate import SurrogateSimulator, full_points


@pytest.fixture(scope="module")
def truth():
    return SurrogateSimulator().true_probability_on_grid(ParameterGrid.paper())


def test_perturbation_is_normal_035_redrawn_beyond_049():
    s = SurrogateSimulator()
    uv = s.sample_perturbation(np.random.default_rng(0), 200_000)
    assert np.abs(uv).max() <= 0.49
    # std of N(0, 0.35) truncated at +-1.4 sigma: 0.35 * sqrt(1 - 2 a phi(a) / (2 Phi(a) - 1))
    from scipy.stats import truncnorm

    expected = truncnorm(-1.4, 1.4, scale=0.35).std()
    assert uv.std(axis=0) == pytest.approx([expected, expected], rel=0.01)
    assert abs(np.corrcoef(uv.T)[0, 1]) < 0.01


def test_true_probability_matches_monte_carlo():
    s = SurrogateSimulator()
    g = ParameterGrid.paper()
    pts = full_points(g)
    rng = np.random.default_rng(1)
    pick = rng.choice(len(g), 40, replace=False)
    pick = np.concatenate([pick, [g.nearest_index([0, 0, 0]), g.nearest_index([-1.47, 15, 0])]])
    p = s.true_probability(pts[pick])
    uv = s.sample_perturbation(rng, 40_000)
    for row, pt in zip(p, pts[pick]):
        mc = s.success(np.broadcast_to(pt, (uv.shape[0], 4)), uv[:, 0], uv[:, 1]).mean()
        assert abs(mc - row) < 4 * np.sqrt(max(row * (1 - row), 1e-4) / uv.shape[0]) + 1e-3
    np.testing.assert_allclose(s.true_probability(pts[pick], nodes=400), p, atol=1e-4)


def test_landscape_straight_push_partial_tilted_band_certain_gross_miss_fails(truth):
    g = ParameterGrid.paper()
    straight = truth[g.nearest_index([0, 0, 0])]
    assert 0.4 < straight < 0.8
    # some tilted insertion with phi <= 11.25 deg succeeds every time
    mi = g.multi_index(np.arange(len(g)))
    tilted = (g.points[:, 1] >= 15) & (mi[:, 2] <= 1)
    assert truth[tilted].max() > 1 - 1e-9
    assert truth[g.points[:, 1] == 0].max() < 0.75  # a straight push never gets there
    assert truth[g.nearest_index([4, 15, 0])] == 0.0 and truth[g.nearest_index([-5, 0, 0])] == 0.0
    # most of the space fails (gross misses), a small region is >= 99 %
    assert np.mean(truth < 0.01) > 0.5 and 0.05 < np.mean(truth >= 0.99) < 0.25


def test_steep_approach_relative_to_tilt_loses_capture(truth):
    g = ParameterGrid.paper()
    t = truth.reshape(g.shape)
    # at theta ~ 5.5 deg, the best over x drops from phi 0 to phi 45
    assert t[:, 4, 4].max() < t[:, 4, 0].max() - 0.1


def test_simulate_is_deterministic_per_seed_and_accepts_several_param_forms():
    s = SurrogateSimulator()
    p = ActionParams(x_mm=0.0, theta_deg=0.0)
    outs = [s.simulate(p, seed) for seed in range(200)]
    assert outs == [s.simulate(p, seed) for seed in range(200)]
    assert 0.4 < np.mean(outs) < 0.85
    assert s.simulate([0.0, 0.0, 0.0, 10.0], 3) == s.simulate(p, 3)
    assert s.simulate({"x_mm": 0.0, "theta_deg": 0.0}, 3) == s.simulate(p, 3)
    g = ParameterGrid.paper()
    by_index = s.grid_simulator(g)
    i = g.nearest_index([0, 0, 0])
    assert by_index(i, 3) == s.simulate(g.params(i), 3)
    with pytest.raises(ParameterError, match="params must be ActionParams"):
        s.simulate([1.0, 2.0], 0)
