"""Choosing the top candidates (paper section 6.1.2); the study re-samples them
(``pih_drake.study``, ``pih_drake.learning.racing``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pih_drake.params import ParameterError, ParameterGrid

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
