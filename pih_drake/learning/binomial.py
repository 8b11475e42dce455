"""Binomial mean and confidence intervals per point: Wilson score (paper eqs. 2-4) and the
normal approximation (the paper's naive-sampling baseline)."""

from __future__ import annotations

import numpy as np

from pih_drake.learning.base import NO_INFO_HALF_WIDTH, NO_INFO_MEAN, Z_95


def wilson_interval(n: np.ndarray, s: np.ndarray, z: float = Z_95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score mean (eq. 3) and half-width (eq. 4) for ``s`` successes in ``n`` trials.

    ``n`` may be fractional (an effective sample size). Where ``n == 0`` the result is the
    limit of both equations for ``n -> 0``: mean 0.5, half-width 0.5 (the interval [0, 1]).

    Args:
        n: number of experiments per point (>= 0).
        s: number of successes per point (0 <= s <= n).
        z: normal quantile (1.96 for 95 %).

    Returns:
        ``(mean, half_width)`` arrays of the broadcast shape.
    """
    n = np.asarray(n, dtype=float)
    s = np.asarray(s, dtype=float)
    # eqs. 3 and 4 multiplied through by n: stable down to n -> 0 (fractional n_eff)
    has = n > 0
    spread = np.where(has, np.maximum(s * (n - s), 0.0) / np.where(has, n, 1.0), 0.0)
    denom = n + z * z
    mean = (s + 0.5 * z * z) / denom
    hw = z * np.sqrt(spread + 0.25 * z * z) / denom
    mean = np.where(has, mean, NO_INFO_MEAN)
    hw = np.where(has, hw, NO_INFO_HALF_WIDTH)
    return mean, hw


def normal_approx_interval(
    n: np.ndarray, s: np.ndarray, z: float = Z_95
) -> tuple[np.ndarray, np.ndarray]:
    """Binomial mean and normal-approximation half-width; ``n == 0`` gives 0.5 +- 0.5."""
    n = np.asarray(n, dtype=float)
    s = np.asarray(s, dtype=float)
    has = n > 0
    n_safe = np.where(has, n, 1.0)
    mu = s / n_safe
    hw = z * np.sqrt(np.maximum(mu * (1.0 - mu), 0.0) / n_safe)
    return np.where(has, mu, NO_INFO_MEAN), np.where(has, hw, NO_INFO_HALF_WIDTH)
