"""Re-record the committed replays of docs/runs/* with the current replay page.

The committed runs keep no sample logs or learner checkpoint, so ``python -m
pih_drake.study replay RUN`` (which derives the chosen and bad points from the learner)
cannot run on them. This script takes the replays a run recorded from its run.json (the
parameters, printed to 2 decimals, snapped to the run's grid, and the seeds of logged
episodes), records the chosen point and the first ``--bad`` bad points again with the same
seeds in Drake, labels them, deletes the other bad-point pages, writes replays/compare.html
(side by side, the paper's Figure 6), and rewrites the report's Replays section, run.json's
replays stage and report.html.

Run from the repository root:
``python docs/make_replays.py docs/runs/paper docs/runs/paper-fixed --bad 2``.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from pih_drake.sim import replay_page
from pih_drake.study import replay, report_html
from pih_drake.study.rundir import RunDir, atomic_write_text

WHAT = re.compile(
    r"^(?P<label>[^:]+): x (?P<x>\S+) mm, theta (?P<theta>\S+) deg, phi (?P<phi>\S+) deg,"
    r" seed (?P<seed>\d+): (?P<reason>\w+)$"
)


def _snap(grid, x_mm: float, theta_deg: float, phi_deg: float) -> int:
    """Grid index nearest to the (rounded) parameters, checked to be within rounding."""
    want = {"x_mm": x_mm, "theta_deg": theta_deg, "phi_deg": phi_deg}
    cols = [grid.names.index(n) for n in want if n in grid.names]
    target = np.array([want[grid.names[c]] for c in cols])
    d = np.abs(grid.points[:, cols] - target)
    i = int(np.argmin(d.max(axis=1)))
    if d[i].max() > 0.006:
        raise SystemExit(f"no grid point within rounding of {want} (nearest off by {d[i].max()})")
    return i


def rerecord(run_dir: Path, bad: int) -> list[str]:
    run, cfg = RunDir.open(run_dir)
    stage = run.stage("replays")
    grid = cfg.grid.build()
    entries = []
    for f, w in zip(stage["files"], stage["what"]):
        m = WHAT.match(w)
        if m is None:  # compare.html and anything not an episode
            continue
        i = _snap(grid, float(m["x"]), float(m["theta"]), float(m["phi"]))
        entries.append((f, m["label"], i, int(m["seed"])))
    keep = [e for e in entries if e[1] == "chosen"] + [e for e in entries if e[1] != "chosen"][:bad]
    kept = {e[0] for e in keep}
    for f, *_ in entries:
        if f not in kept:
            (run.path / f).unlink(missing_ok=True)
    spec = replay.drake_spec(None, cfg.simulator)
    jobs = [(grid.params(i), seed, run.path / f) for f, _, i, seed in keep]
    results = replay.record_episodes(spec, jobs)
    files, what = [], []
    for (f, label, _, seed), (p, _, out), r in zip(keep, jobs, results):
        atomic_write_text(out, replay_page.set_label(out.read_text(), label))
        files.append(f)
        what.append(replay.describe(label, p, seed, r["reason"]))
    compare = replay.write_compare(run, (run.path / files[0]).parent, files, what)
    files.append(str(compare.relative_to(run.path)))
    what.append(replay.COMPARE_WHAT)
    run.set_stage("replays", status="done", files=files, what=what)
    md = run.file("report.md")
    text = md.read_text()
    head = text[: text.index("## Replays")]
    lines = [f"- [{Path(f).stem}]({f}) ({w})" for f, w in zip(files, what)]
    atomic_write_text(md, head + "## Replays\n\n" + "\n".join(lines) + "\n")
    report_html.write_beside(md)
    return what


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run directories (docs/runs/...)")
    ap.add_argument("--bad", type=int, default=2, help="bad points to keep (default 2)")
    args = ap.parse_args(argv)
    for r in args.runs:
        for w in rerecord(r, args.bad):
            print(f"{r}: {w}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
