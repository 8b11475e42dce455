"""Choosing the top candidates and re-sampling them (paper sections 6.1.2, 6.1.3)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pih_drake.learning.base import Z_95
from pih_drake.learning.binomial import normal_approx_interval, wilson_interval
from pih_drake.params import ActionParams, ParameterError, ParameterGrid

#: The axes of the paper's separation and border rules.
SEPARATION_AXES = ("x_mm", "theta_deg")


def separated_best(
    grid: ParameterGrid,
    mean: np.ndarray,
    half_width: np.ndarray | None = None,
    k: int = 10,
    separation: int = 2,
    axes: Sequence[str] = SEPARATION_AXES,
    exclude_border: bool = True,
    support: np.ndarray | None = None,
) -> np.ndarray:
    """The ``k`` best points by ``mean``, no two close together, none on the border.

    A point is skipped when it lies within ``separation`` grid steps of an already chosen
    point in *every* one of ``axes`` (the paper: 2 steps in x and theta, i.e. 0.7 mm and
    3.4 deg; phi unconstrained), or on the first/last value of one of ``axes``. Ties in
    ``mean`` go to the smaller half-width, then the lower index. Axes of ``axes`` that the
    grid does not have are ignored. Fewer than ``k`` indices come back if the grid runs out.

    Returns:
        int64 array of grid indices, best first.
    """
    if not isinstance(k, (int, np.integer)) or k < 1:
        raise ParameterError(f"k must be an integer >= 1, got {k!r}")
    if not isinstance(separation, (int, np.integer)) or separation < 0:
        raise ParameterError(f"separation must be an integer >= 0, got {separation!r}")
    mean = np.asarray(mean, dtype=float)
    hw = np.zeros_like(mean) if half_width is None else np.asarray(half_width, dtype=float)
    present = [d for d, a in enumerate(grid.axes) if a.name in axes]
    sup = np.zeros_like(mean) if support is None else np.asarray(support, dtype=float)
    order = np.lexsort((np.arange(mean.size), -sup, hw, -mean))
    if exclude_border:
        border = grid.on_border([grid.axes[d].name for d in present])
        order = order[~border[order]]
    mi = grid.multi_index(order)[:, present] if present else None
    chosen: list[int] = []
    chosen_mi: list[np.ndarray] = []
    for pos, idx in enumerate(order):
        if present:
            m = mi[pos]
            if any(np.all(np.abs(m - c) <= separation) for c in chosen_mi):
                continue
            chosen_mi.append(m)
        chosen.append(int(idx))
        if len(chosen) == k:
            break
    return np.array(chosen, dtype=np.int64)


@dataclass(frozen=True)
class ResampleResult:
    """Re-sampling outcome of one candidate (a row of the paper's Table 1).

    Attributes:
        index: grid index.
        params: its action parameters.
        n: number of episodes.
        successes: number of successes.
        mean: binomial mean.
        half_width: normal-approximation half-width (the paper's "98.8 +- 1.0").
        wilson_low, wilson_high: the Wilson score interval, for small counts.
        seeds: the episode seeds used (reproduce any episode with them).
    """

    index: int
    params: ActionParams
    n: int
    successes: int
    mean: float
    half_width: float
    wilson_low: float
    wilson_high: float
    seeds: tuple[int, ...]

    def as_dict(self) -> dict:
        """JSON-able row (seeds left out)."""
        return {
            "index": self.index,
            **self.params.as_dict(),
            "n": self.n,
            "successes": self.successes,
            "mean": self.mean,
            "half_width": self.half_width,
            "wilson_low": self.wilson_low,
            "wilson_high": self.wilson_high,
        }


def _success(result: Any) -> bool:
    """Accept a bool or an object with ``.success`` (e.g. the sim's EpisodeResult)."""
    return bool(getattr(result, "success", result))


def resample(
    grid: ParameterGrid,
    indices: Sequence[int],
    simulate: Callable[[ActionParams, int], Any],
    n: int = 500,
    seed: int = 0,
    z: float = Z_95,
) -> list[ResampleResult]:
    """Run each candidate ``n`` more times and report its binomial mean and interval.

    Args:
        grid: the grid the indices refer to.
        indices: candidate grid indices (e.g. ``learner.best(10)``).
        simulate: ``simulate(params, seed) -> bool`` (or a result with ``.success``).
        n: episodes per candidate (paper: 500).
        seed: base seed; candidate ``c`` episode ``j`` uses seed ``seed + c * n + j``, so
            candidates see different perturbations and every episode is reproducible.
        z: normal quantile.
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f"n must be an integer >= 1, got {n!r}")
    out = []
    for c, idx in enumerate(indices):
        p = grid.params(int(idx))
        seeds = tuple(int(seed) + c * int(n) + j for j in range(int(n)))
        s = sum(_success(simulate(p, sd)) for sd in seeds)
        mu, hw = normal_approx_interval(n, s, z)
        wm, whw = wilson_interval(n, s, z)
        out.append(
            ResampleResult(
                index=int(idx),
                params=p,
                n=int(n),
                successes=int(s),
                mean=float(mu),
                half_width=float(hw),
                wilson_low=float(wm - whw),
                wilson_high=float(wm + whw),
                seeds=seeds,
            )
        )
    return out
