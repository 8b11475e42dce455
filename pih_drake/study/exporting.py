"""``export``: the trajectory files of a parameter set (or of a run's chosen one) for the robot.

Thin wrapper over ``pih_drake.export`` (the trajectory module's exporter).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from pih_drake.config import ConfigError
from pih_drake.params import ActionParams


def chosen_params(run_dir: str | Path) -> tuple[ActionParams, str]:
    """The chosen parameter set of a finished learn run, and a label for file names."""
    from pih_drake.study import finish
    from pih_drake.study.rundir import RunDir
    from pih_drake.study.runner import load_learn_state

    run, cfg = RunDir.open(run_dir)
    grid = cfg.grid.build()
    learner, _ = load_learn_state(run, cfg, grid)
    cands = finish.candidates_table(learner, grid, cfg.resample.candidates)
    chosen = finish.choose(finish.resample_table(cfg, cands, run.log("resample").read()))
    if chosen is None:
        raise ConfigError(f"RUN_DIR: {run_dir} has no candidates yet")
    return grid.params(chosen["index"]), cfg.simulator.scenario


def export(params=None, run_dir=None, out=None, scenario=None) -> list[str]:
    if importlib.util.find_spec("pih_drake.export") is None:
        raise ConfigError("export needs pih_drake.export (the trajectory exporter), not installed")
    from pih_drake import export as exporter

    if params is None:
        params, run_scenario = chosen_params(run_dir)
        scenario = scenario or run_scenario
        out = out or str(Path(run_dir) / "export")
    out = Path(out or "export")
    return [str(p) for p in exporter.export(params, out, scenario=scenario)]
