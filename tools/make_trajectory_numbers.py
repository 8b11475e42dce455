"""Write the joint-space numbers of docs/trajectory.md (the block between its markers).

Run from the repository root: ``python tools/make_trajectory_numbers.py`` (about 10 s: every
point of the paper grid is solved for each arm). ``--check`` exits 1 if the block is stale.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from pih_drake.cell.kinematics import fk_frames, load_arm
from pih_drake.cell.scenario import load_scenario
from pih_drake.params import ActionParams, ParameterGrid
from pih_drake.robot.export import build_export, to_urscript
from pih_drake.trajectory.movements import joint_path, plan_insertion

DOC = Path(__file__).resolve().parents[1] / "docs" / "trajectory.md"
BEGIN, END = "<!-- joint-numbers:begin -->", "<!-- joint-numbers:end -->"
EXAMPLE = ActionParams(1.2, 12.0, 0.0)


def end_configuration(arm: str) -> str:
    """The example's end configuration on the default branch, and where the elbow and wrist are."""
    sc = dataclasses.replace(load_scenario(), arm=arm)
    jp = joint_path(plan_insertion(EXAMPLE, sc), sc)
    q = jp.q[-1]
    F = fk_frames(q, load_arm(arm))
    qs = ", ".join(f"{v:.1f}" for v in np.degrees(q))
    return f"q = ({qs}) deg, elbow at z = {F[2, 2, 3]:.2f} m, wrist 1 at z = {F[3, 2, 3]:.2f} m"


def grid_ranges(arm: str) -> str:
    """Joint ranges, the largest joint speed and the wrist margin over the paper grid."""
    sc = dataclasses.replace(load_scenario(), arm=arm)
    kin = load_arm(arm)
    grid = ParameterGrid.paper()
    lo, hi = np.full(6, np.inf), np.full(6, -np.inf)
    qd, s5 = np.zeros(6), np.inf
    for i in range(len(grid)):
        jp = joint_path(plan_insertion(grid.params(i), sc), sc)
        lo, hi = np.minimum(lo, jp.q.min(0)), np.maximum(hi, jp.q.max(0))
        qd = np.maximum(qd, jp.qd_max)
        s5 = min(s5, float(np.abs(np.sin(jp.q[:, 4])).min()))
    ranges = ", ".join(
        f"q{j + 1} {np.degrees(lo[j]):.0f} to {np.degrees(hi[j]):.0f}" for j in range(6)
    )
    j = int(np.argmax(qd / kin.velocity))
    return (
        f"{ranges} deg; largest joint speed {qd[j]:.2f} rad/s (joint {j + 1}, limit "
        f"{kin.velocity[j]:.2f}); |sin q5| >= {s5:.3f}"
    )


def block() -> str:
    rows = ["| arm | end of x = 1.2, theta = 12, phi = 0 | over the 4025-point paper grid |",
            "| --- | --- | --- |"]  # fmt: skip
    for arm in ("ur5", "ur5e"):
        rows.append(f"| {load_arm(arm).model} | {end_configuration(arm)} | {grid_ranges(arm)} |")
    sc5e = dataclasses.replace(load_scenario(), arm="ur5e")
    n125 = len(to_urscript(build_export(EXAMPLE)).splitlines())
    n500 = len(to_urscript(build_export(EXAMPLE, sc5e)).splitlines())
    rows.append("")
    rows.append(
        f"The URScript program of that example has {n125} lines for the UR5 (125 Hz) and "
        f"{n500} for the UR5e (500 Hz)."
    )
    return "\n".join(rows)


def main(argv: list[str]) -> int:
    text = DOC.read_text()
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    new = text[:a] + "\n" + block() + "\n" + text[b:]
    if "--check" in argv:
        return 0 if new == text else 1
    DOC.write_text(new)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
