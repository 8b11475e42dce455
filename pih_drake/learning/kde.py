"""Kernel density (Nadaraya-Watson) representation (paper section 3.3.1, eqs. 5-9).

Diagonal Gaussian kernel with bandwidths ``h_d`` = standard deviations in the units of
the grid axes (mm, deg, deg). All outcomes lie on grid points, so the state is two
kernel-weighted sums per grid point,

    E(x) = sum_i k(x - x_i),   S(x) = sum_i k(x - x_i) o_i,
    k(u) = exp(-1/2 sum_d (u_d / h_d)^2)      (unnormalised kernel, k(0) = 1),

and adding one outcome at grid point j adds the kernel column k(. - x_j), the outer product
of one row of a 1-D table per axis: O(G) per outcome.

With the normalised kernel K_H(u) = (2 pi)^(-D/2) |H|^-1 k(u), |H| = prod h_d, the paper's
quantities become

    mu(x)      = S / E                                        (eq. 6)
    sigma^2(x) = sum_i W_i (o_i - mu)^2 / n = mu (1 - mu)      (eq. 9, binary outcomes)
    um(x)      = z sqrt(||K||^2 sigma^2 / (n |H| p(x)))        (eq. 8 with the density p)
               = z sqrt(mu (1 - mu) / (2^(D/2) E))

because n |H| p(x) = (2 pi)^(-D/2) E and ||K||_2^2 = (4 pi)^(-D/2). ``D`` counts the
axes with more than one value (a single-valued axis has no spread to smooth over; its
kernel factor is 1). ``2^(D/2) E`` plays the role of the number of samples at x.

Points with (almost) no kernel support, ``E < min_support``, get the prior mean 0.5 and
the maximal half-width ``max_half_width`` (1.0): their interval covers [0, 1] whatever the
best point's, so they are never excluded, and they are the most attractive to sample.
Half-widths from eq. 8 are capped at the same value (a wider interval says nothing more,
and the cap cannot change an exclusion: any interval of half-width 1 reaches 1).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import reduce

import numpy as np

from pih_drake.learning.base import NO_INFO_MEAN, Z_95, Representation
from pih_drake.learning.binomial import wilson_interval
from pih_drake.params import ParameterError, ParameterGrid

#: The paper's bandwidths (eq. 11): x 0.20 mm, theta 0.93 deg, phi 8.18 deg.
PAPER_BANDWIDTH = (0.20, 0.93, 8.18)

INTERVALS = ("paper", "wilson")


def resolve_bandwidth(grid: ParameterGrid, bandwidth) -> np.ndarray:
    """Bandwidth per grid axis (std dev in axis units) from a sequence or a mapping.

    A sequence has one value per grid axis, or one per multi-valued axis (single-valued
    axes then get 1.0, which has no effect). A mapping is keyed by axis name.

    Raises:
        ParameterError: wrong length, missing names, or a value that is not > 0.
    """
    names = grid.names
    multi = [a.name for a in grid.axes if a.steps > 1]
    if isinstance(bandwidth, Mapping):
        missing = [n for n in multi if n not in bandwidth]
        if missing:
            raise ParameterError(f"bandwidth is missing axis {missing[0]!r}")
        unknown = set(bandwidth) - set(names)
        if unknown:
            raise ParameterError(f"bandwidth has unknown axis {sorted(unknown)[0]!r}")
        h = [float(bandwidth.get(n, 1.0)) for n in names]
    else:
        vals = [float(v) for v in np.atleast_1d(np.asarray(bandwidth, dtype=float))]
        if len(vals) == len(names):
            h = vals
        elif len(vals) == len(multi):
            it = iter(vals)
            h = [next(it) if a.steps > 1 else 1.0 for a in grid.axes]
        else:
            raise ParameterError(
                f"bandwidth needs {len(names)} values ({', '.join(names)}), got {len(vals)}"
            )
    h = np.array(h, dtype=float)
    for n, v in zip(names, h):
        if not np.isfinite(v) or v <= 0:
            raise ParameterError(f"bandwidth {n} must be a number > 0, got {v!r}")
    return h


def axis_kernel_tables(grid: ParameterGrid, bandwidth: Sequence[float]) -> list[np.ndarray]:
    """One (steps, steps) table per axis: ``exp(-((v_a - v_b) / h)^2 / 2)``."""
    h = resolve_bandwidth(grid, bandwidth)
    tables = []
    for a, hd in zip(grid.axes, h):
        v = a.values
        d = (v[:, None] - v[None, :]) / hd
        tables.append(np.exp(-0.5 * d * d))
    return tables


def kernel_dimension(grid: ParameterGrid) -> int:
    """Number of axes with more than one value (the ``D`` of eq. 8)."""
    return sum(1 for a in grid.axes if a.steps > 1)


def kernel_column(tables: Sequence[np.ndarray], multi: Sequence[int]) -> np.ndarray:
    """k(x_g - x_j) for all grid points g (flat C order), j given by its per-axis indices."""
    rows = [t[:, m] for t, m in zip(tables, multi)]
    return reduce(np.multiply.outer, rows).ravel()


def separable_smooth(
    grid: ParameterGrid, tables: Sequence[np.ndarray], values: np.ndarray
) -> np.ndarray:
    """``sum_j k(x_g - x_j) values_j`` for all g, one axis at a time (O(G sum steps))."""
    a = np.asarray(values, dtype=float).reshape(grid.shape)
    for d, t in enumerate(tables):
        a = np.moveaxis(np.tensordot(t, a, axes=([1], [d])), 0, d)
    return a.ravel()


def kde_interval(
    E: np.ndarray,
    S: np.ndarray,
    dim: int,
    z: float = Z_95,
    min_support: float = 1e-3,
    max_half_width: float = 1.0,
    interval: str = "paper",
) -> tuple[np.ndarray, np.ndarray]:
    """Regression estimate and half-width from the kernel sums (see the module docstring).

    Args:
        E: kernel weight sum per point (unnormalised kernel, a sample at x counts 1).
        S: kernel-weighted success sum per point.
        dim: kernel dimension D.
        z: normal quantile.
        min_support: below this ``E`` a point counts as unexplored (0.5 +- max_half_width).
        max_half_width: cap of the half-width.
        interval: ``"paper"``: eq. 6 and eq. 8 with the density. ``"wilson"``: Wilson's
            mean and interval (eqs. 3, 4) with the eq. 6 estimate as the observed rate and
            the effective sample size ``2^(D/2) E`` of eq. 8 as n, so the mean is pulled
            towards 0.5 where support is thin (no zero widths where all nearby outcomes agree; an
            unexplored point gets Wilson's own limit 0.5 +- 0.5; ``min_support`` and
            ``max_half_width`` are not used).
    """
    E = np.asarray(E, dtype=float)
    S = np.asarray(S, dtype=float)
    c = 2.0 ** (0.5 * dim)
    if interval == "wilson":
        # continuous down to E = 0, where it is 0.5 +- 0.5: no support threshold needed
        mu = np.clip(S / np.where(E > 0, E, 1.0), 0.0, 1.0)
        n_eff = c * E
        return wilson_interval(n_eff, mu * n_eff, z)
    if interval != "paper":
        raise ParameterError(f"interval must be one of {INTERVALS}, got {interval!r}")
    supported = E >= min_support
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        mu = S / E  # NaN/inf where E == 0: replaced below
        np.clip(mu, 0.0, 1.0, out=mu)
        hw = mu * (1.0 - mu)
        hw /= E
        np.sqrt(hw, out=hw)
        hw *= z / np.sqrt(c)
    np.minimum(hw, max_half_width, out=hw)
    mean = np.where(supported, mu, NO_INFO_MEAN)
    hw = np.where(supported, hw, max_half_width)
    return mean, hw


class KDERepresentation(Representation):
    """Nadaraya-Watson regression with the pointwise interval of eq. 8 (module docstring).

    Args:
        bandwidth: kernel standard deviations in grid axis units, one per axis (or per
            multi-valued axis, or a mapping by axis name). Default: the paper's eq. 11.
        z: normal quantile of the interval (1.96).
        min_support: kernel weight sum below which a point counts as unexplored.
        max_half_width: cap of the half-width (and the half-width of unexplored points).
        interval: ``"paper"`` (default) or ``"wilson"``, see :func:`kde_interval`.
    """

    kind = "kde"

    def __init__(
        self,
        bandwidth=PAPER_BANDWIDTH,
        z: float = Z_95,
        min_support: float = 1e-3,
        max_half_width: float = 1.0,
        interval: str = "paper",
    ) -> None:
        super().__init__(z)
        if isinstance(bandwidth, Mapping):
            self.bandwidth = {str(k): float(v) for k, v in bandwidth.items()}
        else:
            self.bandwidth = tuple(float(v) for v in np.atleast_1d(bandwidth))
        if not (np.isfinite(min_support) and min_support > 0):
            raise ParameterError(f"min_support must be a number > 0, got {min_support!r}")
        if not (np.isfinite(max_half_width) and max_half_width > 0):
            raise ParameterError(f"max_half_width must be > 0, got {max_half_width!r}")
        if interval not in INTERVALS:
            raise ParameterError(f"interval must be one of {INTERVALS}, got {interval!r}")
        self.min_support = float(min_support)
        self.max_half_width = float(max_half_width)
        self.interval = interval

    def bind(self, grid: ParameterGrid) -> KDERepresentation:
        fresh = self.grid is None
        super().bind(grid)
        if fresh:
            self.h = resolve_bandwidth(grid, self.bandwidth)
            self.tables = axis_kernel_tables(grid, self.h)
            self.dim = kernel_dimension(grid)
            self._shape = grid.shape
        return self

    def _reset_sums(self) -> None:
        g = len(self.grid)
        self._E = np.zeros(g)
        self._S = np.zeros(g)

    def _add(self, index: int, outcome: float) -> None:
        col = kernel_column(self.tables, np.unravel_index(index, self._shape))
        self._E += col
        if outcome:
            self._S += col

    def _add_counts(self, dn: np.ndarray, ds: np.ndarray) -> None:
        self._E += separable_smooth(self.grid, self.tables, dn)
        self._S += separable_smooth(self.grid, self.tables, ds)

    def _extra_arrays(self) -> dict[str, np.ndarray]:
        return {"E": self._E, "S": self._S}

    @property
    def kernel_sums(self) -> tuple[np.ndarray, np.ndarray]:
        """Read-only views of ``(E, S)``."""
        self._require_bound()
        return self._E.view(), self._S.view()

    def support(self) -> np.ndarray:
        """Kernel weight sum ``E`` per point (a sample at the point counts 1)."""
        self._require_bound()
        return self._E.copy()

    def refit(self) -> None:
        """Recompute the sums from the per-point counts in one separable pass."""
        self._require_bound()
        self._E = separable_smooth(self.grid, self.tables, self.n)
        self._S = separable_smooth(self.grid, self.tables, self.s)
        self._cache = None
        self.version += 1

    def _compute(self) -> tuple[np.ndarray, np.ndarray]:
        return kde_interval(
            self._E,
            self._S,
            self.dim,
            self.z,
            self.min_support,
            self.max_half_width,
            self.interval,
        )

    def config(self) -> dict:
        bw = dict(self.bandwidth) if isinstance(self.bandwidth, dict) else list(self.bandwidth)
        return {
            "kind": self.kind,
            "bandwidth": bw,
            "z": self.z,
            "min_support": self.min_support,
            "max_half_width": self.max_half_width,
            "interval": self.interval,
        }
