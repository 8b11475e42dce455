"""The fixed model of every run before the real-cell defaults (the weld, nothing drawn):
the model the pinned episodes of tests/data were made on."""

from __future__ import annotations

import dataclasses


def fixed_setup(**changes):
    """``(scenario, settings)`` of the fixed model, the settings with ``changes``."""
    from pih_drake.cell.scenario import load_scenario
    from pih_drake.sim.settings import fixed_model, load_sim_settings

    scenario, settings = fixed_model(load_scenario(), load_sim_settings())
    return scenario, dataclasses.replace(settings, **changes)


def fixed_runner(**changes):
    """An ``EpisodeRunner`` of the fixed model, its settings with ``changes``."""
    from pih_drake.sim.runner import EpisodeRunner

    return EpisodeRunner(*fixed_setup(**changes))
