"""The end of each stage: what runs after the simulations of learn, naive and bandwidth.

learn: candidates, re-sampling, replays, report (``finish_learn``); resample: candidates,
re-sampling, report; naive: its table, figure and report; bandwidth: the cross-validated
bandwidth, a config with it and a report.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pih_drake.files import atomic_write_text
from pih_drake.study import replay, report_html, tables
from pih_drake.study.config import StudyConfig
from pih_drake.study.report import build_naive_report, build_report
from pih_drake.study.rundir import RunDir
from pih_drake.study.runner import run_resample, run_sequential_resample
from pih_drake.study.summary import RunSummary, summarize


def finish_learn(run: RunDir, cfg: StudyConfig, executor, learner, progress: bool = True) -> None:
    """After the learning loop: candidates, re-sampling, tables, figures, replays, report.

    ``learner`` is the loop's own, after the last batch: the run's summary starts from it
    instead of replaying the log again.
    """
    summary = resample(run, cfg, executor, summarize(run, cfg, learner), progress)
    if cfg.report.replays:
        try:
            replay.replay_run(run, cfg, summary=summary)
        except replay.ReplayUnavailable as e:
            run.set_stage("replays", status="skipped", why=str(e))
    build_report(run, cfg, summary=summary)


def resample_and_report(run: RunDir, cfg: StudyConfig, executor, progress: bool = True) -> None:
    """The ``resample`` command: re-sample a run's candidates (with the options now in
    force), then its report."""
    summary = resample(run, cfg, executor, summarize(run, cfg), progress)
    build_report(run, cfg, summary=summary)


def resample(
    run: RunDir, cfg: StudyConfig, executor, summary: RunSummary, progress=True
) -> RunSummary:
    """Re-sample the summary's candidates: sequentially (the default) or ``candidates x
    repeats``; the summary with the episodes logged."""
    tables.write_candidates(run, summary.candidates)
    indices = [c["index"] for c in summary.candidates]
    if cfg.resample.mode == "sequential":
        run_sequential_resample(run, cfg, executor, indices, progress)
    elif cfg.resample.repeats > 0:
        run_resample(run, cfg, executor, indices, cfg.resample.repeats, progress)
    return summary.resampled(run, cfg)


# --- naive ---------------------------------------------------------------------------------
def finish_naive(run: RunDir, cfg: StudyConfig, rows: list[dict]) -> Path:
    """After the naive sweep: its table, figure and report."""
    return build_naive_report(run, cfg, rows)


# --- bandwidth -----------------------------------------------------------------------------
def finish_bandwidth(run: RunDir, cfg: StudyConfig, rows: list[dict], write_config: str | None):
    """Cross-validate a bandwidth per repetition; write bandwidth.csv and a config with it."""
    import yaml

    from pih_drake.config import to_dict
    from pih_drake.learning.bandwidth import select_bandwidth

    grid = cfg.grid.build()
    names = grid.names
    results = []
    for rep in range(cfg.bandwidth.repetitions):
        sub = [r for r in rows if r["repetition"] == rep]
        idx = np.array([r["index"] for r in sub], dtype=int)
        y = np.array([r["success"] for r in sub], dtype=bool)
        res = select_bandwidth(grid, idx, y, initial=tuple(cfg.learner.bandwidth))
        results.append(np.asarray(res.bandwidth, dtype=float))
    H = np.array(results)
    h_mean = H.mean(axis=0)
    header = ["repetition", *names]
    table = [[i, *map(float, h)] for i, h in enumerate(H)] + [["mean", *map(float, h_mean)]]
    atomic_write_text(run.file("bandwidth.csv"), tables.csv_text(header, table))
    data = to_dict(cfg)
    data["learner"]["bandwidth"] = [round(float(v), 4) for v in h_mean]
    data["learner"]["bandwidth_selection"] = "fixed"  # keep the bandwidth it paid for
    data["learner"]["batch_size"] = None
    data["output"] = {"root": cfg.output.root, "run_dir": None}
    text = (
        f"# Study config with the cross-validated bandwidth of run {run.path.name}\n"
        + yaml.safe_dump(data, sort_keys=False)
    )
    atomic_write_text(run.file("bandwidth.yaml"), text)
    if write_config:
        atomic_write_text(Path(write_config), text)
    lines = [
        f"# Bandwidth selection: {cfg.name}",
        "",
        f"Leave-one-out cross-validation (equation 10) on {cfg.bandwidth.repetitions} x "
        f"{cfg.bandwidth.samples} uniformly drawn samples ({cfg.simulator.backend}).",
        "",
        "| repetition | " + " | ".join(names) + " |",
        "| --- | " + " | ".join("---" for _ in names) + " |",
    ]
    for row in table:
        lines.append(f"| {row[0]} | " + " | ".join(f"{v:.3f}" for v in row[1:]) + " |")
    lines += [
        "",
        "Config with it: [bandwidth.yaml](bandwidth.yaml)"
        + (f", also written to `{write_config}`." if write_config else "."),
    ]
    atomic_write_text(run.file("report.md"), "\n".join(lines) + "\n")
    report_html.write_beside(run.file("report.md"))
    return h_mean
