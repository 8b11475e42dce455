"""Online action learning over a parameter grid (paper sections 3 and 4).

No simulator inside: the learner talks to any simulator through ``ask``/``tell``.
"""

from pih_drake.learning.base import Representation, representation_from_config
from pih_drake.learning.binomial import normal_approx_interval, wilson_interval
from pih_drake.learning.candidates import ResampleResult, resample, separated_best
from pih_drake.learning.history import History, figure4_metrics, rolling_success
from pih_drake.learning.kde import PAPER_BANDWIDTH, KDERepresentation, kde_interval
from pih_drake.learning.learner import EliminationLearner, consideration_mask
from pih_drake.learning.naive import NaiveSampling, NormalApproxRepresentation
from pih_drake.learning.wilson import WilsonRepresentation

__all__ = [
    "PAPER_BANDWIDTH",
    "EliminationLearner",
    "History",
    "KDERepresentation",
    "NaiveSampling",
    "NormalApproxRepresentation",
    "Representation",
    "ResampleResult",
    "WilsonRepresentation",
    "consideration_mask",
    "figure4_metrics",
    "kde_interval",
    "normal_approx_interval",
    "representation_from_config",
    "resample",
    "rolling_success",
    "separated_best",
    "wilson_interval",
]

# Beyond the paper (benchmarks/compare_learners.py, docs/compare_learners.md). The study
# default is OnlineCVLearner with the KDE representation; the others are options.
from pih_drake.learning.adaptive import AdaptiveKDERepresentation  # noqa: E402
from pih_drake.learning.batch import BatchAwareLearner  # noqa: E402
from pih_drake.learning.online_cv import OnlineCVLearner  # noqa: E402
from pih_drake.learning.wilson_kde import WilsonKDERepresentation  # noqa: E402

__all__ += [
    "AdaptiveKDERepresentation",
    "BatchAwareLearner",
    "OnlineCVLearner",
    "WilsonKDERepresentation",
]
