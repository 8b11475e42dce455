import numpy as np
import pytest
from scipy.stats import binomtest, norm

from pih_drake.learning import NormalApproxRepresentation, WilsonRepresentation
from pih_drake.learning.binomial import normal_approx_interval, wilson_interval
from pih_drake.params import GridAxis, ParameterError, ParameterGrid


def small_grid():
    return ParameterGrid((GridAxis("x_mm", -1, 1, 6), GridAxis("theta_deg", 0, 10, 5)))


def direct_wilson(outcomes_at_point, z):
    """Equations (2)-(4) of the paper, written out for one point."""
    n = len(outcomes_at_point)
    mu_na = sum(outcomes_at_point) / n
    mean = (mu_na + z * z / (2 * n)) / (1 + z * z / n)
    um = 1 / (1 + z * z / n) * z * np.sqrt(mu_na * (1 - mu_na) / n + z * z / (4 * n * n))
    return mean, um


def test_wilson_representation_matches_the_paper_equations_on_random_data():
    g = small_grid()
    rng = np.random.default_rng(3)
    idx = rng.integers(0, len(g), 400)
    out = rng.random(400) < 0.3 + 0.5 * (idx % 3 == 0)
    rep = WilsonRepresentation().bind(g)
    rep.update(idx, out)
    mean, hw = rep.estimate()
    for j in range(len(g)):
        o = out[idx == j]
        if o.size == 0:
            assert (mean[j], hw[j]) == (0.5, 0.5)
            continue
        m, u = direct_wilson(list(o.astype(float)), 1.96)
        assert mean[j] == pytest.approx(m, abs=1e-12)
        assert hw[j] == pytest.approx(u, abs=1e-12)


@pytest.mark.parametrize("k,n", [(0, 1), (1, 1), (0, 10), (3, 10), (10, 10), (47, 100), (499, 500)])
def test_wilson_interval_equals_scipy_wilson_score_interval(k, n):
    z = norm.ppf(0.975)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    mean, hw = wilson_interval(n, k, z)
    assert mean - hw == pytest.approx(ci.low, abs=1e-12)
    assert mean + hw == pytest.approx(ci.high, abs=1e-12)


def test_wilson_without_samples_is_its_limit_the_whole_unit_interval():
    mean, hw = wilson_interval(np.array([0.0, 1e-9]), np.array([0.0, 0.0]))
    assert mean[0] == 0.5 and hw[0] == 0.5
    assert mean[1] == pytest.approx(0.5, abs=1e-6) and hw[1] == pytest.approx(0.5, abs=1e-6)


def test_batched_and_one_by_one_updates_give_the_same_estimate():
    g = small_grid()
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(g), 50)
    out = rng.random(50) < 0.5
    a = WilsonRepresentation().bind(g)
    b = WilsonRepresentation().bind(g)
    a.update(idx, out)
    for i, o in zip(idx, out):
        b.update(int(i), bool(o))
    assert np.array_equal(a.estimate()[0], b.estimate()[0])
    assert np.array_equal(a.estimate()[1], b.estimate()[1])
    assert a.n_total == 50


def test_normal_approximation_is_the_binomial_mean_and_textbook_interval():
    mean, hw = normal_approx_interval(np.array([100, 500, 0]), np.array([99, 494, 0]))
    assert mean[0] == 0.99 and hw[0] == pytest.approx(1.96 * np.sqrt(0.99 * 0.01 / 100))
    assert mean[1] == pytest.approx(0.988) and hw[1] == pytest.approx(0.00954, abs=1e-5)
    assert (mean[2], hw[2]) == (0.5, 0.5)
    rep = NormalApproxRepresentation().bind(small_grid())
    rep.update([0, 0, 0, 1], [True, True, False, False])
    m, h = rep.estimate()
    assert m[0] == pytest.approx(2 / 3) and m[1] == 0.0 and h[1] == 0.0


def test_bad_outcomes_and_indices_are_rejected_with_the_allowed_range():
    rep = WilsonRepresentation().bind(small_grid())
    with pytest.raises(ParameterError, match=r"grid index must be in \[0, 29\]"):
        rep.update(30, True)
    with pytest.raises(ParameterError, match="outcome must be a bool"):
        rep.update(0, 0.5)
    with pytest.raises(ParameterError, match="must match"):
        rep.update([0, 1, 2], [True, False])
    with pytest.raises(ParameterError, match="not bound"):
        WilsonRepresentation().estimate()
    with pytest.raises(ParameterError, match="z must be a positive"):
        WilsonRepresentation(z=0)
