"""The logged successes whose pipe slid furthest in the pads, run again with today's grasp.

Until the pads held a slid pipe (``pih_drake.cell.grasp.StickPoints``), the compliant grasp's
clamped PD pushed it back once the load dropped. This takes the successes of run directories
made so (docs/runs/real-cell-map and real-cell at commit 4d1528f, in a worktree of it: ``git
worktree add DIR 4d1528f``), ranks them by their final slip over
the elastic range (the slip limit over the stiffness, at the episode's drawn scales), re-runs
the ``--n`` first at today's defaults with the same seeds and prints each outcome, and the
count that changed.

    python -m investigations.slid_successes [--n 60] RUN [RUN ...]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from pih_drake.params import ActionParams
from pih_drake.study.rundir import RunDir


def slid_share(diag: dict, grasp) -> float:
    """The larger of the final axial and pivot slip over their elastic ranges (``grasp_reach``
    of ``grasp`` at the episode's drawn scales)."""
    from pih_drake.cell.grasp import grasp_reach

    axial_m, pivot_rad = grasp_reach(
        grasp, diag["draw.grasp_stiffness_scale"], diag["draw.grasp_slip_scale"]
    )
    return max(
        abs(diag["grasp_slip_axial_mm"]) / (axial_m * 1e3),
        abs(diag["grasp_slip_pivot_deg"]) / math.degrees(pivot_rad),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--n", type=int, default=60)
    a = ap.parse_args()
    from pih_drake.sim.runner import EpisodeRunner

    runner = EpisodeRunner()
    g = runner.scenario.gripper.grasp
    rows = []
    for path in a.runs:
        run, _ = RunDir.open(path)
        for stage in ("learn", "resample", "naive"):
            rows += [
                r
                for r in run.log(stage).read()
                if r["success"] and "grasp_slip_axial_mm" in r["diag"]
            ]
    rows.sort(key=lambda r: slid_share(r["diag"], g), reverse=True)
    changed = 0
    for r in rows[: a.n]:
        res = runner.run(
            ActionParams(r["x_mm"], r["theta_deg"], r["phi_deg"], r["y_mm"]), r["seed"]
        )
        changed += (res.success, res.reason) != (r["success"], r["reason"])
        print(
            f"index {r['index']} seed {r['seed']}: slid {slid_share(r['diag'], g):.2f}x the"
            f" elastic range, logged {r['reason']}, now {res.reason} ({res.decided_by})"
        )
    print(f"{changed} of {min(a.n, len(rows))} changed outcome ({len(rows)} logged successes)")


if __name__ == "__main__":
    main()
