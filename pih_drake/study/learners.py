"""The study's view of ``pih_drake.learning``: build a learner from a config."""

from __future__ import annotations

import numpy as np

from pih_drake.params import ParameterGrid
from pih_drake.study.config import StudyConfig
from pih_drake.study.seeds import stage_rng


def make_representation(cfg: StudyConfig):
    from pih_drake import learning

    lc = cfg.learner
    if lc.representation == "kde":
        return learning.KDERepresentation(bandwidth=tuple(lc.bandwidth), z=lc.z)
    if lc.representation == "wilson":
        return learning.WilsonRepresentation(z=lc.z)
    return learning.NaiveSampling(z=lc.z)


def make_learner(cfg: StudyConfig, grid: ParameterGrid):
    """A fresh learner, seeded from the study seed (its own stream)."""
    from pih_drake.learning import EliminationLearner

    return EliminationLearner(grid, make_representation(cfg), rng=stage_rng(cfg.seed, "learner"))


def candidate_count(learner) -> int:
    return int(len(learner.candidates()))


def best(learner, k: int) -> np.ndarray:
    return np.asarray(learner.best(k=k), dtype=int)
