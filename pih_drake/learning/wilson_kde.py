"""Wilson-score kernel density estimate of Bernoulli trials (beyond the paper).

The paper's KDE interval (eq. 8) is an asymptotic normal interval: where every nearby
outcome agrees (mu = 0 or 1) its width is zero, so a point with a handful of successes
looks certain, is never re-sampled (zero selection weight) and can be recommended with
a true success well below 0.99. The same authors later proposed to put the kernel-weighted
counts into a Wilson score interval instead. With the unnormalised kernel k (k(0) = 1)
and per grid point

    E(x) = sum_i k(x - x_i),  S(x) = sum_i k(x - x_i) o_i,  Q(x) = sum_i k(x - x_i)^2,

the Nadaraya-Watson estimate is mu = S / E and its variance (ignoring smoothing bias) is
mu (1 - mu) Q / E^2, i.e. that of a plain binomial mean over

    n_eff = E^2 / Q          ("kish", Kish's effective sample size, the default)

trials. Alternatives: ``"k0"``: n_eff = E / k(0) = E (every sample counts its kernel
weight); ``"asymptotic"``: n_eff = 2^(D/2) E, the eq. 8 value (exact only when the
bandwidth is wide against the grid; at the paper's bandwidth, about 0.7 grid steps, it
overstates n_eff up to 2.8-fold). The Wilson score interval (eqs. 3, 4) of ``mu n_eff``
successes in ``n_eff`` trials then gives the mean (the Wilson centre, pulled towards 0.5
where evidence is thin) and the half-width: never zero, [0, 1] where there is no data,
and exactly the per-point Wilson interval when the bandwidth is tiny (E = Q = n).

Updates stay O(G) per outcome: ``k^2`` is the Gaussian kernel of bandwidth h / sqrt(2),
whose column is the square of k's column.
"""

from __future__ import annotations

import numpy as np

from pih_drake.learning.binomial import wilson_interval
from pih_drake.learning.kde import (
    PAPER_BANDWIDTH,
    KDERepresentation,
    kernel_column,
    separable_smooth,
)
from pih_drake.params import ParameterError

N_EFF_RULES = ("kish", "k0", "asymptotic")


def effective_count(E: np.ndarray, Q: np.ndarray, dim: int, rule: str = "kish") -> np.ndarray:
    """Effective number of trials per point from the kernel sums (module docstring)."""
    E = np.asarray(E, dtype=float)
    if rule == "kish":
        Q = np.asarray(Q, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(Q > 0, E * E / np.where(Q > 0, Q, 1.0), 0.0)
    if rule == "k0":
        return E.copy()
    if rule == "asymptotic":
        return 2.0 ** (0.5 * dim) * E
    raise ParameterError(f"n_eff must be one of {N_EFF_RULES}, got {rule!r}")


def wilson_kde_interval(
    E: np.ndarray, S: np.ndarray, Q: np.ndarray, dim: int, z: float, rule: str = "kish"
) -> tuple[np.ndarray, np.ndarray]:
    """Wilson centre and half-width at the effective count of :func:`effective_count`."""
    E = np.asarray(E, dtype=float)
    n_eff = effective_count(E, Q, dim, rule)
    mu = np.clip(np.asarray(S, dtype=float) / np.where(E > 0, E, 1.0), 0.0, 1.0)
    return wilson_interval(n_eff, mu * n_eff, z)


class WilsonKDERepresentation(KDERepresentation):
    """Kernel-weighted counts in a Wilson score interval (see the module docstring).

    Args:
        bandwidth: kernel standard deviations per axis (default: the paper's eq. 11).
        z: normal quantile (1.96).
        n_eff: ``"kish"`` (default), ``"k0"`` or ``"asymptotic"``.
    """

    kind = "wilson_kde"

    def __init__(self, bandwidth=PAPER_BANDWIDTH, z: float = 1.96, n_eff: str = "kish") -> None:
        super().__init__(bandwidth=bandwidth, z=z, interval="wilson")
        if n_eff not in N_EFF_RULES:
            raise ParameterError(f"n_eff must be one of {N_EFF_RULES}, got {n_eff!r}")
        self.n_eff_rule = n_eff

    def bind(self, grid):
        fresh = self.grid is None
        super().bind(grid)
        if fresh:
            self.tables2 = [t * t for t in self.tables]
        return self

    def _reset_sums(self) -> None:
        super()._reset_sums()
        self._Q = np.zeros(len(self.grid))

    def _add(self, index: int, outcome: float) -> None:
        col = kernel_column(self.tables, np.unravel_index(index, self._shape))
        self._E += col
        if outcome:
            self._S += col
        self._Q += col * col

    def _add_counts(self, dn: np.ndarray, ds: np.ndarray) -> None:
        super()._add_counts(dn, ds)
        self._Q += separable_smooth(self.grid, self.tables2, dn)

    def _extra_arrays(self) -> dict[str, np.ndarray]:
        return {"E": self._E, "S": self._S, "Q": self._Q}

    def refit(self) -> None:
        super().refit()
        self._Q = separable_smooth(self.grid, self.tables2, self.n)

    def effective_count(self) -> np.ndarray:
        """n_eff per grid point."""
        self._require_bound()
        return effective_count(self._E, self._Q, self.dim, self.n_eff_rule)

    def support(self) -> np.ndarray:
        """Effective number of trials per point."""
        return self.effective_count()

    def _compute(self) -> tuple[np.ndarray, np.ndarray]:
        return wilson_kde_interval(self._E, self._S, self._Q, self.dim, self.z, self.n_eff_rule)

    def config(self) -> dict:
        cfg = super().config()
        for k in ("min_support", "max_half_width", "interval"):
            cfg.pop(k)
        cfg["kind"] = self.kind
        cfg["n_eff"] = self.n_eff_rule
        return cfg
