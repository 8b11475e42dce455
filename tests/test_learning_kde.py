import numpy as np
import pytest

from pih_drake.learning import KDERepresentation
from pih_drake.learning.kde import kernel_column, separable_smooth
from pih_drake.params import GridAxis, ParameterError, ParameterGrid


def grid3():
    return ParameterGrid(
        (GridAxis("x_mm", -2, 2, 9), GridAxis("theta_deg", 0, 12, 7), GridAxis("phi_deg", 0, 45, 4))
    )


def direct_kde(grid, idx, out, h, z=1.96, min_support=1e-3, max_hw=1.0):
    """Equations (5)-(9) of the paper, O(G n), normalised kernel, density in eq. (8)."""
    multi = [d for d, a in enumerate(grid.axes) if a.steps > 1]
    D = len(multi)
    hv = np.asarray(h, dtype=float)[multi]
    det_h = np.prod(hv)
    k_norm2 = (4 * np.pi) ** (-D / 2)  # ||K||_2^2 of the standard normal kernel
    xs = grid.points[idx][:, multi]
    n = len(idx)
    o = np.asarray(out, dtype=float)
    mean = np.empty(len(grid))
    um = np.empty(len(grid))
    for g, x in enumerate(grid.points[:, multi]):
        u = (x - xs) / hv
        raw = np.exp(-0.5 * np.sum(u * u, axis=1))
        K = (2 * np.pi) ** (-D / 2) / det_h * raw  # K_H(x - x_i)
        p_x = K.sum() / n  # eq. 5
        if raw.sum() < min_support:
            mean[g], um[g] = 0.5, max_hw
            continue
        mu = (K @ o / n) / p_x  # eq. 6
        W = K / p_x
        sigma2 = np.sum(W * (o - mu) ** 2) / n  # eq. 9
        um[g] = min(z * np.sqrt(k_norm2 * sigma2 / (n * det_h * p_x)), max_hw)  # eq. 8
        mean[g] = mu
    return mean, um


def random_data(grid, n, seed):
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(grid), n)
    p = 0.2 + 0.6 * (grid.points[idx, 0] > 0)
    return idx, rng.random(n) < p


@pytest.mark.parametrize("h", [(0.8, 3.0, 20.0), (0.2, 0.93, 8.18)])
def test_kde_matches_direct_evaluation_of_paper_equations(h):
    g = grid3()
    idx, out = random_data(g, 300, 1)
    rep = KDERepresentation(bandwidth=h).bind(g)
    rep.update(idx, out)
    mean, hw = rep.estimate()
    m_ref, u_ref = direct_kde(g, idx, out, h)
    np.testing.assert_allclose(mean, m_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hw, u_ref, rtol=0, atol=1e-12)
    # the narrow kernel leaves some points unexplored: they get the prior and max width
    if h[0] == 0.2:
        assert np.any(hw == 1.0)


def test_binary_outcomes_reduce_the_variance_to_mu_one_minus_mu():
    g = grid3()
    idx, out = random_data(g, 200, 2)
    rep = KDERepresentation(bandwidth=(1.0, 4.0, 30.0), max_half_width=1e9).bind(g)
    rep.update(idx, out)
    mean, hw = rep.estimate()
    E, _ = rep.kernel_sums
    expected = 1.96 * np.sqrt(mean * (1 - mean) / (2**1.5 * E))
    np.testing.assert_allclose(hw, expected, rtol=1e-12)


def test_incremental_sums_equal_one_batch_refit():
    g = grid3()
    idx, out = random_data(g, 500, 3)
    rep = KDERepresentation(bandwidth=(0.5, 2.0, 15.0)).bind(g)
    for i, o in zip(idx, out):
        rep.update(int(i), bool(o))
    inc = [a.copy() for a in rep.estimate()]
    E_inc = rep.kernel_sums[0].copy()
    rep.refit()
    np.testing.assert_allclose(rep.kernel_sums[0], E_inc, rtol=1e-12)
    np.testing.assert_allclose(rep.estimate()[0], inc[0], atol=1e-12)
    np.testing.assert_allclose(rep.estimate()[1], inc[1], atol=1e-12)


