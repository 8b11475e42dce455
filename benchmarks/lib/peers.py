"""The learners of the comparison behind one small interface (benchmark only).

Every peer has ``ask() -> int`` (a grid index), ``tell(index, outcome)`` and
``recommend() -> int`` (its single best parameter set now). Recommendations never lie on
the x or theta border of the grid (the paper's re-sampling rule, applied to every peer so
that all are judged on the same points).

Peers:
- ``ElimPeer``: pih_drake's ``EliminationLearner`` with any representation (KDE, Wilson,
  Wilson-KDE, ...); recommendation ``best(k=1)``.
- ``NaivePeer``: the paper's naive sampling (sweeps the grid in random order).
- ``UniformBetaPeer``: uniform random sampling, Beta(1, 1)-Bernoulli posterior per point.
- ``ThompsonPeer``: Thompson sampling with a Beta(1, 1) posterior per grid point.
- ``TopTwoThompsonPeer``: top-two Thompson sampling (Russo 2016), beta = 0.5.
- ``TPEPeer``: Optuna's TPE sampler over the three grid indices (integers).
- ``GPCPeer``: scikit-learn's Laplace Gaussian-process classifier with expected
  improvement on the latent function.

The Beta-posterior peers (and TPE, which has no recommendation of its own for a noisy
0/1 objective: its ``best_trial`` is merely the first success) recommend the point of
highest posterior mean (s + 1) / (n + 2), ties to the point with more trials.
"""

from __future__ import annotations

import numpy as np

from pih_drake.learning import EliminationLearner, NaiveSampling
from pih_drake.params import ParameterGrid

SEPARATION_AXES = ["x_mm", "theta_deg"]


def interior_mask(grid: ParameterGrid) -> np.ndarray:
    """Points not on the x or theta border (where recommendations may lie)."""
    return ~grid.on_border(SEPARATION_AXES)


class Peer:
    """Interface of a compared learner."""

    name = "peer"

    def ask(self) -> int:
        raise NotImplementedError

    def tell(self, index: int, outcome: bool) -> None:
        raise NotImplementedError

    def recommend(self) -> int:
        raise NotImplementedError


class ElimPeer(Peer):
    """pih_drake's elimination learner; ``learner_cls`` lets variants plug in."""

    def __init__(self, name, grid, representation, seed, learner_cls=EliminationLearner, **kw):
        self.name = name
        self.learner = learner_cls(grid, representation, rng=np.random.default_rng(seed), **kw)

    def ask(self) -> int:
        return int(self.learner.ask())

    def tell(self, index: int, outcome: bool) -> None:
        self.learner.tell(int(index), bool(outcome))

    def recommend(self) -> int:
        return int(self.learner.best(k=1)[0])


class NaivePeer(ElimPeer):
    def __init__(self, name, grid, seed):
        self.name = name
        self.learner = NaiveSampling(grid, rng=np.random.default_rng(seed))

    def recommend(self) -> int:
        from pih_drake.learning import separated_best

        mean, hw = self.learner.estimate()
        sup = self.learner.representation.support()
        return int(separated_best(self.learner.grid, mean, hw, k=1, support=sup)[0])


class BetaCounts(Peer):
    """Per-point success/trial counts and the Beta(1, 1) posterior recommendation."""

    def __init__(self, name: str, grid: ParameterGrid, seed: int) -> None:
        self.name = name
        self.grid = grid
        self.rng = np.random.default_rng(seed)
        self.n = np.zeros(len(grid))
        self.s = np.zeros(len(grid))
        self.interior = interior_mask(grid)

    def tell(self, index: int, outcome: bool) -> None:
        self.n[index] += 1.0
        self.s[index] += float(outcome)

    def recommend(self) -> int:
        post = (self.s + 1.0) / (self.n + 2.0)
        post = np.where(self.interior, post, -1.0)
        order = np.lexsort((np.arange(post.size), -self.n, -post))
        return int(order[0])


class UniformBetaPeer(BetaCounts):
    def ask(self) -> int:
        return int(self.rng.integers(len(self.grid)))


class ThompsonPeer(BetaCounts):
    def ask(self) -> int:
        theta = self.rng.beta(self.s + 1.0, self.n - self.s + 1.0)
        return int(np.argmax(theta))


class TopTwoThompsonPeer(BetaCounts):
    """Top-two Thompson sampling: with prob. ``beta`` the sampled leader, else a challenger
    (the argmax of fresh posterior draws that differs from the leader; up to ``tries``)."""

    def __init__(self, name, grid, seed, beta: float = 0.5, tries: int = 50):
        super().__init__(name, grid, seed)
        self.beta = beta
        self.tries = tries

    def ask(self) -> int:
        a, b = self.s + 1.0, self.n - self.s + 1.0
        leader = int(np.argmax(self.rng.beta(a, b)))
        if self.rng.random() < self.beta:
            return leader
        for _ in range(self.tries):
            c = int(np.argmax(self.rng.beta(a, b)))
            if c != leader:
                return c
        return leader


