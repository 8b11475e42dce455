import numpy as np
import pytest

from pih_drake.learning import KDERepresentation
from pih_drake.learning.bandwidth import (
    cv_error,
    cv_error_points,
    select_bandwidth,
    select_bandwidth_repeated,
)
from pih_drake.params import GridAxis, ParameterError, ParameterGrid


def grid2():
    return ParameterGrid((GridAxis("x_mm", -3, 3, 25), GridAxis("theta_deg", 0, 30, 21)))


def smooth_p(points):
    """A known smooth success probability over (x, theta)."""
    x, t = points[:, 0], points[:, 1]
    return 1 / (1 + np.exp(-(2.0 * x + 0.15 * (t - 15))))


def draw(g, n, seed):
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(g), n)
    return idx, rng.random(n) < smooth_p(g.points[idx])


def test_leave_one_out_is_exact_refitting_without_each_point():
    g = grid2()
    idx, out = draw(g, 120, 0)
    h = (0.5, 3.0)
    terms = []
    for i in range(idx.size):
        keep = np.arange(idx.size) != i
        rep = KDERepresentation(bandwidth=h).bind(g)
        rep.update(idx[keep], out[keep])
        terms.append((rep.estimate()[0][idx[i]] - out[i]) ** 2)
    assert cv_error(g, idx, out, h) == pytest.approx(np.mean(terms), rel=1e-10)


def test_grid_cv_equals_the_general_pairwise_cv_for_samples_on_the_grid():
    g = grid2()
    idx, out = draw(g, 300, 1)
    for h in [(0.2, 1.0), (0.6, 4.0), (3.0, 30.0)]:
        a = cv_error(g, idx, out, h)
        b = cv_error_points(g.points[idx], out, h, block=64)
        assert a == pytest.approx(b, rel=1e-9)


def test_selected_bandwidth_beats_half_and_double_on_held_out_error():
    g = grid2()
    idx, out = draw(g, 3000, 2)
    res = select_bandwidth(g, idx, out)
    h = np.array(res.bandwidth)
    truth = smooth_p(g.points)

    def ase(hh):
        rep = KDERepresentation(bandwidth=hh).bind(g)
        rep.update(idx, out)
        return np.mean((rep.estimate()[0] - truth) ** 2)

    # ASE over the grid = the expected squared error on a fresh uniformly drawn held-out
    # sample minus the constant mean p (1 - p): the noise-free held-out error
    e = ase(h)
    assert e < ase(0.5 * h) and e < ase(2.0 * h)
    # the CV value itself is minimal against the same perturbations
    assert res.cv <= cv_error(g, idx, out, 0.5 * h) and res.cv <= cv_error(g, idx, out, 2 * h)


def test_repeated_selection_averages_runs_and_is_seeded():
    g = grid2()

    def simulate(i, seed):
        return np.random.default_rng(seed).random() < smooth_p(g.points[i : i + 1])[0]

    a = select_bandwidth_repeated(g, simulate, repetitions=2, samples=800, seed=3)
    b = select_bandwidth_repeated(g, simulate, repetitions=2, samples=800, seed=3)
    assert a.bandwidth == b.bandwidth and len(a.runs) == 2
    np.testing.assert_allclose(a.bandwidth, np.mean([r.bandwidth for r in a.runs], axis=0))


def test_cv_needs_two_samples():
    with pytest.raises(ParameterError, match="at least 2 samples"):
        cv_error(grid2(), [0], [True], (1.0, 1.0))
