"""Bandwidth selection by leave-one-out cross-validation (paper section 3.3.2, eq. 10).

    CV(H) = 1/n sum_i (mu_{H,-i}(x_i) - o_i)^2

minimised over the diagonal of H by coordinate descent (section 5.3.1). When the samples
lie on grid points (the learner's case) the leave-one-out estimate is exact and cheap: with
per-point counts ``n_g`` and successes ``s_g`` smoothed by the separable kernel,
E_g = sum_h k(g - h) n_h, S_g = sum_h k(g - h) s_h, leaving out one sample at g (k(0) = 1)
gives ``(S_g - o) / (E_g - 1)``; one CV evaluation costs O(G sum_d steps_d).

The leave-one-out estimate uses the representation's rule for unsupported points: where
the remaining kernel weight is below ``min_support`` the prediction is the prior 0.5. So
CV scores the estimator the learner actually uses, and a bandwidth so small that samples
have no neighbours is penalised (0.25 per isolated sample) instead of being undefined.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from pih_drake.learning.base import NO_INFO_MEAN
from pih_drake.learning.kde import axis_kernel_tables, resolve_bandwidth, separable_smooth
from pih_drake.params import ParameterError, ParameterGrid


def _counts(grid: ParameterGrid, indices, outcomes) -> tuple[np.ndarray, np.ndarray]:
    from pih_drake.learning.base import as_index_outcome

    idx, o = as_index_outcome(len(grid), indices, outcomes)
    if idx.size < 2:
        raise ParameterError("cross-validation needs at least 2 samples")
    n = np.bincount(idx, minlength=len(grid)).astype(float)
    s = np.bincount(idx, weights=o, minlength=len(grid))
    return n, s


def cv_error_counts(
    grid: ParameterGrid,
    n: np.ndarray,
    s: np.ndarray,
    bandwidth: Sequence[float],
    min_support: float = 1e-3,
) -> float:
    """CV(H) of eq. 10 from per-point counts ``n`` and successes ``s`` (shape (G,))."""
    tables = axis_kernel_tables(grid, bandwidth)
    E = separable_smooth(grid, tables, n)
    S = separable_smooth(grid, tables, s)
    has = n > 0
    E1 = np.where(has, E - 1.0, 0.0)  # weight left after removing one sample at g
    ok = E1 >= min_support
    e_safe = np.where(ok, E1, 1.0)
    pred_s = np.where(ok, np.clip((S - 1.0) / e_safe, 0.0, 1.0), NO_INFO_MEAN)
    pred_f = np.where(ok, np.clip(S / e_safe, 0.0, 1.0), NO_INFO_MEAN)
    f = n - s
    total = np.sum(s * (pred_s - 1.0) ** 2 + f * pred_f**2)
    return float(total / n.sum())


def cv_error(
    grid: ParameterGrid, indices, outcomes, bandwidth: Sequence[float], min_support: float = 1e-3
) -> float:
    """CV(H) of eq. 10 for outcomes at grid indices."""
    n, s = _counts(grid, indices, outcomes)
    return cv_error_counts(grid, n, s, bandwidth, min_support)


def cv_error_points(
    points: np.ndarray,
    outcomes: np.ndarray,
    bandwidth: Sequence[float],
    min_support: float = 1e-3,
    block: int = 1024,
) -> float:
    """CV(H) for samples anywhere in the space (not only on a grid): O(n^2), blocked.

    Args:
        points: (n, D) sample locations in axis units.
        outcomes: (n,) 0/1 outcomes.
        bandwidth: (D,) kernel standard deviations.
    """
    x = np.asarray(points, dtype=float)
    o = np.asarray(outcomes, dtype=float)
    h = np.asarray(bandwidth, dtype=float)
    if x.ndim != 2 or x.shape[1] != h.size or o.shape != (x.shape[0],):
        raise ParameterError("points must be (n, D) with D bandwidths and n outcomes")
    xs = x / h
    err = 0.0
    for a in range(0, x.shape[0], block):
        d2 = np.sum((xs[a : a + block, None, :] - xs[None, :, :]) ** 2, axis=2)
        k = np.exp(-0.5 * d2)
        rows = np.arange(k.shape[0])
        k[rows, a + rows] = 0.0  # leave sample i out
        E = k.sum(axis=1)
        S = k @ o
        ok = E >= min_support
        pred = np.where(ok, S / np.where(ok, E, 1.0), NO_INFO_MEAN)
        err += float(np.sum((pred - o[a : a + block]) ** 2))
    return err / x.shape[0]


@dataclass(frozen=True)
class BandwidthResult:
    """Outcome of one coordinate-descent minimisation.

    Attributes:
        bandwidth: per grid axis (single-valued axes keep their start value).
        cv: CV(H) at the result.
        evaluations: number of CV evaluations.
        sweeps: coordinate sweeps done.
    """

    bandwidth: tuple[float, ...]
    cv: float
    evaluations: int
    sweeps: int


def select_bandwidth(
    grid: ParameterGrid,
    indices,
    outcomes,
    initial: Sequence[float] | None = None,
    bounds: Sequence[tuple[float, float]] | None = None,
    max_sweeps: int = 10,
    rtol: float = 1e-3,
    scan: int = 21,
    min_support: float = 1e-3,
) -> BandwidthResult:
    """Minimise CV(H) over the diagonal by coordinate descent.

    Each coordinate step scans ``scan`` log-spaced values within the axis bounds (CV is
    not convex: a pure local search can stall on a plateau), then refines the best one by
    a bounded Brent search in log h between its scan neighbours. Sweeps repeat until no
    bandwidth changes by more than ``rtol`` (relative).

    Args:
        grid: the grid the indices refer to.
        indices, outcomes: the samples (e.g. uniformly drawn grid points and outcomes).
        initial: start bandwidths; default grid step / 1.5 (the paper's spacing rule).
        bounds: (lo, hi) per axis; default (step / 20, 2 x axis range).
        max_sweeps: at most this many sweeps over the axes.
        rtol: convergence tolerance.
        scan: number of scanned values per coordinate step.
        min_support: see the module docstring.
    """
    from scipy.optimize import minimize_scalar  # 0.5 s to import: only when used

    n, s = _counts(grid, indices, outcomes)
    axes = grid.axes
    if initial is None:
        h = np.array([a.step / 1.5 if a.steps > 1 else 1.0 for a in axes])
    else:
        h = resolve_bandwidth(grid, initial).copy()
    if bounds is None:
        bnds = [(a.step / 20, 2 * (a.hi - a.lo)) if a.steps > 1 else (1.0, 1.0) for a in axes]
    else:
        if len(bounds) != len(axes):
            raise ParameterError(f"bounds needs {len(axes)} (lo, hi) pairs")
        bnds = [(float(lo), float(hi)) for lo, hi in bounds]
        for a, (lo, hi) in zip(axes, bnds):
            if not (0 < lo <= hi):
                raise ParameterError(f"bounds for {a.name} must satisfy 0 < lo <= hi")
    h = np.clip(h, [b[0] for b in bnds], [b[1] for b in bnds])
    evals = 0

    def cv_at(d: int, log_hd: float) -> float:
        nonlocal evals
        hh = h.copy()
        hh[d] = np.exp(log_hd)
        evals += 1
        return cv_error_counts(grid, n, s, hh, min_support)

    best_cv = cv_error_counts(grid, n, s, h, min_support)
    evals += 1
    sweeps = 0
    for sweeps in range(1, max_sweeps + 1):  # noqa: B007 (sweeps is reported)
        old = h.copy()
        for d, a in enumerate(axes):
            if a.steps < 2:
                continue
            lo, hi = np.log(bnds[d][0]), np.log(bnds[d][1])
            grid_l = np.linspace(lo, hi, scan)
            vals = np.array([cv_at(d, v) for v in grid_l])
            j = int(np.argmin(vals))
            a_l, b_l = grid_l[max(j - 1, 0)], grid_l[min(j + 1, scan - 1)]
            res = minimize_scalar(
                lambda v, d=d: cv_at(d, v),
                bounds=(a_l, b_l),
                method="bounded",
                options={"xatol": 1e-4},
            )
            cands = [(vals[j], grid_l[j]), (float(res.fun), float(res.x))]
            cur = cv_error_counts(grid, n, s, h, min_support)
            cands.append((cur, float(np.log(h[d]))))
            val, logv = min(cands)
            h[d] = np.exp(logv)
            best_cv = val
        if np.all(np.abs(h - old) <= rtol * old):
            break
    return BandwidthResult(tuple(float(v) for v in h), float(best_cv), evals, sweeps)


@dataclass(frozen=True)
class RepeatedBandwidthResult:
    """The paper's procedure: several minimisations on fresh uniform samples, averaged."""

    bandwidth: tuple[float, ...]
    runs: list[BandwidthResult] = field(default_factory=list)


def select_bandwidth_repeated(
    grid: ParameterGrid,
    simulate: Callable[[int, int], bool],
    repetitions: int = 5,
    samples: int = 5000,
    seed: int = 0,
    **kwargs,
) -> RepeatedBandwidthResult:
    """Draw ``samples`` grid points uniformly, simulate, minimise CV; repeat and average.

    Args:
        grid: the grid.
        simulate: ``simulate(index, seed) -> bool`` over grid indices.
        repetitions: number of minimisations (paper: 5).
        samples: samples per minimisation (paper: 5000).
        seed: base seed of the sample draw and the episode seeds.
        kwargs: passed to :func:`select_bandwidth`.
    """
    rng = np.random.default_rng(seed)
    runs = []
    next_seed = int(seed) * 1_000_003
    for _ in range(repetitions):
        idx = rng.integers(0, len(grid), size=samples)
        out = np.array([bool(simulate(int(i), next_seed + k)) for k, i in enumerate(idx)])
        next_seed += samples
        runs.append(select_bandwidth(grid, idx, out, **kwargs))
    mean_h = tuple(float(v) for v in np.mean([r.bandwidth for r in runs], axis=0))
    return RepeatedBandwidthResult(mean_h, runs)
