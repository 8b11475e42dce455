"""Export an insertion for the real UR5: JSON (data) and URScript (a servoj program).

Usage::

    python -m pih_drake.export --x 1.2 --theta 12 --phi 0 --format urscript [--out FILE]

The study CLI wraps the same code (``add_arguments`` / ``run``) as
``python -m pih_drake.study export``. Both formats come from one ``InsertionExport``: the
ideal path of ``trajectory.plan_insertion`` mapped through the cell (X_BH, X_TP, X_FT) to the
TCP and solved for joint angles on one continuous IK branch (``trajectory.joint_path``),
with reach, joint-limit and joint-speed checks.

URScript: one ``movej`` to the approach start, then one ``servoj`` per controller cycle
(125 Hz on CB3, 500 Hz on e-Series) replaying the joint path exactly; docs/trajectory.md
explains why servoj rather than movel with blends. Pure Python: no pydrake import.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pih_drake.config import ConfigError, to_dict
from pih_drake.kinematics import BRANCH_NAMES, KinematicsError, default_ur5
from pih_drake.params import ActionParams, ParameterError
from pih_drake.scenario import Scenario, load_scenario
from pih_drake.trajectory import (
    InsertionPath,
    JointPath,
    MotionTiming,
    PlanningError,
    joint_path,
    load_motion,
    plan_insertion,
)

FORMAT_NAME = "pih_drake.insertion"
FORMAT_VERSION = 1

#: servoj settings: lookahead_time in [0.03, 0.2] s smooths the stream (and delays it),
#: gain in [100, 2000] is the position-tracking stiffness; these are UR's usual values.
SERVOJ_LOOKAHEAD_S = 0.1
SERVOJ_GAIN = 300
#: Joint-space move to the approach start (rad/s^2, rad/s): slow, the operator watches it.
MOVEJ_ACCEL = 0.5
MOVEJ_SPEED = 0.25
#: Controller rates accepted for the servoj stream (CB3: 125 Hz, e-Series: 500 Hz).
CONTROLLER_RATES_HZ = (125.0, 500.0)


@dataclass(frozen=True)
class InsertionExport:
    """Everything exported for one parameter set."""

    params: ActionParams
    scenario: Scenario
    timing: MotionTiming
    path: InsertionPath
    joints: JointPath
    rate_hz: float

    @property
    def times(self) -> np.ndarray:
        return self.joints.times

    @property
    def ideal_parts_enter_bore(self) -> bool:
        """Whether the ideal pipe gets into the bore: its tip goes in at first touch (it does
        not land on the entry face) and movement 3 runs no lower than the clearance allows
        (the fitting can slide up to meet a pipe above its axis, never down)."""
        return (not self.path.touches_face) and (
            self.path.final_offset_m >= -self.scenario.clearance_m
        )

    @property
    def q(self) -> np.ndarray:
        return self.joints.q


def build_export(
    params,
    scenario: Scenario | None = None,
    timing: MotionTiming | None = None,
    rate_hz: float = 125.0,
    q_seed=None,
    kin=None,
) -> InsertionExport:
    """Plan, map to the robot and solve the joints for one parameter set.

    Raises:
        ParameterError, PlanningError, UnreachableError, KinematicsError: one-line errors.
    """
    if rate_hz not in CONTROLLER_RATES_HZ:
        allowed = ", ".join(f"{r:g}" for r in CONTROLLER_RATES_HZ)
        raise PlanningError(f"rate_hz must be a controller rate ({allowed}), got {rate_hz!r}")
    sc = scenario if scenario is not None else load_scenario()
    tm = timing if timing is not None else load_motion()
    path = plan_insertion(params, sc, tm, rate_hz=rate_hz)
    jp = joint_path(path, sc, rate_hz=rate_hz, q_seed=q_seed, kin=kin, uniform=True)
    return InsertionExport(path.params, sc, tm, path, jp, float(rate_hz))


def pose_vector(X: np.ndarray) -> np.ndarray:
    """UR pose vectors ``[x, y, z, rx, ry, rz]`` (m, axis-angle rad) of poses (..., 4, 4)."""
    X = np.asarray(X, dtype=float)
    rv = Rotation.from_matrix(X[..., :3, :3].reshape(-1, 3, 3)).as_rotvec()
    return np.concatenate([X[..., :3, 3].reshape(-1, 3), rv], axis=1).reshape(X.shape[:-2] + (6,))


# --- JSON ---------------------------------------------------------------------------------
def to_json_data(ex: InsertionExport) -> dict:
    """Plain data of an export (see docs/trajectory.md for the fields)."""
    sc, path, jp = ex.scenario, ex.path, ex.joints
    kin = default_ur5()
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "units": {
            "length": "m",
            "angle": "rad",
            "time": "s",
            "parameters": "x_mm, y_mm in mm; theta_deg, phi_deg in degrees",
            "poses": "4x4 homogeneous matrices, row-major nested lists",
            "pose_vectors": "UR style [x, y, z, rx, ry, rz], rotation as axis-angle",
        },
        "frames": {
            "B": "UR5 base = DH frame 0",
            "F": "flange = DH frame 6",
            "T": "tool centre point, fixed in F",
            "P": "pipe end face, +z along the pipe axis out of the end face",
            "H": "hole entry, +z out of the bore towards the pipe, +x world up",
        },
        "parameters": ex.params.as_dict(),
        "timing": to_dict(ex.timing),
        "cell": {
            "X_BH": sc.X_BH.tolist(),
            "X_FT": sc.X_FT.tolist(),
            "X_TP": sc.X_TP.tolist(),
            "pipe": to_dict(sc.pipe),
            "fitting": to_dict(sc.fitting),
        },
        "robot": {
            "model": "UR5",
            "dh": to_dict(kin.dh),
            "ik_branch": int(jp.branch),
            "ik_branch_name": BRANCH_NAMES[jp.branch],
            "max_joint_speed_rad_s": jp.qd_max.tolist(),
        },
        "ideal_path": {
            "final_offset_m": path.final_offset_m,
            "radial_clearance_m": sc.clearance_m,
            "ideal_parts_enter_bore": ex.ideal_parts_enter_bore,
            "rotation_point_in_H_m": path.rotation_point.tolist(),
        },
        "rate_hz": ex.rate_hz,
        "duration_s": path.duration,
        "sampling": "uniform steps of 1/rate_hz; the last sample (at or just after the end of "
        "movement 3) holds the end pose",
        "segments": [{"name": n, "t_start": a, "t_end": b} for n, a, b in path.segments],
        "times": jp.times.tolist(),
        "pipe_poses_in_H": path.poses_at(jp.times).tolist(),
        "tcp_poses": jp.X_BT.tolist(),
        "tcp_pose_vectors": pose_vector(jp.X_BT).tolist(),
        "joint_positions": jp.q.tolist(),
    }


def to_json(ex: InsertionExport) -> str:
    """JSON text of an export (floats at full precision)."""
    return json.dumps(to_json_data(ex), indent=1) + "\n"


# --- URScript -------------------------------------------------------------------------------
def _vec(v) -> str:
    return "[" + ", ".join(f"{float(x):.10f}" for x in v) + "]"


def to_urscript(ex: InsertionExport) -> str:
    """A URScript program replaying the joint path with servoj at ``ex.rate_hz``."""
    p, sc, path, jp = ex.params, ex.scenario, ex.path, ex.joints
    tcp = pose_vector(sc.X_FT)
    seg_idx = path.segment_index(jp.times)
    lines = [
        "def pih_insertion():",
        "  # Generated by pih_drake.export: the paper's three-movement insertion (docs/trajectory.md).",
        f"  # parameters: x={p.x_mm:g} mm, theta={p.theta_deg:g} deg, phi={p.phi_deg:g} deg,"
        f" y={p.y_mm:g} mm",
        f"  # duration {path.duration:.4f} s, {len(jp.times)} samples at {ex.rate_hz:g} Hz,"
        f" IK branch {BRANCH_NAMES[jp.branch]}",
        f"  # movement 3 runs {path.final_offset_m * 1e3:+.3f} mm off the bore axis (radial clearance"
        f" {sc.clearance_m * 1e3:.3f} mm): ideal parts "
        + ("enter the bore." if ex.ideal_parts_enter_bore else "hit the entry face!"),
        "  # units: rad, s, m. Joint angles = UR5 DH angles = controller joint angles.",
        "  # Start near the approach start: the movej below goes there in joint space.",
        f"  set_tcp(p{_vec(tcp)})",
        '  textmsg("pih_drake: moving to the approach start")',
        f"  movej({_vec(jp.q[0])}, a={MOVEJ_ACCEL:g}, v={MOVEJ_SPEED:g})",
    ]
    current = -1
    for i in range(1, len(jp.times)):
        seg = int(seg_idx[i])
        if seg != current:
            current = seg
            name = path.segments[seg][0]
            lines.append(f'  textmsg("pih_drake: movement {seg + 1} ({name})")')
        lines.append(
            f"  servoj({_vec(jp.q[i])}, t={1.0 / ex.rate_hz:g}, lookahead_time={SERVOJ_LOOKAHEAD_S:g},"
            f" gain={SERVOJ_GAIN:g})"
        )
    lines += ["  stopj(2.0)", '  textmsg("pih_drake: insertion done")', "end", ""]
    return "\n".join(lines)


_SERVOJ = re.compile(r"^\s*servoj\(\[([^\]]*)\],\s*t=([0-9.eE+-]+)")
_MOVEJ = re.compile(r"^\s*movej\(\[([^\]]*)\]")


def parse_urscript(text: str) -> tuple[np.ndarray, np.ndarray]:
    """Read back ``(times, q)`` from a program written by ``to_urscript``.

    The movej target is the sample at t = 0; each servoj adds its ``t`` to the clock.
    Times are rebuilt as ``k * t`` (no accumulated rounding).
    """
    times, qs = [], []
    for line in text.splitlines():
        m = _MOVEJ.match(line)
        if m:
            times, qs = [0.0], [[float(v) for v in m.group(1).split(",")]]
            continue
        m = _SERVOJ.match(line)
        if m:
            qs.append([float(v) for v in m.group(1).split(",")])
            times.append(len(times) * float(m.group(2)))
    return np.array(times), np.array(qs)


# --- command line -------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the export command (shared with ``python -m pih_drake.study export``)."""
    parser.add_argument("--x", type=float, required=True, help="x offset at first touch, mm")
    parser.add_argument("--theta", type=float, required=True, help="tilt, degrees")
    parser.add_argument("--phi", type=float, default=0.0, help="approach direction, degrees")
    parser.add_argument("--y", type=float, default=10.0, help="rotation point, mm")
    parser.add_argument("--format", choices=("urscript", "json"), default="urscript")
    parser.add_argument("--out", type=Path, default=None, help="output file (default stdout)")
    parser.add_argument(
        "--rate", type=float, default=125.0, help="servoj rate, Hz: 125 (CB3) or 500 (e-Series)"
    )
    parser.add_argument("--scenario", type=Path, default=None, help="cell scenario YAML")
    parser.add_argument("--motion", type=Path, default=None, help="motion timing YAML")


def run(args: argparse.Namespace) -> int:
    """Run the export command; one-line error on stderr and exit code 2 on bad input."""
    try:
        params = ActionParams(args.x, args.theta, args.phi, args.y)
        sc = load_scenario(args.scenario)
        tm = load_motion(args.motion)
        ex = build_export(params, sc, tm, rate_hz=args.rate)
    except (ParameterError, PlanningError, KinematicsError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not ex.ideal_parts_enter_bore:
        print(
            f"warning: movement 3 runs {ex.path.final_offset_m * 1e3:+.3f} mm off the bore axis"
            f" (clearance {ex.scenario.clearance_m * 1e3:.3f} mm): ideal parts hit the entry face",
            file=sys.stderr,
        )
    text = to_urscript(ex) if args.format == "urscript" else to_json(ex)
    if args.out is None:
        sys.stdout.write(text)
    else:
        args.out.write_text(text)
        print(
            f"wrote {args.out} ({args.format}, {len(ex.times)} samples, {ex.path.duration:.3f} s)",
            file=sys.stderr,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pih_drake.export",
        description="Export the insertion of one parameter set for the real UR5.",
    )
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
