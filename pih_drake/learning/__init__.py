"""Online action learning over a parameter grid (paper sections 3 and 4).

No simulator inside: the learner talks to any simulator through ``ask``/``tell``.

``REPRESENTATIONS`` (kind -> class) and ``LEARNERS`` (class name -> class) are the one
registry of names: the study config, the CLI and saved learner states use them. Classes
register themselves when defined; importing this package defines them all.
"""

import inspect

# Beyond the paper (benchmarks/compare_learners.py, docs/compare_learners.md). The study
# default is OnlineCVLearner with the KDE representation; the others are options.
from pih_drake.learning.adaptive import AdaptiveKDERepresentation  # noqa: E402, I001
from pih_drake.learning.base import REPRESENTATIONS, Representation, representation_from_config
from pih_drake.learning.batch import BatchAwareLearner  # noqa: E402
from pih_drake.learning.binomial import normal_approx_interval, wilson_interval
from pih_drake.learning.candidates import separated_best
from pih_drake.learning.history import History, figure4_metrics, rolling_success
from pih_drake.learning.kde import PAPER_BANDWIDTH, KDERepresentation, kde_interval
from pih_drake.learning.learner import (
    LEARNERS,
    EliminationLearner,
    consideration_mask,
    learner_from_state,
    load_learner,
    save_learner,
)
from pih_drake.learning.naive import NaiveSampling
from pih_drake.learning.normal import NormalApproxRepresentation
from pih_drake.learning.online_cv import OnlineCVLearner  # noqa: E402
from pih_drake.learning.stopping import StopConfig, StopDecision, StopRule, waiting_for
from pih_drake.learning.wilson import WilsonRepresentation
from pih_drake.learning.wilson_kde import WilsonKDERepresentation  # noqa: E402

#: Representations with a kernel bandwidth (online CV applies to them).
KERNEL_REPRESENTATIONS = tuple(
    kind
    for kind, cls in REPRESENTATIONS.items()
    if "bandwidth" in inspect.signature(cls).parameters
)

__all__ = [
    "KERNEL_REPRESENTATIONS",
    "LEARNERS",
    "PAPER_BANDWIDTH",
    "REPRESENTATIONS",
    "AdaptiveKDERepresentation",
    "BatchAwareLearner",
    "EliminationLearner",
    "History",
    "KDERepresentation",
    "NaiveSampling",
    "NormalApproxRepresentation",
    "OnlineCVLearner",
    "Representation",
    "StopConfig",
    "StopDecision",
    "StopRule",
    "WilsonKDERepresentation",
    "WilsonRepresentation",
    "consideration_mask",
    "figure4_metrics",
    "kde_interval",
    "learner_from_state",
    "load_learner",
    "normal_approx_interval",
    "representation_from_config",
    "rolling_success",
    "save_learner",
    "separated_best",
    "waiting_for",
    "wilson_interval",
]
