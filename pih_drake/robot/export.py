"""Export an insertion for a real UR arm: JSON (data) and URScript (a guarded servoj program).

Usage (the same options as ``python -m pih_drake.study export``)::

    python -m pih_drake.robot.export --params 1.2 12 0 [--scenario FILE] [--out DIR]

Both formats come from one ``InsertionExport``: the ideal path of
``trajectory.plan_insertion`` mapped through the cell (X_BH, X_TP, X_FT) to the TCP and
solved for joint angles of the scenario's arm (``scenario.arm``: UR5 / CB3 at 125 Hz, UR5e /
UR10e / UR3e / e-Series at 500 Hz) on one continuous IK branch, with reach, joint-limit and
joint-speed checks. The export carries the safety settings of the real cell: the start
tolerance, the force guard (the simulator's own force limit over its window,
models/default_sim.yaml) and the payload (gripper + pipe, from the models).

URScript (``to_urscript``): set_tcp, set_payload, a start check of the actual joints against
the path's first sample (popup and halt if any joint is off by more than the tolerance or
would turn more than 180 deg), a slow movej to the start, then the servoj stream in a thread
watched by a force-guard thread, the last sample held for the lookahead time, and textmsg
lines with the final TCP pose against the plan. docs/robot.md walks through running it.
Pure Python: no pydrake, matplotlib or scipy import.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pih_drake.cell.kinematics import (
    BRANCH_NAMES,
    ArmKinematics,
    JointPath,
    KinematicsError,
    load_arm,
    pose_vector,
)
from pih_drake.cell.scenario import MODELS_DIR, Scenario, load_scenario
from pih_drake.config import ConfigError, to_dict
from pih_drake.params import ActionParams, ParameterError
from pih_drake.sim.settings import ForceLimitN, ForceWindowS, SimSettings, load_sim_settings
from pih_drake.trajectory.movements import (
    InsertionPath,
    MotionTiming,
    PlanningError,
    joint_path,
    load_motion,
    plan_insertion,
)

FORMAT_NAME = "pih_drake.insertion"
FORMAT_VERSION = 2

#: servoj settings: lookahead_time in [0.03, 0.2] s smooths the stream (and delays it),
#: gain in [100, 2000] is the position-tracking stiffness; these are UR's usual values.
SERVOJ_LOOKAHEAD_S = 0.1
SERVOJ_GAIN = 300
#: Joint-space move to the approach start (rad/s^2, rad/s): slow, the operator watches it.
MOVEJ_ACCEL = 0.5
MOVEJ_SPEED = 0.25
#: Deceleration of the stop after the stream or on the force guard, rad/s^2.
STOP_DECEL_RAD_S2 = 4.0
#: Largest distance of any joint from the path's first sample at which the program starts.
START_TOLERANCE_DEG = 5.0
#: The gripper whose mass the payload counts (models/cell.dmd.yaml welds it to the flange).
GRIPPER_SDF = MODELS_DIR / "robotiq_2f85.sdf"


# --- safety settings ------------------------------------------------------------------------
@dataclass(frozen=True)
class ForceGuard:
    """Stop when the TCP force magnitude, averaged over ``window_s``, exceeds ``limit_N``.

    The simulator calls an episode a failure (``excessive_force``) at the same numbers: the
    guard is made from the simulator settings (``from_settings``), validated there.
    """

    limit_N: ForceLimitN
    window_s: ForceWindowS

    @classmethod
    def from_settings(cls, settings: SimSettings) -> ForceGuard:
        """The guard at the simulator's ``force_limit_N`` and ``force_window_s``."""
        return cls(limit_N=settings.force_limit_N, window_s=settings.force_window_s)

    def samples(self, rate_hz: float) -> int:
        """Controller cycles averaged (at least one)."""
        return max(1, int(round(self.window_s * rate_hz)))


def load_force_guard(path: str | Path | None = None) -> ForceGuard:
    """The force guard of a simulator settings file (default models/default_sim.yaml).

    Raises:
        ConfigError: one line naming the file and the offending field.
    """
    return ForceGuard.from_settings(load_sim_settings(path))


