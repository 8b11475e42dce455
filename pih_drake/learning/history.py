"""Per-iteration record of a learning run and the paper's Figure 4 metrics."""

from __future__ import annotations

import numpy as np

#: Iterations of the rolling success rate (the paper's red curve in Figure 4: 150); the
#: default of every window in the package (``learner.rolling_window`` of a study).
ROLLING_WINDOW = 150


class History:
    """What happened in each iteration (one told outcome = one iteration).

    Attributes (as arrays, via properties):
        n_candidates: number of grid points in consideration (after global exclusion)
            when the point was chosen, i.e. before its outcome was added.
        index: grid index sampled.
        outcome: the outcome (True = success).
    """

    def __init__(self) -> None:
        self._n: list[int] = []
        self._i: list[int] = []
        self._o: list[bool] = []

    def append(self, n_candidates: int, index: int, outcome: bool) -> None:
        self._n.append(int(n_candidates))
        self._i.append(int(index))
        self._o.append(bool(outcome))

    def __len__(self) -> int:
        return len(self._i)

    @property
    def n_candidates(self) -> np.ndarray:
        return np.array(self._n, dtype=np.int64)

    @property
    def index(self) -> np.ndarray:
        return np.array(self._i, dtype=np.int64)

    @property
    def outcome(self) -> np.ndarray:
        return np.array(self._o, dtype=bool)

    def rolling_success(self, window: int = ROLLING_WINDOW) -> np.ndarray:
        """Success rate over the last ``window`` iterations (the paper's red curve)."""
        return rolling_success(self.outcome, window)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "history_n_candidates": self.n_candidates,
            "history_index": self.index,
            "history_outcome": self.outcome,
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> History:
        h = cls()
        h._n = [int(v) for v in arrays["history_n_candidates"]]
        h._i = [int(v) for v in arrays["history_index"]]
        h._o = [bool(v) for v in arrays["history_outcome"]]
        return h


def rolling_success(outcomes: np.ndarray, window: int = ROLLING_WINDOW) -> np.ndarray:
    """Mean of the last ``window`` outcomes after each iteration.

    Element ``t`` averages outcomes ``max(0, t - window + 1) .. t`` (fewer at the start).
    """
    o = np.asarray(outcomes, dtype=float)
    c = np.concatenate([[0.0], np.cumsum(o)])
    t = np.arange(1, o.size + 1)
    lo = np.maximum(0, t - window)
    return (c[t] - c[lo]) / (t - lo)


def first_iteration(values: np.ndarray, predicate) -> int | None:
    """1-based iteration at which ``predicate(values)`` first holds, or None."""
    hit = np.flatnonzero(predicate(np.asarray(values)))
    return int(hit[0]) + 1 if hit.size else None


def figure4_crossings(
    outcomes: np.ndarray, n_candidates: np.ndarray, window: int = ROLLING_WINDOW, mark: int = 2000
) -> dict[str, int | None]:
    """Iterations (1-based) to 80 % and 90 % rolling success and to fewer than ``mark``
    candidates (the numbers under the paper's Figure 4), or None where not reached.

    Rolling success only counts once a full window exists (as in the paper's plot).
    """
    r = rolling_success(outcomes, window)
    full = np.arange(1, r.size + 1) >= window
    return {
        "to_80": first_iteration(r, lambda v: (v >= 0.8) & full),
        "to_90": first_iteration(r, lambda v: (v >= 0.9) & full),
        "to_lt_mark": first_iteration(n_candidates, lambda v: v < mark),
    }


def figure4_metrics(history: History, window: int = ROLLING_WINDOW) -> dict[str, int | None]:
    """:func:`figure4_crossings` of a learner's history, with the paper's 2000 candidates."""
    c = figure4_crossings(history.outcome, history.n_candidates, window, 2000)
    return {"to_80": c["to_80"], "to_90": c["to_90"], "to_lt_2000": c["to_lt_mark"]}
