"""The study's ``export`` command: a run's chosen parameter set (or any) exported for the robot.

A thin wrapper over ``pih_drake.robot.export`` with the same options: it writes the export folder,
``insertion.json`` (the data: times, joint angles, TCP poses), ``insertion.script`` (the
guarded URScript program), ``insertion.png`` (the path plot) and ``params.yaml`` (what they
are, and which run and grid point they come from).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from pih_drake.config import ConfigError
from pih_drake.params import ActionParams


def chosen_params(
    run_dir: str | Path, accept_unverified: bool = False
) -> tuple[ActionParams, Any, dict]:
    """The chosen parameter set of a learn run, its ``simulator`` config, and its table row."""
    from pih_drake.study.rundir import RunDir
    from pih_drake.study.summary import summarize

    run, cfg = RunDir.open(run_dir, accept_unverified=accept_unverified)
    if run.kind != "learn":
        raise ConfigError(f"RUN_DIR: {run_dir} is a {run.kind} run; export needs a learn run")
    s = summarize(run, cfg)
    if not s.batches:
        raise ConfigError(f"RUN_DIR: {run_dir} has no simulations yet")
    if s.chosen is None:
        raise ConfigError(f"RUN_DIR: {run_dir} has no candidates yet")
    return s.grid.params(s.chosen["index"]), cfg.simulator, s.chosen


def export(args, run_dir: str | Path | None = None) -> int:
    """The study's ``export`` command: ``pih_drake.robot.export``'s options plus an optional RUN_DIR.

    With RUN_DIR the run's chosen parameter set and scenario are exported (into
    RUN_DIR/export by default, with where they came from in params.yaml); otherwise
    ``--params``. Exit code 2 with one line on bad input, as ``python -m pih_drake.robot.export``.
    """
    from pih_drake.robot import export as exporter

    if (args.params is None) == (run_dir is None):
        raise ConfigError("export needs either RUN_DIR or --params")
    if run_dir is None:
        return exporter.run(args)
    from pih_drake.study.rundir import RunDir, model_phrases

    params, run_sim, chosen = chosen_params(
        run_dir, accept_unverified=getattr(args, "accept_unverified", False)
    )
    limit_N = run_sim.resolved_force_limit_N  # the robot stops where the episodes failed
    grasp, unknowns = model_phrases(run_sim, RunDir(run_dir).read_meta())
    info = {
        "run": str(Path(run_dir).resolve()),
        "grid_index": chosen["index"],
        "resampled_success": chosen["mean"] if chosen["n"] else None,
        "resampled_ci": chosen["ci"] if chosen["n"] else None,
        "resampled_n": chosen["n"],
        "certified": bool(chosen.get("certified")),
        "study_force_limit_N": limit_N,
        # what the success rate was measured under
        "perturbation": run_sim.perturbation.describe(),
        "grasp": grasp,
        "unknowns": unknowns,
    }
    if not info["certified"]:
        print(
            f"note: grid index {chosen['index']} is not certified"
            f" ({chosen.get('status') or 'the race has not reached the target'});"
            " params.yaml says so",
            file=sys.stderr,
        )
    return exporter.run(
        args,
        params=params,
        scenario=run_sim.scenario,
        folder=RunDir(run_dir).file("export"),
        info=info,
        force_limit_N=limit_N,
    )