def tool_payload(scenario: Scenario, gripper_sdf: str | Path = GRIPPER_SDF):
    """``(mass_kg, cog_m (3,))`` of the gripper and the nominally held pipe, in the flange F.

    The gripper's links (models/robotiq_2f85.sdf, base frame = flange) are summed at zero
    finger travel: the fingers move symmetrically, so their opening does not move the centre
    of gravity. The pipe is a uniform tube of ``pipe.mass_kg`` whose centre is half its length
    behind the end face P (X_FP = X_FT X_TP).
    """
    root = ET.parse(gripper_sdf).getroot()
    masses, points = [], []
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        pose = inertial.findtext("pose", "0 0 0 0 0 0").split()
        masses.append(float(inertial.findtext("mass")))
        points.append([float(v) for v in pose[:3]])
    X_FP = scenario.X_FT @ scenario.X_TP
    masses.append(scenario.pipe.mass_kg)
    points.append((X_FP @ np.array([0.0, 0.0, -scenario.pipe.length_m / 2, 1.0]))[:3])
    m = np.array(masses)
    cog = (m[:, None] * np.array(points)).sum(axis=0) / m.sum()
    return float(m.sum()), cog


def start_check(q_actual, q_start, tolerance_rad: float) -> str | None:
    """Why the robot may not start the path from ``q_actual``, or None if it may.

    The program moves to ``q_start`` only from nearby: each joint within ``tolerance_rad``.
    A joint more than half a turn away is named as such (it sits a whole turn off the path's
    branch: a base at -199 deg for a path at 161 deg would turn a full circle).
    """
    d = np.asarray(q_actual, dtype=float) - np.asarray(q_start, dtype=float)
    for j in np.argsort(-np.abs(d)):
        dj = float(d[j])
        if abs(dj) > math.pi:
            return (
                f"joint {j + 1} is at {math.degrees(q_actual[j]):.1f} deg, the path starts at "
                f"{math.degrees(q_start[j]):.1f} deg: reaching it would turn "
                f"{math.degrees(abs(dj)):.1f} deg (more than 180); jog the robot to the start"
            )
        if abs(dj) > tolerance_rad:
            return (
                f"joint {j + 1} is {math.degrees(abs(dj)):.2f} deg from the path's start "
                f"(tolerance {math.degrees(tolerance_rad):g} deg); jog the robot to the start"
            )
    return None


@dataclass(frozen=True)
class InsertionExport:
    """Everything exported for one parameter set."""

    params: ActionParams
    scenario: Scenario
    timing: MotionTiming
    path: InsertionPath
    joints: JointPath
    rate_hz: float
    kin: ArmKinematics
    force_guard: ForceGuard
    start_tolerance_rad: float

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

    @property
    def hold_samples(self) -> int:
        """Cycles the last sample is repeated: the servoj lookahead time, rounded up."""
        return int(math.ceil(SERVOJ_LOOKAHEAD_S * self.rate_hz - 1e-9))

    @property
    def payload(self):
        """``(mass_kg, cog_m)`` of gripper + pipe in the flange (``tool_payload``)."""
        return tool_payload(self.scenario)

    def contact_warning(self) -> str | None:
        """One line when the ideal parts would hit the entry face, else None."""
        if self.ideal_parts_enter_bore:
            return None
        return (
            f"warning: movement 3 runs {self.path.final_offset_m * 1e3:+.3f} mm off the bore axis"
            f" (clearance {self.scenario.clearance_m * 1e3:.3f} mm): ideal parts hit the entry face"
        )


def check_rate(kin: ArmKinematics, rate_hz: float) -> None:
    """Refuse a servoj rate the arm's controller does not run (one line)."""
    if rate_hz != kin.controller_rate_hz:
        raise PlanningError(
            f"rate_hz: the {kin.model} ({kin.series}) controller runs at "
            f"{kin.controller_rate_hz:g} Hz, got {rate_hz!r}"
        )


