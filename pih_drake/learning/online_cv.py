"""Bandwidth re-selected online by leave-one-out CV on the learner's own data.

The paper selects its bandwidth once, by CV on 5 x 5000 uniformly drawn samples that are
not counted in the learning budget, and keeps it fixed. :class:`OnlineCVLearner` starts
from a given bandwidth and re-runs the CV (``pih_drake.learning.bandwidth``, eq. 10) on
all outcomes seen so far at a doubling schedule (after ``first``, 2 ``first``, 4
``first`` ... outcomes), then rebuilds its representation with the new bandwidth from
the per-point counts (one separable pass). The learner's data are not uniform (they
concentrate where success is plausible), so the CV weighs the promising region most,
which is where the bandwidth matters.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pih_drake.learning.bandwidth import select_bandwidth
from pih_drake.learning.base import Representation, as_index_outcome
from pih_drake.learning.learner import EliminationLearner
from pih_drake.params import ParameterError, ParameterGrid


class OnlineCVLearner(EliminationLearner):
    """``EliminationLearner`` whose KDE-family bandwidth is re-selected by CV online.

    Args:
        grid, representation, rng: as for ``EliminationLearner``; the representation must
            take a ``bandwidth`` argument (KDE, Wilson-KDE, adaptive KDE).
        first: outcomes before the first re-selection (then doubling).
        max_sweeps: coordinate-descent sweeps per re-selection.
    """

    def __init__(
        self,
        grid: ParameterGrid,
        representation: Representation,
        rng: Any = None,
        first: int = 500,
        max_sweeps: int = 3,
    ) -> None:
        if not hasattr(representation, "bandwidth"):
            raise ParameterError("OnlineCVLearner needs a representation with a bandwidth")
        super().__init__(grid, representation, rng)
        self._next = int(first)
        self.max_sweeps = int(max_sweeps)
        self.bandwidth_history: list[tuple[int, tuple[float, ...]]] = []

    def tell(self, indices: Any, outcomes: Any) -> None:
        super().tell(indices, outcomes)
        if len(self.history) >= self._next:
            self._next *= 2
            self._reselect()

    def learner_state(self) -> dict:
        return {
            "next": self._next,
            "max_sweeps": self.max_sweeps,
            "bandwidth_history": [[n, list(h)] for n, h in self.bandwidth_history],
        }

    def load_learner_state(self, state: dict) -> None:
        self._next = int(state["next"])
        self.max_sweeps = int(state["max_sweeps"])
        self.bandwidth_history = [
            (int(n), tuple(float(v) for v in h)) for n, h in state["bandwidth_history"]
        ]

    def _reselect(self) -> None:
        rep = self.representation
        h0 = [float(v) for v in np.atleast_1d(rep.bandwidth)]
        res = select_bandwidth(
            self.grid,
            self.history.index,
            self.history.outcome,
            initial=h0,
            max_sweeps=self.max_sweeps,
        )
        h = tuple(float(v) for v in res.bandwidth)
        cfg = rep.config()
        cfg.pop("kind")
        cfg["bandwidth"] = list(h)
        new = type(rep)(**cfg).bind(self.grid)
        idx, out = as_index_outcome(len(self.grid), self.history.index, self.history.outcome)
        new.fit(idx, out)
        self.representation = new
        self._mask = None
        self._mask_version = -1
        self.bandwidth_history.append((len(self.history), h))
