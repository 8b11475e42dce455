"""Experiment: the three movements with the leading rim already inside the bore.

The planned path (pih_drake.trajectory) ends movement 1 when the leading rim reaches the
entry-face plane; movement 2 (rotation about a point y = 10 mm behind the end face) then
moves the rim back out of the bore (for theta < atan(R / y) = 31 deg), so the fitting's
compliance is only reached through the sharp entry edge. This variant shifts the whole path
``--depth`` deeper along -z_H, so the rim is inside the bore during the rotation, and
compares the success along x at a few tilts with the planned path.

    nice /work/venv/bin/python benchmarks/variant_rim_in.py [--depth 2] [--seeds 8]
"""

from __future__ import annotations

import argparse

import numpy as np

from pih_drake import trajectory as T
from pih_drake.params import ActionParams, ParameterGrid
from pih_drake.sim import EpisodeRunner


def shifted_joint_path(runner: EpisodeRunner, p: ActionParams, depth_m: float):
    sc = runner.scenario
    path = T.plan_insertion(p, sc, runner.timing)
    t, X_HP = path.sample()
    X_HP = X_HP.copy()
    X_HP[:, 2, 3] -= depth_m
    X_BF = T.flange_poses(T.tcp_poses(X_HP, sc.X_BH, sc.X_TP), sc.X_FT)
    q, _, _ = T.follow_branch(t, X_BF)
    return t, q, X_HP


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--depth", type=float, default=2.0, help="extra depth, mm")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--theta-index", type=int, nargs="+", default=[8, 12])
    a = ap.parse_args()
    r = EpisodeRunner()
    g = ParameterGrid.paper()
    xs, ths = g.axes[0].values, g.axes[1].values
    for ti in a.theta_index:
        th = ths[ti]
        print(
            f"theta {th:.2f} deg (planned path ends on the bore axis at x = "
            f"{-10 * np.sin(np.radians(th)):.2f} mm)"
        )
        for xi in range(4, 26):
            p = ActionParams(xs[xi], th, 0.0)
            base = [r.run(p, s) for s in range(a.seeds)]
            t, q, X = shifted_joint_path(r, p, a.depth * 1e-3)
            var = [r.run_joint_path(p, s, t, q, X_HP=X) for s in range(a.seeds)]
            print(
                f"  x {xs[xi]:6.2f}: planned {sum(b.success for b in base)}/{a.seeds} "
                f"(travel {max(b.peak_travel_m for b in base) * 1e3:.2f} mm)   rim {a.depth:g} mm "
                f"in: {sum(v.success for v in var)}/{a.seeds} (travel "
                f"{max(v.peak_travel_m for v in var) * 1e3:.2f} mm, F "
                f"{max(v.peak_force_N for v in var):.0f} N, "
                f"{sorted({v.reason for v in var})})",
                flush=True,
            )


if __name__ == "__main__":
    main()
