"""Batch-aware selection for parallel workers (beyond the paper).

``EliminationLearner.ask(n)`` draws n distinct points with probability proportional to
their interval widths, all from the same estimate: with a smoothing representation the n
points tend to sit next to each other in the widest part of the candidate set, and each
one's outcome tells its neighbours much of what the next one would have told them.

:class:`BatchAwareLearner` picks the n points one at a time; after each pick it
*fantasises* one more outcome there, with the current mean (so the mean is unchanged, as
in GP-BUCB's hallucinated observations) and lowers the half-widths that outcome would
lower, before drawing the next point. Only interval widths enter the selection weights,
and they depend on where the samples are, not on what they show, so the fantasy is
exact up to the (unchanged) mean, with two guards: a width never grows (Kish's n_eff can
drop when a heavy sample joins many light ones) and a fantasised sample of kernel weight
``k`` adds at most ``k`` to a point's effective count. Per pick: O(G).

Representations with kernel sums (KDE, Wilson-KDE; the adaptive KDE through its level at
the base bandwidth) shrink the widths around the pick by the factor the kernel sums give; per-point ones (Wilson, normal approximation) only the
pick's own width. Exclusion is not re-judged within a batch.
"""

from __future__ import annotations

import numpy as np

from pih_drake.learning.adaptive import AdaptiveKDERepresentation
from pih_drake.learning.base import Representation
from pih_drake.learning.binomial import wilson_interval
from pih_drake.learning.kde import KDERepresentation
from pih_drake.learning.learner import EliminationLearner
from pih_drake.learning.wilson_kde import WilsonKDERepresentation, effective_count
from pih_drake.params import ParameterError


class _Fantasy:
    """Half-widths after hallucinated samples, for one representation (module doc)."""

    def __init__(self, rep: Representation, cand: np.ndarray) -> None:
        self.rep, self.cand = rep, cand
        self.mean, self.hw = (np.array(a[cand]) for a in rep.estimate())
        base = (  # the adaptive ladder's level nearest the base bandwidth (scale 1)
            rep.levels[int(np.argmin(np.abs(np.log(rep.scales))))]
            if isinstance(rep, AdaptiveKDERepresentation)
            else rep
        )
        self.kernel = base if isinstance(base, KDERepresentation) else None
        if self.kernel is not None:
            self.E = base.kernel_sums[0][cand].copy()
            if isinstance(base, WilsonKDERepresentation):
                self.Q = base._Q[cand].copy()
                self.n_eff = effective_count(self.E, self.Q, base.dim, base.n_eff_rule)
                S = base.kernel_sums[1][cand]
                self.mu_nw = np.where(self.E > 0, S / np.where(self.E > 0, self.E, 1.0), 0.5)
            self.mi = np.stack(np.unravel_index(cand, base.grid.shape))
        else:
            self.n = rep.n[cand].copy()

    def add(self, pos: int) -> None:
        """Hallucinate one sample at candidate position ``pos``; update ``self.hw``."""
        rep = self.rep
        if self.kernel is None:
            self.n[pos] += 1.0
            n = self.n[pos]
            mu = rep.s[self.cand[pos]] / max(n - 1.0, 1.0) if n > 1 else 0.5
            self.hw[pos] = wilson_interval(np.array(n), np.array(mu * n), rep.z)[1]
            return
        k = self.kernel
        rows = [t[self.mi[d], self.mi[d, pos]] for d, t in enumerate(k.tables)]
        col = np.prod(rows, axis=0)
        e_old = self.E.copy()
        self.E += col
        if isinstance(k, WilsonKDERepresentation):
            mu = np.clip(self.mu_nw, 0.0, 1.0)
            old = wilson_interval(self.n_eff, mu * self.n_eff, k.z)[1]
            self.Q += col * col
            # a sample of kernel weight col adds at most col trials: without the cap a far
            # sample (col ~ 0) would give every unsupported point Kish's n_eff = 1
            self.n_eff = np.minimum(
                effective_count(self.E, self.Q, k.dim, k.n_eff_rule), self.n_eff + col
            )
            new = wilson_interval(self.n_eff, mu * self.n_eff, k.z)[1]
            ratio = new / np.where(old > 0, old, 1.0)
        else:  # the paper's interval: hw ~ 1 / sqrt(E)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(e_old > 0, np.sqrt(e_old / self.E), 1.0)
        # the representation's own widths shrink as its kernel level's would
        self.hw = self.hw * np.minimum(ratio, 1.0)


class BatchAwareLearner(EliminationLearner):
    """``EliminationLearner`` whose ``ask(n)`` spreads a batch by fantasised outcomes.

    ``ask()`` (one point) is the paper's selection, unchanged.
    """

    def ask(self, n: int | None = None):
        if n is None or n == 1:
            return super().ask(n)
        g = len(self.grid)
        if not isinstance(n, (int, np.integer)) or n < 1 or n > g:
            raise ParameterError(f"n must be an integer in [1, {g}], got {n!r}")
        mask = self._consideration()
        cand = np.flatnonzero(mask)
        if n >= cand.size:
            return super().ask(n)
        fant = _Fantasy(self.representation, cand)
        taken = np.zeros(cand.size, dtype=bool)
        out = []
        for _ in range(n):
            w = np.where(taken, 0.0, fant.hw)
            if not np.any(w > 0):
                w = (~taken).astype(float)
            c = np.cumsum(w)
            pos = int(np.searchsorted(c, self.rng.random() * c[-1], side="right"))
            pos = min(pos, cand.size - 1)
            while taken[pos]:  # guards the boundary of searchsorted on zero weights
                pos = (pos + 1) % cand.size
            taken[pos] = True
            out.append(int(cand[pos]))
            fant.add(pos)
        return np.array(out, dtype=np.int64)