def build_export(
    params,
    scenario: Scenario | None = None,
    timing: MotionTiming | None = None,
    rate_hz: float | None = None,
    q_seed=None,
    force_guard: ForceGuard | None = None,
    start_tolerance_deg: float = START_TOLERANCE_DEG,
) -> InsertionExport:
    """Plan, map to the scenario's arm and solve the joints for one parameter set.

    Args:
        rate_hz: the servoj rate; default (and the only one accepted) the controller's.

    Raises:
        ParameterError, PlanningError, UnreachableError, KinematicsError: one-line errors.
    """
    sc = scenario if scenario is not None else load_scenario()
    kin = load_arm(sc.arm)
    rate = kin.controller_rate_hz if rate_hz is None else rate_hz
    check_rate(kin, rate)
    if not (math.isfinite(start_tolerance_deg) and 0.0 < start_tolerance_deg <= 30.0):
        raise PlanningError(f"start_tolerance_deg must be in (0, 30], got {start_tolerance_deg!r}")
    tm = timing if timing is not None else load_motion()
    path = plan_insertion(params, sc, tm, rate_hz=rate)
    jp = joint_path(path, sc, rate_hz=rate, q_seed=q_seed, kin=kin, uniform=True)
    return InsertionExport(
        path.params,
        sc,
        tm,
        path,
        jp,
        float(rate),
        kin,
        force_guard if force_guard is not None else load_force_guard(),
        math.radians(start_tolerance_deg),
    )