def test_kernel_column_is_the_product_of_per_axis_gaussians():
    g = grid3()
    rep = KDERepresentation(bandwidth=(0.5, 2.0, 15.0)).bind(g)
    j = 123
    col = kernel_column(rep.tables, g.multi_index(j))
    u = (g.points - g.points[j]) / np.array([0.5, 2.0, 15.0])
    np.testing.assert_allclose(col, np.exp(-0.5 * np.sum(u * u, axis=1)), rtol=1e-13)
    e = np.zeros(len(g))
    e[j] = 1.0
    np.testing.assert_allclose(separable_smooth(g, rep.tables, e), col, rtol=1e-13)


def test_no_data_means_prior_half_and_maximal_width_everywhere():
    rep = KDERepresentation().bind(ParameterGrid.paper())
    mean, hw = rep.estimate()
    assert np.all(mean == 0.5) and np.all(hw == 1.0)
    rep.update(0, True)
    mean, hw = rep.estimate()
    far = ParameterGrid.paper().nearest_index([5, 30, 45])
    assert mean[far] == 0.5 and hw[far] == 1.0  # no support so far away
    assert mean[0] == 1.0 and hw[0] == 0.0  # the paper's interval: all outcomes agree


def test_wilson_interval_option_never_gives_zero_width():
    g = grid3()
    rep = KDERepresentation(bandwidth=(0.5, 2.0, 15.0), interval="wilson").bind(g)
    rep.update([0, 0, 1], [True, True, True])
    mean, hw = rep.estimate()
    assert np.all(hw > 0) and mean[0] < 1.0
    assert np.all((mean - hw >= -1e-12) & (mean + hw <= 1 + 1e-12))


def test_single_valued_axis_and_four_parameter_grid():
    g4 = ParameterGrid(
        (
            GridAxis("x_mm", -2, 2, 5),
            GridAxis("theta_deg", 0, 12, 4),
            GridAxis("phi_deg", 0, 0, 1),
            GridAxis("y_mm", 5, 20, 3),
        ),
        fixed={},
    )
    idx, out = random_data(g4, 150, 4)
    h = (0.8, 3.0, 1.0, 6.0)
    rep = KDERepresentation(bandwidth=h).bind(g4)
    rep.update(idx, out)
    m_ref, u_ref = direct_kde(g4, idx, out, h)
    np.testing.assert_allclose(rep.estimate()[0], m_ref, atol=1e-12)
    np.testing.assert_allclose(rep.estimate()[1], u_ref, atol=1e-12)
    assert rep.dim == 3
    # one bandwidth per multi-valued axis is accepted too, and gives the same result
    rep2 = KDERepresentation(bandwidth=(0.8, 3.0, 6.0)).bind(g4)
    rep2.update(idx, out)
    np.testing.assert_array_equal(rep2.estimate()[0], rep.estimate()[0])


def test_bad_bandwidths_are_rejected_naming_the_axis():
    g = grid3()
    with pytest.raises(ParameterError, match="bandwidth needs 3 values"):
        KDERepresentation(bandwidth=(0.2, 0.9)).bind(g)
    with pytest.raises(ParameterError, match="bandwidth theta_deg must be a number > 0"):
        KDERepresentation(bandwidth=(0.2, -1, 8)).bind(g)
    with pytest.raises(ParameterError, match="missing axis 'phi_deg'"):
        KDERepresentation(bandwidth={"x_mm": 0.2, "theta_deg": 1.0}).bind(g)
    with pytest.raises(ParameterError, match="interval must be one of"):
        KDERepresentation(interval="exact")


def test_batch_fit_equals_incremental_updates():
    g = grid3()
    idx, out = random_data(g, 400, 5)
    a = KDERepresentation(bandwidth=(0.5, 2.0, 15.0)).bind(g)
    b = KDERepresentation(bandwidth=(0.5, 2.0, 15.0)).bind(g)
    a.update(idx[:100], out[:100])
    a.fit(idx[100:], out[100:])
    b.update(idx, out)
    np.testing.assert_array_equal(a.n, b.n)
    np.testing.assert_allclose(a.estimate()[0], b.estimate()[0], atol=1e-12)
    np.testing.assert_allclose(a.estimate()[1], b.estimate()[1], atol=1e-12)
