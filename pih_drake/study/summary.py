"""What a learn run chose, computed once: the one answer the report, replays and export share.

A :class:`RunSummary` holds the learner after the logged batches, those batches, the
separated best candidates, the re-sampling table (the paper's Table 1), the chosen set and
the bad points beside it. :func:`summarize` builds it from a run directory (replaying the
learner from its checkpoint and log) or from the learner a process already holds (the end of
``learn``); :meth:`RunSummary.resampled` updates it after more re-sampling episodes were
logged (the learner and its candidates stay). The rules themselves are
``pih_drake.study.selection``'s pure functions.
"""

from __future__ import annotations

from dataclasses import dataclass

from pih_drake.params import ParameterGrid
from pih_drake.study import selection
from pih_drake.study.config import StudyConfig
from pih_drake.study.rundir import RunDir
from pih_drake.study.runner import load_learn_state, logged_batches


@dataclass(frozen=True)
class RunSummary:
    """A learn run's outcome as its files say (see the module docstring).

    Attributes:
        grid: the run's parameter grid.
        learner: the learner after the logged batches.
        batches: the complete logged learn batches (lists of log rows).
        candidates: the separated best candidates (``selection.candidates_table``).
        resample_rows: the logged re-sampling episodes.
        table: per candidate, learner estimate and re-sampled result
            (``selection.resample_table``).
        chosen: the chosen row of ``table`` (``selection.choose``); ``None`` without candidates.
        bad: grid indices of the bad points next to the chosen one (``selection.bad_points``).
    """

    grid: ParameterGrid
    learner: object
    batches: list[list[dict]]
    candidates: list[dict]
    resample_rows: list[dict]
    table: list[dict]
    chosen: dict | None
    bad: list[int]

    @property
    def rows(self) -> list[dict]:
        """The learn log's rows of the complete batches, in order."""
        return [r for b in self.batches for r in b]

    def resampled(self, run: RunDir, cfg: StudyConfig) -> RunSummary:
        """The summary with the re-sampling episodes logged since (same learner and candidates)."""
        return _choose(cfg, self.grid, self.learner, self.batches, self.candidates, run)


def _choose(cfg, grid, learner, batches, candidates, run: RunDir) -> RunSummary:
    resample_rows = run.log("resample").read()
    table = selection.resample_table(cfg, candidates, resample_rows)
    chosen = selection.choose(table)
    rows = [r for b in batches for r in b]
    near = chosen["index"] if chosen else 0
    bad = selection.bad_points(learner, grid, rows, near, cfg.report.bad_points)
    return RunSummary(grid, learner, batches, candidates, resample_rows, table, chosen, bad)


def summarize(run: RunDir, cfg: StudyConfig, learner=None) -> RunSummary:
    """The summary of a learn run.

    Args:
        run, cfg: the run directory and its resolved config.
        learner: the learner after the run's logged batches, if the caller holds it (the
            end of ``learn``); otherwise it is rebuilt from the checkpoint and the log.

    Raises:
        RunDirError: the log and the learner disagree (code or config changed).
    """
    grid = cfg.grid.build()
    if learner is None:
        learner, batches = load_learn_state(run, cfg, grid)
    else:
        batches = logged_batches(run)
    candidates = selection.candidates_table(learner, grid, cfg.resample.candidates)
    return _choose(cfg, grid, learner, batches, candidates, run)


__all__ = ["RunSummary", "summarize"]
