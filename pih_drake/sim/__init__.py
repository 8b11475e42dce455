"""One episode: a perturbed insertion simulated in the Drake cell, and its outcome.

Modules: ``runner`` (``EpisodeRunner``: build the cell once, run many episodes; pydrake loads
when the first runner is built), ``perturbation`` (the grasp offset drawn per episode),
``surrogate`` (an analytic stand-in with the same interface, for learner studies) and
``replay_page`` (the self-contained HTML replay around Meshcat's page).
"""

from pih_drake.sim.runner import (
    REASONS,
    EpisodeResult,
    EpisodeRunner,
    SimSettings,
    load_sim_settings,
)

__all__ = ["REASONS", "EpisodeResult", "EpisodeRunner", "SimSettings", "load_sim_settings"]
