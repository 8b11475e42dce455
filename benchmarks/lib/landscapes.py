"""Analytic test landscapes on the paper's grid with known truth (learner comparison).

Each landscape has ``grid``, ``truth`` (true success probability per grid point, shape
(G,)) and a seeded ``simulate(index, seed) -> bool``. Same ``(index, seed)``, same outcome.

- :class:`SurrogateLandscape`: the analytic peg-in-hole surrogate of
  ``pih_drake.sim.surrogate`` (a capture band in x and theta, shrinking at steep phi).
- :class:`NarrowBestLandscape`: a broad region of 0.95 success with, just beside it, a
  narrow region (9 grid points) of 0.998: only the narrow one reaches 0.99.
- :class:`PlateauCliffLandscape`: a plateau of 0.99-0.999 success that ends in a cliff (one
  grid step to 0.05) on one side and slopes down gently on the others, next to
  a broad shoulder of 0.9.

Coordinates below are in grid units (index along each axis) so the shapes are easy to
read against the 35 x 23 x 5 grid: ``i`` along x (step 0.294 mm), ``j`` along theta
(1.364 deg), ``k`` along phi (11.25 deg).
"""

from __future__ import annotations

import numpy as np

from pih_drake.params import ParameterGrid
from pih_drake.sim.surrogate import SurrogateSimulator


class Landscape:
    """Base: a grid, the truth on it, and Bernoulli episodes drawn from the truth."""

    name = "landscape"

    def __init__(self, grid: ParameterGrid | None = None) -> None:
        self.grid = ParameterGrid.paper() if grid is None else grid
        self.truth = np.clip(self._truth(), 0.0, 1.0)
        self.truth.setflags(write=False)

    def _truth(self) -> np.ndarray:
        raise NotImplementedError

    def _ijk(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        mi = self.grid.multi_index(np.arange(len(self.grid)))
        return mi[:, 0].astype(float), mi[:, 1].astype(float), mi[:, 2].astype(float)

    def simulate(self, index: int, seed: int) -> bool:
        """One episode at grid point ``index``: success with probability ``truth[index]``."""
        return bool(np.random.default_rng(seed).random() < self.truth[int(index)])

    def summary(self) -> str:
        t = self.truth
        return (
            f"{self.name}: max {t.max():.4f}, points >= 0.99: {(t >= 0.99).sum()}, "
            f">= 0.9: {(t >= 0.9).sum()} of {t.size}"
        )


class SurrogateLandscape(Landscape):
    """The peg-in-hole surrogate; episodes draw the gripper perturbation from the seed."""

    name = "surrogate"

    def __init__(self, grid: ParameterGrid | None = None) -> None:
        self.sim = SurrogateSimulator()
        super().__init__(grid)
        self._sim = self.sim.grid_simulator(self.grid)

    def _truth(self) -> np.ndarray:
        return self.sim.true_probability_on_grid(self.grid)

    def simulate(self, index: int, seed: int) -> bool:
        return bool(self._sim(int(index), int(seed)))


def _bump(d2: np.ndarray, power: float = 1.0) -> np.ndarray:
    """exp(-(d^2)^power / 2): a Gaussian (power 1) or a flat-topped super-Gaussian."""
    return np.exp(-0.5 * d2**power)


class NarrowBestLandscape(Landscape):
    """A broad 0.95 region and a narrow 0.998 region right beside it.

    Broad: a flat-topped bump of 0.95 centred at (i, j, k) = (12, 12, 0) (38 points >= 0.94,
    x index 9..15, theta index 10..14, phi index 0..1; 82 points >= 0.9). Narrow: 0.998 on the 3 x 3 x 1 points around (i, j, k) =
    (21, 12, 1), falling to 0.37 of that two steps away in x or theta and to 0.25 one phi
    step away; it touches the edge of the broad region. Background 0.05. Only those 9
    points reach 0.99.
    """

    name = "narrow_best"
    broad_value = 0.95
    peak_value = 0.998

    def _truth(self) -> np.ndarray:
        i, j, k = self._ijk()
        d2b = ((i - 12.0) / 6.0) ** 2 + ((j - 12.0) / 5.0) ** 2 + (k / 2.6) ** 2
        broad = 0.05 + (self.broad_value - 0.05) * _bump(d2b, power=3.0)
        dxn = np.maximum(0.0, np.abs(i - 21.0) - 1.0) / 0.7
        djn = np.maximum(0.0, np.abs(j - 12.0) - 1.0) / 0.7
        narrow = self.peak_value * _bump(dxn**2 + djn**2 + ((k - 1.0) / 0.6) ** 2)
        return np.maximum(broad, narrow)


class PlateauCliffLandscape(Landscape):
    """A plateau of 0.99..0.999 ending in a cliff, beside a broad 0.9 shoulder.

    Plateau: x index 14..20 (sloping off over about 2 steps outside), theta index 8..15,
    phi index 0..2; its success rises from 0.99 to 0.999 towards theta index 15, and above
    theta index 15 it drops to 0.05 in one grid step (the cliff): the best points are the
    ones right at the edge, where a smoother overshoots most.
    Below theta index 8 it slopes down over about 3 steps into a broad shoulder of 0.9
    (x index 6..28, theta index 0..7), the rest is 0.05.
    """

    name = "plateau_cliff"
    plateau_value = 0.999
    shoulder_value = 0.9

    def _truth(self) -> np.ndarray:
        i, j, k = self._ijk()
        dx = np.maximum(0.0, np.maximum(14.0 - i, i - 20.0)) / 2.0
        dj_low = np.maximum(0.0, 8.0 - j) / 3.0
        dk = np.maximum(0.0, k - 2.0) / 0.5
        top = 0.99 + (self.plateau_value - 0.99) * np.clip((j - 8.0) / 7.0, 0.0, 1.0)
        plateau = top * np.exp(-0.5 * (dx**2 + dj_low**2 + dk**2))
        plateau = np.where(j > 15.0, 0.05, plateau)  # the cliff
        sx = np.maximum(0.0, np.maximum(6.0 - i, i - 28.0)) / 1.5
        sj = np.maximum(0.0, j - 7.0) / 1.5
        shoulder = 0.05 + (self.shoulder_value - 0.05) * np.exp(-0.5 * (sx**2 + sj**2))
        shoulder = np.where(j > 15.0, 0.05, shoulder)
        return np.maximum(plateau, shoulder)


LANDSCAPES = {c.name: c for c in (SurrogateLandscape, NarrowBestLandscape, PlateauCliffLandscape)}
