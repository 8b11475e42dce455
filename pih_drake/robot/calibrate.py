"""The real cell's scenario from a taught hole pose (``python -m pih_drake.study calibrate``).

Usage::

    python -m pih_drake.study calibrate --hole-pose "p[0.65, 0.0, 0.2, 1.2092, 1.2092, 1.2092]" \
        [--arm ur5e] [--scenario BASE.yaml] [--config STUDY.yaml] [--scenario-out FILE]

The hole frame H (origin at the centre of the bore's entry face, +z_H out of the bore
towards the arriving pipe, +x_H world up; docs/trajectory.md) is taught with the robot and
given as a UR pose vector ``p[x, y, z, rx, ry, rz]`` (m, rotation vector in rad) in the
frame that ``get_actual_tcp_pose()`` reports: the controller's *Base* feature, which is DH
frame 0 of the arm (z up along joint 1; the zero configuration stretches the arm along -x).
ROS's ``base_link`` is that frame turned 180 deg about z (x and y negated); ``base`` in
ROS is the controller's Base. docs/robot.md says how to teach H.

Without a pointer tool, teach with the pipe instead: hold it in the nominal grasp, jog it
coaxial with the bore, end face on the entry face, and give the TCP pose read there as
``--tcp-at-hole "p[...]"``: then ``X_BH = X_BT X_TP R_HP0^T`` (the aligned pipe has
``R_HP0 = diag(1, -1, -1)`` in H, docs/trajectory.md).

The scenario written is the base scenario (default models/default_scenario.yaml) with
``arm`` and ``poses.X_WH = X_WB X_BH`` replaced, so the simulator, the exporter and the robot
run in the real cell. Every grid point of the study grid (default the paper's 4025) is then
planned and solved on the exporter's IK branch: the ones that do not reach, leave a joint
limit or exceed a joint speed are listed (exit code 1; the file is still written).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from pih_drake.cell.hole_pose import (
    X_HP_ALIGNED,
    flange_at_hole,
    joint_margins_at_hole,
    scenario_hole_problem,
)
from pih_drake.cell.kinematics import (
    ARM_NAMES,
    BRANCH_NAMES,
    DEFAULT_BRANCH,
    KinematicsError,
    load_arm,
    pose_from_vector,
    pose_vector,
)
from pih_drake.cell.scenario import Pose, Scenario, load_scenario, scenario_data
from pih_drake.config import ConfigError
from pih_drake.files import atomic_write_text
from pih_drake.params import ParameterGrid
from pih_drake.trajectory.movements import joint_path, plan_insertion

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_POSE = re.compile(rf"^\s*p?\s*\[\s*({_NUM}(?:\s*,\s*{_NUM}){{5}})\s*\]\s*$")


def parse_ur_pose(text: str, flag: str = "--hole-pose") -> np.ndarray:
    """``"p[x, y, z, rx, ry, rz]"`` -> (6,) floats (m, rad); ConfigError if malformed."""
    m = _POSE.match(text)
    if not m:
        raise ConfigError(
            f"{flag} must be a UR pose 'p[x, y, z, rx, ry, rz]' (m, rad), got {text!r}"
        )
    v = np.array([float(s) for s in m.group(1).split(",")])
    if not np.all(np.isfinite(v)):
        raise ConfigError(f"{flag} values must be finite, got {text!r}")
    return _checked_pose(v, flag)


#: Farthest a taught position may be from the arm's base, per axis (m): the largest UR arm
#: (UR10e) reaches 1.3 m, so a larger number is a unit or typing slip.
MAX_POSE_M = 5.0


def _checked_pose(v: np.ndarray, flag: str) -> np.ndarray:
    """A UR pose vector inside physical ranges: positions within :data:`MAX_POSE_M`, a
    rotation vector of angle (norm) at most 2 pi, each component in [-2 pi, 2 pi].

    Raises:
        ConfigError: one line naming the component; rotations beyond 2 pi say they look
            like degrees (the pose vector's rotation is in radians).
    """
    for k, name in enumerate("xyz"):
        if abs(v[k]) > MAX_POSE_M:
            raise ConfigError(
                f"{flag} {name} must be in [-{MAX_POSE_M:g}, {MAX_POSE_M:g}] m, got {v[k]:g}"
                " (positions are in metres)"
            )
    for k, name in enumerate(("rx", "ry", "rz"), 3):
        if abs(v[k]) > 2 * math.pi:
            hint = (
                f": that looks like degrees (the rotation vector is in radians: {v[k]:g} deg"
                f" = {math.radians(v[k]):.4g} rad)"
                if abs(v[k]) <= 360
                else " (the rotation vector is in radians)"
            )
            raise ConfigError(f"{flag} {name} must be in [-2 pi, 2 pi] rad, got {v[k]:g}{hint}")
    angle = float(np.linalg.norm(v[3:]))
    if angle > 2 * math.pi:
        raise ConfigError(
            f"{flag} rotation vector (rx, ry, rz) must have a length (the angle) of at most"
            f" 2 pi rad, got {angle:.4g}: that looks like degrees"
        )
    return v


def rpy_deg(R: np.ndarray) -> tuple[float, float, float]:
    """Roll-pitch-yaw (deg) of a rotation, the inverse of ``scenario.rpy_matrix``.

    Accurate to machine precision everywhere, also at and near pitch = +-90 deg: pitch by
    atan2, yaw from the first column (any value at the lock), then roll from what is left,
    ``Rx(roll) = Ry(pitch)^T Rz(yaw)^T R``, whose entries are of order one.
    """
    c = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], c)
    yaw = math.atan2(R[1, 0], R[0, 0]) if c > 0 else 0.0
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    Rz_t = np.array([[cy, sy, 0.0], [-sy, cy, 0.0], [0.0, 0.0, 1.0]])
    Ry_t = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
    M = Ry_t @ Rz_t @ np.asarray(R, dtype=float)
    roll = math.atan2(M[2, 1], M[1, 1])
    return (math.degrees(roll), math.degrees(pitch), math.degrees(yaw))


def pose_of_matrix(X: np.ndarray) -> Pose:
    """A scenario ``Pose`` (translation, rpy_deg) of a 4x4 matrix."""
    return Pose(tuple(float(v) for v in X[:3, 3]), rpy_deg(X[:3, :3]))


def hole_from_tcp(tcp_pose, scenario: Scenario) -> np.ndarray:
    """UR pose vector of X_BH from the TCP pose with the pipe aligned at the bore entry."""
    X_BT = pose_from_vector(np.asarray(tcp_pose, dtype=float))
    return pose_vector(X_BT @ scenario.X_TP @ X_HP_ALIGNED)


def cell_scenario(hole_pose, arm: str | None = None, base: Scenario | None = None) -> Scenario:
    """The base scenario with the taught hole (UR pose vector of X_BH) and the arm."""
    sc = base if base is not None else load_scenario()
    X_BH = pose_from_vector(np.asarray(hole_pose, dtype=float))
    X_WH = sc.poses.X_WB.matrix() @ X_BH
    poses = replace(sc.poses, X_WH=pose_of_matrix(X_WH))
    return replace(sc, arm=arm or sc.arm, poses=poses)


#: A plausible taught hole has x_H within this of up (the scenario's world up, in the base),
#: unless ``--any-orientation``: the trajectory's x_H is "world up" (docs/trajectory.md). The
#: bore axis, the table, the base plane and the reach are ``cell.hole_pose``'s (every loader).
X_UP_MAX_DEG = 15.0


def _angle_deg(u, v) -> float:
    c = float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)))
    return math.degrees(math.acos(min(max(c, -1.0), 1.0)))


def implausible_hole(scenario: Scenario, flag: str = "--hole-pose",
                     any_orientation: bool = False) -> str | None:  # fmt: skip
    """Why a calibrated scenario's taught hole is unusable or implausible, or None.

    The hole must pass the check every scenario passes (``cell.hole_pose``: the bore axis
    towards the robot, above the table and the base plane, reached with a joint margin); and
    x_H must point up (a pose taught about the wrong axis has it horizontal) unless
    ``any_orientation``.
    """
    why = scenario_hole_problem(scenario, flag)
    if why or any_orientation:
        return why
    up_B = scenario.poses.X_WB.matrix()[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    u = _angle_deg(scenario.X_BH[:3, 0], up_B)
    if u > X_UP_MAX_DEG:
        return (
            f"{flag}: x_H is {u:.1f} deg from up (at most {X_UP_MAX_DEG:g}): teach x_H up"
            " (--any-orientation to accept it)"
        )
    return None


def reach_report(scenario: Scenario) -> str:
    """The reach and the joint margins at the hole (the pipe coaxial at the entry, one line)."""
    kin = load_arm(scenario.arm)
    X_BF = flange_at_hole(scenario.X_BH, scenario.X_FT, scenario.X_TP)
    shoulder = np.array([0.0, 0.0, kin.d[0]])
    dist = float(np.linalg.norm(X_BF[:3, 3] - shoulder))
    q, margin = joint_margins_at_hole(scenario.X_BH, scenario.X_FT, scenario.X_TP, scenario.arm)
    head = f"reach: the flange at the hole is {dist:.3f} m from the shoulder (rated reach {kin.reach_m:g} m)"
    if q is None:
        return head + f"; no IK solution there on branch {BRANCH_NAMES[DEFAULT_BRANCH]}"
    j = int(np.argmin(margin))
    return head + (
        f"; joint margins there: smallest {math.degrees(margin[j]):.0f} deg (joint {j + 1}),"
        f" joints {np.round(np.degrees(q), 1).tolist()} deg"
    )


def unreachable_points(scenario: Scenario, grid: ParameterGrid) -> list[tuple[int, str]]:
    """Grid points the exporter cannot solve in ``scenario``: ``[(index, reason), ...]``."""
    bad = []
    for i in range(len(grid)):
        try:
            joint_path(plan_insertion(grid.params(i), scenario), scenario)
        except (KinematicsError, ValueError) as e:
            bad.append((i, str(e)))
    return bad


def scenario_yaml(scenario: Scenario, hole_text: str) -> str:
    """YAML text of a calibrated scenario, with a header saying where it comes from."""
    import yaml

    head = (
        "# The real cell for pih_drake, written by python -m pih_drake.study calibrate.\n"
        f"# Taught hole frame H in the {scenario.arm} Base (get_actual_tcp_pose frame):"
        f" {hole_text.strip()}\n"
        "# poses.X_WH = poses.X_WB * X_BH; everything else is the base scenario's.\n"
    )
    return head + yaml.safe_dump(scenario_data(scenario), sort_keys=False)


def add_arguments(p: argparse.ArgumentParser) -> None:
    taught = p.add_mutually_exclusive_group(required=True)
    taught.add_argument(
        "--hole-pose", metavar="POSE", help='taught hole frame H: "p[x, y, z, rx, ry, rz]"'
    )
    taught.add_argument(
        "--tcp-at-hole", metavar="POSE", help="TCP pose with the pipe aligned at the bore entry"
    )
    p.add_argument("--arm", choices=ARM_NAMES, default=None, help="the arm (default: base's)")
    p.add_argument("--scenario", metavar="FILE", help="base scenario (default: the default cell)")
    p.add_argument("--config", metavar="FILE", help="study YAML whose grid is checked (paper)")
    p.add_argument("--scenario-out", metavar="FILE", default="cell_scenario.yaml",
                   help="the scenario YAML to write (default cell_scenario.yaml)")  # fmt: skip
    p.add_argument(
        "--any-orientation",
        action="store_true",
        help="accept an x_H not up (an unusual fixture); the bore axis, table and reach are"
        " always checked",
    )


def run(args: argparse.Namespace, grid: ParameterGrid | None = None) -> int:
    """The calibrate command: exit 0 all reachable, 1 some not (listed), 2 bad input.

    ``grid`` is the study grid whose points are checked (the caller resolves ``--config``);
    default the paper's.
    """
    base = load_scenario(args.scenario)
    if args.hole_pose is not None:
        hole, taught = parse_ur_pose(args.hole_pose), args.hole_pose
    else:
        hole = hole_from_tcp(parse_ur_pose(args.tcp_at_hole, "--tcp-at-hole"), base)
        taught = "p[" + ", ".join(repr(float(v)) for v in hole) + "]"
        taught += f" (from --tcp-at-hole {args.tcp_at_hole.strip()})"
    flag = "--hole-pose" if args.hole_pose is not None else "--tcp-at-hole"
    sc = cell_scenario(hole, args.arm, base)
    why = implausible_hole(sc, flag, getattr(args, "any_orientation", False))
    if why:
        raise ConfigError(why)
    out = Path(args.scenario_out)
    if out.exists() and out.is_dir():
        raise ConfigError(f"--scenario-out: {out} is a folder; give a file name")
    if not out.absolute().parent.is_dir():
        raise ConfigError(f"--scenario-out: folder {out.absolute().parent} does not exist")
    grid = grid if grid is not None else ParameterGrid.paper()
    bad = unreachable_points(sc, grid)
    atomic_write_text(out, scenario_yaml(sc, taught))
    print(
        f"wrote {out} (arm {sc.arm}, hole at {np.round(hole[:3], 4).tolist()} m)", file=sys.stderr
    )
    print(reach_report(sc), file=sys.stderr)
    if not bad:
        print(f"all {len(grid)} grid points reachable on one IK branch", file=sys.stderr)
        return 0
    print(f"{len(bad)} of {len(grid)} grid points are not reachable there:", file=sys.stderr)
    for i, why in bad[:20]:
        p = grid.params(i)
        print(
            f"  {i}: x={p.x_mm:g} theta={p.theta_deg:g} phi={p.phi_deg:g}: {why}", file=sys.stderr
        )
    if len(bad) > 20:
        print(f"  ... and {len(bad) - 20} more", file=sys.stderr)
    return 1