class TPEPeer(BetaCounts):
    """Optuna TPE over (x, theta, phi) grid indices; maximises the 0/1 outcome."""

    def __init__(self, name, grid, seed, multivariate: bool = True):
        import optuna

        super().__init__(name, grid, seed)
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        sampler = optuna.samplers.TPESampler(seed=seed, multivariate=multivariate)
        self.study = optuna.create_study(direction="maximize", sampler=sampler)
        self._pending: dict[int, list] = {}

    def ask(self) -> int:
        trial = self.study.ask()
        mi = [trial.suggest_int(a.name, 0, a.steps - 1) for a in self.grid.axes]
        idx = int(np.ravel_multi_index(mi, self.grid.shape))
        self._pending.setdefault(idx, []).append(trial)
        return idx

    def tell(self, index: int, outcome: bool) -> None:
        trial = self._pending[index].pop(0)
        self.study.tell(trial, float(outcome))
        super().tell(index, outcome)


class GPCPeer(BetaCounts):
    """Laplace GP classifier (scikit-learn) with expected improvement on the latent f.

    Inputs are the grid indices scaled to [0, 1]. Kernel: constant x anisotropic RBF with
    length scales in [0.01, 1] (with a looser upper bound, 10, the marginal likelihood of
    the first ~100 mostly failed episodes picked a flat function on narrow_best and the
    GP never found the good region);
    hyperparameters are re-optimised (from the previous optimum) when the data have doubled
    since the last optimisation, up to ``tune_max`` outcomes, then frozen (the optimisation
    costs dozens of O(n^3) Laplace fits with gradients). The model is
    refitted every ``refit`` outcomes; in between, ``ask`` hands out the next-best EI
    points of the current model (distinct), i.e. batches of ``refit``. Until both classes
    have been seen it samples uniformly. Recommendation: the highest predicted success
    probability among interior points.
    """

    def __init__(self, name, grid, seed, refit: int = 25, xi: float = 0.01, tune_max: int = 320):
        super().__init__(name, grid, seed)
        self.refit = refit
        self._next_tune = 0
        self.tune_max = tune_max
        self.xi = xi
        mi = grid.multi_index(np.arange(len(grid))).astype(float)
        self.X = mi / np.maximum(np.array(grid.shape, dtype=float) - 1.0, 1.0)
        self.Xs: list[int] = []
        self.ys: list[int] = []
        self.model = None
        self.queue: list[int] = []
        self._kernel = None
        self._proba = None
        self._since = 0

    def _fit(self) -> None:
        from scipy.special import erf
        from scipy.stats import norm
        from sklearn.gaussian_process import GaussianProcessClassifier
        from sklearn.gaussian_process._gpc import COEFS, LAMBDAS
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel

        kernel = self._kernel or ConstantKernel(4.0, (0.1, 1e3)) * RBF(
            length_scale=[0.2, 0.2, 0.5], length_scale_bounds=(0.01, 1.0)
        )
        n = len(self.ys)
        # doubling schedule (tune at n, 2n, 4n, ...) up to ``tune_max`` outcomes: sklearn's
        # marginal-likelihood optimisation took 8 s at n = 400 here, 0.2 s at n = 100
        tune = n >= self._next_tune and n <= self.tune_max
        m = GaussianProcessClassifier(
            kernel=kernel, random_state=0, optimizer="fmin_l_bfgs_b" if tune else None
        )
        m.fit(self.X[self.Xs], np.array(self.ys))
        if tune:
            self._next_tune = 2 * n
        self._kernel = m.kernel_
        f, var = m.latent_mean_and_variance(self.X)  # all grid points in one pass
        var = np.maximum(var, 1e-12)
        sd = np.sqrt(var)
        f_best = float(np.max(f[np.unique(self.Xs)]))
        z = (f - f_best - self.xi) / sd
        ei = (f - f_best - self.xi) * norm.cdf(z) + sd * norm.pdf(z)
        self.queue = [int(i) for i in np.argsort(-ei, kind="stable")[: self.refit]]
        # sklearn's predict_proba from the same latent moments (no second solve)
        alpha = 1.0 / (2.0 * var)
        gamma = LAMBDAS * f
        integrals = (
            np.sqrt(np.pi / alpha)
            * erf(gamma * np.sqrt(alpha / (alpha + LAMBDAS**2)))
            / (2.0 * np.sqrt(var * 2.0 * np.pi))
        )
        self._proba = (COEFS * integrals).sum(axis=0) + 0.5 * COEFS.sum()
        self.model = m
        self._since = 0

    def ask(self) -> int:
        if len(set(self.ys)) < 2:
            return int(self.rng.integers(len(self.grid)))
        if self.model is None or self._since >= self.refit or not self.queue:
            self._fit()
        self._since += 1
        return self.queue.pop(0)

    def tell(self, index: int, outcome: bool) -> None:
        self.Xs.append(int(index))
        self.ys.append(int(bool(outcome)))
        super().tell(index, outcome)

    def recommend(self) -> int:
        if self._proba is None:
            return super().recommend()
        p = np.where(self.interior, self._proba, -1.0)
        return int(np.argmax(p))
