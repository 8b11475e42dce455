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
from pih_drake.study.runner import load_learn_state, run_resample, run_sequential_resample
from pih_drake.study.selection import candidates_table


def finish_learn(run: RunDir, cfg: StudyConfig, executor, learner, progress: bool = True) -> None:
    """After the learning loop: candidates, re-sampling, tables, figures, replays, report."""
    grid = cfg.grid.build()
    cands = candidates_table(learner, grid, cfg.resample.candidates)
    tables.write_candidates(run, cands)
    resample(run, cfg, executor, cands, progress)
    if cfg.report.replays:
        try:
            replay.replay_run(run, cfg)
        except replay.ReplayUnavailable as e:
            run.set_stage("replays", status="skipped", why=str(e))
    build_report(run, cfg)


def resample_and_report(run: RunDir, cfg: StudyConfig, executor, progress: bool = True) -> None:
    grid = cfg.grid.build()
    learner, _ = load_learn_state(run, cfg, grid)
    cands = candidates_table(learner, grid, cfg.resample.candidates)
    tables.write_candidates(run, cands)
    resample(run, cfg, executor, cands, progress)
    build_report(run, cfg)


def resample(run: RunDir, cfg: StudyConfig, executor, cands: list[dict], progress=True) -> None:
    """Re-sample the candidates: sequentially (the default) or ``candidates x repeats``."""
    indices = [c["index"] for c in cands]
    if cfg.resample.mode == "sequential":
        run_sequential_resample(run, cfg, executor, indices, progress)
    elif cfg.resample.repeats > 0:
        run_resample(run, cfg, executor, indices, cfg.resample.repeats, progress)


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
