"""``study status RUN``: what a learn run knows now, running or stopped, live or archived.

Reads the run's files only (never takes the run lock, never writes): the learner is
replayed from the checkpoint and the log's complete batches (``stages.learn_loop.load_learn_loop``),
which is what the run itself holds after those batches, with the stopping rule's checks.
A live run may append a batch while this reads: the text is then that of the batches
complete when the log was read.
"""

from __future__ import annotations

from pih_drake.study.config import StudyConfig
from pih_drake.study.rundir import RunDir, model_phrases
from pih_drake.study.selection import RATE_INTERVAL, level_pct, rate_cell, rate_text
from pih_drake.study.stages.learn_loop import load_learn_loop
from pih_drake.study.summary import summarize


def _pct(p: float) -> str:
    return f"{100 * p:.1f}"


def _unknowns_lines(cfg: StudyConfig, run: RunDir | None = None) -> list[str]:
    grasp, text = model_phrases(cfg.simulator, run.read_meta() if run is not None else None)
    lines = [] if grasp is None else [f"grasp: {grasp}"]
    return lines + ([] if text is None else [f"unknowns: {text}"])


def status_lines(run: RunDir, cfg: StudyConfig) -> list[str]:
    """The status text of a learn run, one line each (:mod:`pih_drake.study.status`)."""
    learner, batches, loop = load_learn_loop(run, cfg)
    stage = run.stage("learn")
    stop = cfg.learn.stop
    n = loop.done
    lines = [
        f"run: {run.path} ({cfg.name}, learn {stage.get('status', 'not started')},"
        f" {n} learning simulations of at most {loop.cap})",
        f"perturbation: {cfg.simulator.perturbation.describe()}",
        *_unknowns_lines(cfg, run),
        f"stopping rule: learn.stop.kind {stop.kind}"
        + (
            f" (floor {stop.floor}, a check every {stop.every}, top {stop.top} over"
            f" {stop.window} checks, leader half-width <= {stop.settled_half_width:g},"
            f" target {stop.target:g})"
            if stop.kind != "iterations"
            else ""
        ),
    ]
    if loop.stopped is not None:
        lines.append(f"learning stopped after {n}: {loop.stopped.reason}")
    else:
        lines.append("learning goes on; the rule waits for:")
        lines += [f"  - {w}" for w in loop.rule.decision().waiting]
    summary = summarize(run, cfg, learner, batches)  # the one read model, as report reads it
    table = summary.table
    names = [a.name for a in summary.grid.axes]
    lines += ["", "candidates (the race starts with these; learner estimate +- half-width):"]
    interval = f"{level_pct(cfg.learner.z):g} % {RATE_INTERVAL}"
    head = (
        "  #  index  "
        + "  ".join(f"{k:>9}" for k in names)
        + f"  learner [%]    re-sampled: k/n, rate [%] ({interval})"
    )
    lines.append(head)
    for t in table:
        res = f"{t['successes']}/{t['n']}" if t["n"] else "-"
        if t["n"]:
            res += f", {rate_cell(t['successes'], t['n'], cfg.learner.z)}"
        if t.get("status"):
            res += f" {t['status']}"
        lines.append(
            f"  {t['rank']:<2} {t['index']:>6}  "
            + "  ".join(f"{t[k]:9.3f}" for k in names)
            + f"  {_pct(t['estimate']):>5} +- {_pct(t['half_width']):<5}  {res}"
        )
    lines.append("")
    lines.append(best_line(cfg, summary.chosen, bool(summary.resample_rows)))
    return lines


def best_line(cfg: StudyConfig, chosen: dict | None, resampled: bool) -> str:
    """One line: the best parameter set so far, and how sure it is."""
    if chosen is None:
        return "best so far: none (no separated candidate yet)"
    at = ", ".join(f"{k} = {chosen[k]:.3f}" for k in ("x_mm", "theta_deg", "phi_deg", "y_mm"))
    if chosen.get("certified"):
        how = (
            f"certified: success >= {_pct(cfg.resample.target)} % with"
            f" {_pct(cfg.resample.confidence)} % confidence"
        )
    elif resampled and chosen["n"]:
        rate = rate_text(chosen["successes"], chosen["n"], cfg.learner.z)
        # the race's word on it (a failed confirmation is final), else it is still open
        why = chosen.get("status") or "yet"
        how = f"re-sampled {rate}, not certified ({why})"
    else:
        how = (
            f"learner estimate {_pct(chosen['estimate'])} +- {_pct(chosen['half_width'])} %,"
            " not re-sampled yet"
        )
    return f"best so far: {at} (grid index {chosen['index']}; {how})"
