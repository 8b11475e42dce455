"""The study's view of ``pih_drake.learning``: build a learner from a config."""

from __future__ import annotations

import inspect

import numpy as np

from pih_drake import learning
from pih_drake.params import ParameterGrid
from pih_drake.study.config import StudyConfig
from pih_drake.study.seeds import stage_rng


def make_learner(cfg: StudyConfig, grid: ParameterGrid):
    """A fresh learner, seeded from the study seed (its own stream).

    ``naive`` is the naive sweep (every point in turn, random order) with binomial
    estimates, under the same interface. The others are the paper's elimination learner
    with that representation, re-selecting its bandwidth online
    (``bandwidth_selection: online_cv``) or choosing batches batch-aware
    (``selection: batch_aware``) if the config says so.
    """
    lc = cfg.learner
    rng = stage_rng(cfg.seed, "learner")
    if lc.representation == "naive":
        return learning.NaiveSampling(grid, rng=rng, z=lc.z)
    cls = learning.REPRESENTATIONS[lc.representation]
    settings = {"bandwidth": tuple(lc.bandwidth), "scales": lc.adaptive_scales, "z": lc.z}
    accepted = inspect.signature(cls).parameters
    rep = cls(**{k: v for k, v in settings.items() if k in accepted})
    if lc.online_cv:
        return learning.OnlineCVLearner(grid, rep, rng=rng, first=lc.cv_first)
    if lc.selection == "batch_aware":
        return learning.BatchAwareLearner(grid, rep, rng=rng)
    return learning.EliminationLearner(grid, rep, rng=rng)


def candidate_count(learner) -> int:
    return int(len(learner.candidates()))


def best(learner, k: int) -> np.ndarray:
    """The separated best ``k`` points (the paper's re-sampling rule)."""
    return np.asarray(learner.best(k=k), dtype=int)