# --- JSON ---------------------------------------------------------------------------------
def to_json_data(ex: InsertionExport) -> dict:
    """Plain data of an export (see docs/trajectory.md for the fields)."""
    sc, path, jp, kin = ex.scenario, ex.path, ex.joints, ex.kin
    mass, cog = ex.payload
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
            "B": f"{kin.model} base = DH frame 0 = the controller's Base feature",
            "F": "flange = DH frame 6 = the controller's tool flange",
            "T": "tool centre point, fixed in F (set_tcp)",
            "P": "pipe end face, +z along the pipe axis out of the end face",
            "H": "hole entry, +z out of the bore towards the pipe, +x world up",
        },
        "parameters": ex.params.as_dict(),
        "timing": to_dict(ex.timing),
        "cell": {
            "arm": sc.arm,
            "X_BH": sc.X_BH.tolist(),
            "X_FT": sc.X_FT.tolist(),
            "X_TP": sc.X_TP.tolist(),
            "pipe": to_dict(sc.pipe),
            "fitting": to_dict(sc.fitting),
        },
        "robot": {
            "model": kin.model,
            "series": kin.series,
            "controller_rate_hz": kin.controller_rate_hz,
            "dh": to_dict(kin.dh),
            "joint_limits": to_dict(kin.limits),
            "ik_branch": int(jp.branch),
            "ik_branch_name": BRANCH_NAMES[jp.branch],
            "max_joint_speed_rad_s": jp.qd_max.tolist(),
        },
        "safety": {
            "start_tolerance_rad": ex.start_tolerance_rad,
            "force_limit_N": ex.force_guard.limit_N,
            "force_window_s": ex.force_guard.window_s,
            "force_window_samples": ex.force_guard.samples(ex.rate_hz),
            "payload_kg": mass,
            "payload_cog_in_F_m": cog.tolist(),
            "servoj_lookahead_s": SERVOJ_LOOKAHEAD_S,
            "servoj_gain": SERVOJ_GAIN,
            "hold_samples": ex.hold_samples,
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


def _servoj(q: str, rate_hz: float) -> str:
    return (
        f"servoj({q}, t={1.0 / rate_hz:g}, lookahead_time={SERVOJ_LOOKAHEAD_S:g},"
        f" gain={SERVOJ_GAIN:g})"
    )


def to_urscript(ex: InsertionExport) -> str:
    """A guarded URScript program replaying the joint path with servoj at ``ex.rate_hz``."""
    p, sc, path, jp, kin = ex.params, ex.scenario, ex.path, ex.joints, ex.kin
    tcp = pose_vector(sc.X_FT)
    mass, cog = ex.payload
    fg = ex.force_guard
    n_win = fg.samples(ex.rate_hz)
    tol_deg = math.degrees(ex.start_tolerance_rad)
    seg_idx = path.segment_index(jp.times)
    X_end = jp.X_BT[-1]
    warn = ex.contact_warning()
    lines = [
        "def pih_insertion():",
        "  # Generated by pih_drake.robot.export: the paper's three-movement insertion (docs/trajectory.md,",
        "  # docs/robot.md). Units: rad, s, m, kg, N. Joint angles = DH angles = controller angles.",
        f"  # robot: {kin.model} ({kin.series}), servoj at {ex.rate_hz:g} Hz = the controller rate",
        f"  # parameters: x={p.x_mm:g} mm, theta={p.theta_deg:g} deg, phi={p.phi_deg:g} deg,"
        f" y={p.y_mm:g} mm",
        f"  # duration {path.duration:.4f} s, {len(jp.times)} samples, IK branch"
        f" {BRANCH_NAMES[jp.branch]}",
        f"  # movement 3 runs {path.final_offset_m * 1e3:+.3f} mm off the bore axis (radial clearance"
        f" {sc.clearance_m * 1e3:.3f} mm): ideal parts "
        + ("enter the bore." if ex.ideal_parts_enter_bore else "hit the entry face!"),
        *([f"  # {warn}"] if warn else []),
        "  # Safety: start check (each joint within the tolerance of the first sample, no turn over",
        "  # 180 deg), slow movej to the start, force guard (mean |TCP force| over the window, the",
        "  # simulator's limit), last sample held for the lookahead time. Run at reduced speed first.",
        f"  set_tcp(p{_vec(tcp)})",
        f"  set_payload({mass:.6f}, {_vec(cog)})",
        f"  pih_q_start = {_vec(jp.q[0])}",
        "  # (global: the threads below read them)",
        f"  global pih_q_end = {_vec(jp.q[-1])}",
        f"  pih_tcp_end = p{_vec(pose_vector(X_end))}",
        f"  pih_tolerance = {ex.start_tolerance_rad:.10f}  # {tol_deg:g} deg",
        f"  global pih_force_limit = {fg.limit_N:g}  # N, mean over {n_win} cycles"
        f" ({fg.window_s:g} s)",
        "  # --- start check: the actual joints against the path's first sample",
        "  pih_q = get_actual_joint_positions()",
        "  pih_j = 0",
        "  while pih_j < 6:",
        "    pih_d = norm(pih_q[pih_j] - pih_q_start[pih_j])",
        "    if pih_d > 3.14159265359:",
        '      textmsg("pih_drake: start check failed, joint (0-based) ", pih_j)',
        '      textmsg("pih_drake: would turn (rad) ", pih_d)',
        '      popup("pih_drake: a joint would turn more than 180 deg to reach the start.'
        ' Jog the robot to the path start (see the log).", "pih_drake start check",'
        " error=True, blocking=True)",
        "      halt",
        "    end",
        "    if pih_d > pih_tolerance:",
        '      textmsg("pih_drake: start check failed, joint (0-based) ", pih_j)',
        '      textmsg("pih_drake: distance from the start (rad) ", pih_d)',
        f'      popup("pih_drake: a joint is more than {tol_deg:g} deg from the path start.'
        ' Jog the robot to the path start (see the log).", "pih_drake start check",'
        " error=True, blocking=True)",
        "      halt",
        "    end",
        "    pih_j = pih_j + 1",
        "  end",
        '  textmsg("pih_drake: start check passed; moving to the approach start")',
        f"  movej(pih_q_start, a={MOVEJ_ACCEL:g}, v={MOVEJ_SPEED:g})",
    ]
    if kin.series == "e-Series":
        lines += [
            "  sleep(0.5)",
            "  zero_ftsensor()  # tare the force-torque sensor at rest, payload held",
        ]
    lines += [
        "  global pih_force_exceeded = False",
        "  global pih_force_mean = 0.0",
        "  global pih_stream_done = False",
        "  # --- force guard: mean |TCP force| over the window, every controller cycle",
        "  thread pih_force_guard():",
        f"    buf = {[0.0] * n_win}",
        "    k = 0",
        "    while True:",
        "      f = get_tcp_force()",
        "      buf[k] = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])",
        "      k = k + 1",
        f"      if k >= {n_win}:",
        "        k = 0",
        "      end",
        "      total = 0.0",
        "      i = 0",
        f"      while i < {n_win}:",
        "        total = total + buf[i]",
        "        i = i + 1",
        "      end",
        f"      pih_force_mean = total / {n_win}",
        "      if pih_force_mean > pih_force_limit:",
        "        pih_force_exceeded = True",
        "      end",
        "      sync()",
        "    end",
        "  end",
        "  # --- the path: one servoj per controller cycle",
        "  thread pih_stream():",
    ]
    current = -1
    for i in range(1, len(jp.times)):
        seg = int(seg_idx[i])
        if seg != current:
            current = seg
            name = path.segments[seg][0]
            lines.append(f'    textmsg("pih_drake: movement {seg + 1} ({name})")')
        lines.append("    " + _servoj(_vec(jp.q[i]), ex.rate_hz))
    lines += [
        "    # hold the last sample for the lookahead time, so the robot reaches it",
        "    h = 0",
        f"    while h < {ex.hold_samples}:",
        "      " + _servoj("pih_q_end", ex.rate_hz),
        "      h = h + 1",
        "    end",
        "    pih_stream_done = True",
        "  end",
        "  pih_guard = run pih_force_guard()",
        "  pih_motion = run pih_stream()",
        "  while not pih_stream_done and not pih_force_exceeded:",
        "    sync()",
        "  end",
        "  if pih_force_exceeded:",
        "    kill pih_motion",
        f"    stopj({STOP_DECEL_RAD_S2:g})",
        "    kill pih_guard",
        '    textmsg("pih_drake: FORCE GUARD stopped the motion, mean TCP force (N) ", pih_force_mean)',
        '    textmsg("pih_drake: TCP pose at the stop ", get_actual_tcp_pose())',
        f'    popup("pih_drake: the TCP force exceeded {fg.limit_N:g} N (mean over'
        f' {fg.window_s:g} s); the motion was stopped.", "pih_drake force guard",'
        " error=True, blocking=True)",
        "    halt",
        "  end",
        "  join pih_motion",
        "  kill pih_guard",
        f"  stopj({STOP_DECEL_RAD_S2:g})",
        "  pih_tcp = get_actual_tcp_pose()",
        '  textmsg("pih_drake: final TCP pose, actual ", pih_tcp)',
        '  textmsg("pih_drake: final TCP pose, planned ", pih_tcp_end)',
        '  textmsg("pih_drake: final TCP position error (m) ", pose_dist(pih_tcp, pih_tcp_end))',
        '  textmsg("pih_drake: insertion done")',
        "end",
        "",
    ]
    return "\n".join(lines)


_SERVOJ = re.compile(r"^\s*servoj\(\[([^\]]*)\],\s*t=([0-9.eE+-]+)")
_START = re.compile(r"^\s*pih_q_start = \[([^\]]*)\]")


def parse_urscript(text: str) -> tuple[np.ndarray, np.ndarray]:
    """Read back ``(times, q)`` from a program written by ``to_urscript``.

    ``pih_q_start`` is the sample at t = 0; each literal servoj adds its ``t`` to the clock
    (the hold loop at the end repeats the last sample, which is already counted).
    Times are rebuilt as ``k * t`` (no accumulated rounding).
    """
    times, qs = [], []
    for line in text.splitlines():
        m = _START.match(line)
        if m:
            times, qs = [0.0], [[float(v) for v in m.group(1).split(",")]]
            continue
        m = _SERVOJ.match(line)
        if m:
            qs.append([float(v) for v in m.group(1).split(",")])
            times.append(len(times) * float(m.group(2)))
    return np.array(times), np.array(qs)


# --- files ----------------------------------------------------------------------------------
#: Files of an export folder.
FOLDER_FILES = ("insertion.json", "insertion.script", "insertion.png", "params.yaml")


def default_folder(params: ActionParams) -> Path:
    """Default export folder of a parameter set."""
    return Path(f"export-x{params.x_mm:g}-t{params.theta_deg:g}-p{params.phi_deg:g}")


def write_folder(ex: InsertionExport, folder: str | Path, info: dict | None = None) -> list[Path]:
    """Write the export folder: JSON, URScript, the path plot and ``params.yaml``.

    Every file is written to a temporary name first and renamed when all are complete, so a
    failure leaves nothing half-written.
    """
    import yaml

    from pih_drake.robot.export_plot import plot_export

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    meta = {
        "params": ex.params.as_dict(),
        "arm": ex.scenario.arm,
        "model": ex.kin.model,
        "rate_hz": ex.rate_hz,
        "duration_s": float(ex.path.duration),
        "samples": int(len(ex.times)),
        "ideal_parts_enter_bore": bool(ex.ideal_parts_enter_bore),
        **(info or {}),
    }
    texts = {
        "insertion.json": to_json(ex),
        "insertion.script": to_urscript(ex),
        "params.yaml": yaml.safe_dump(meta, sort_keys=False),
    }
    tmp = {name: folder / f".{name}.tmp" for name in FOLDER_FILES}
    try:
        for name, text in texts.items():
            tmp[name].write_text(text)
        plot_export(ex, tmp["insertion.png"])
        for name in FOLDER_FILES:
            os.replace(tmp[name], folder / name)
    finally:
        for t in tmp.values():
            t.unlink(missing_ok=True)
    return [folder / n for n in FOLDER_FILES]


# --- command line -------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser, params_required: bool = True) -> None:
    """Options of the export command, shared with ``python -m pih_drake.study export``."""
    parser.add_argument(
        "--params",
        nargs="+",
        type=float,
        required=params_required,
        metavar="V",
        help="X_MM THETA_DEG PHI_DEG [Y_MM]",
    )
    parser.add_argument("--scenario", type=Path, default=None, help="cell scenario YAML")
    parser.add_argument("--motion", type=Path, default=None, help="motion timing YAML")
    parser.add_argument(
        "--rate",
        type=float,
        default=None,
        help="servoj rate, Hz: the arm's controller rate (125 CB3, 500 e-Series), the default",
    )
    parser.add_argument(
        "--format",
        choices=("folder", "urscript", "json"),
        default="folder",
        help="folder (default): JSON, URScript, plot and params.yaml into --out DIR; "
        "urscript / json: that one text to --out FILE or stdout",
    )
    parser.add_argument("--out", type=Path, default=None, help="output folder (or file)")


def parse_params(values) -> ActionParams:
    """``--params X_MM THETA_DEG PHI_DEG [Y_MM]`` -> ActionParams (ParameterError if bad)."""
    if values is None or len(values) not in (3, 4):
        raise ParameterError("--params takes X_MM THETA_DEG PHI_DEG [Y_MM]")
    return ActionParams(*values)


def run(
    args: argparse.Namespace,
    params: ActionParams | None = None,
    scenario: str | Path | None = None,
    folder: Path | None = None,
    info: dict | None = None,
) -> int:
    """Run the export command; one-line error on stderr and exit code 2 on bad input.

    ``params``, ``scenario``, ``folder`` and ``info`` are the study command's (a run's chosen
    set, its scenario, its folder, where it came from); by default they come from ``args``.
    """
    try:
        params = params if params is not None else parse_params(args.params)
        sc = load_scenario(args.scenario or scenario)
        tm = load_motion(args.motion)
        ex = build_export(params, sc, tm, rate_hz=args.rate)
        out = args.out
        if args.format == "folder":
            out = out or folder or default_folder(params)
            if out.exists() and not out.is_dir():
                raise ConfigError(f"--out: {out} exists and is not a folder")
    except (ParameterError, PlanningError, KinematicsError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    warn = ex.contact_warning()
    if warn:
        print(warn, file=sys.stderr)
    if args.format == "folder":
        scenario_name = str(args.scenario or scenario or "models/default_scenario.yaml")
        for f in write_folder(ex, out, {"scenario": scenario_name, **(info or {})}):
            print(f, file=sys.stderr)
        return 0
    text = to_urscript(ex) if args.format == "urscript" else to_json(ex)
    if out is None:
        sys.stdout.write(text)
    else:
        out.write_text(text)
        print(
            f"wrote {out} ({args.format}, {ex.kin.model}, {len(ex.times)} samples,"
            f" {ex.path.duration:.3f} s)",
            file=sys.stderr,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pih_drake.robot.export",
        description="Export the insertion of one parameter set for the real UR arm.",
    )
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
