"""Refuse an unsafe export before anything moves: one check for the exporter and the runner.

``validate_export_data(data, force_limit_max_N)`` takes the plain data of an ``insertion.json`` (as
``export.to_json_data`` writes it, or as the runner reads it back) and raises
``UnsafeExportError`` with one line naming the field and, for per-sample arrays, the sample
and joint. The exporter runs it on what it is about to write, the runner and its dry run on
what they read, so a file edited by hand or damaged in transit is refused with exit code 2
before the first command to the robot.

What is checked, and against what (never against the file's own claims alone):

- the arm: ``cell.arm`` is a known arm and ``robot.model`` / ``series`` are its (models/arms);
- the rate: the arm's controller rate, the times uniform steps of 1 / rate from 0;
- every number finite: joints, TCP poses, cell transforms, safety settings, payload;
- joints inside the arm's limits; the joints reproduce the TCP poses through the arm's DH
  table (a joint edited alone no longer matches its pose);
- per-sample joint speed under the arm's limit and under the plan's own maximum, per-sample
  joint acceleration under ``MAX_JOINT_ACCEL_RAD_S2`` and under the plan's own maximum;
- servoj lookahead and gain inside UR's ranges; the force limit positive, finite and not
  above the study's (the simulator's, ``export.load_force_guard``); the force window at
  least one cycle and the one of its window time; hold samples at least the lookahead;
- the payload finite, positive and under the arm's rated payload, its centre of gravity
  within 1 m of the flange.

Pure numpy (robot side).
"""

from __future__ import annotations

import math

import numpy as np

from pih_drake.cell.kinematics import ARM_NAMES, fk, load_arm, pose_from_vector
from pih_drake.config import ConfigError

#: UR's ranges for servoj (URScript manual): lookahead_time [0.03, 0.2] s, gain [100, 2000].
LOOKAHEAD_RANGE_S = (0.03, 0.2)
GAIN_RANGE = (100.0, 2000.0)
#: Largest joint acceleration any export may ask for, rad/s^2. The planned paths stay under
#: 13 rad/s^2 (the paper grid, default timing; the trapezoid's corners); this is the bound a
#: tampered or mis-timed file meets first (UR's own joint acceleration limit is higher).
MAX_JOINT_ACCEL_RAD_S2 = 40.0
#: Agreement of the joints with the TCP poses through the DH table (m, rad).
POSE_TOLERANCE = 1e-6
#: Slack on the plan's own maxima (their rounding in JSON).
MAXIMA_SLACK = 1e-6


class UnsafeExportError(ConfigError):
    """An export that must not be run or written (one line: the field and the sample)."""


def _arr(data: dict, key: str, shape_tail: tuple[int, ...]) -> np.ndarray:
    """``data[key]`` as a float array of shape (..., *shape_tail), every value finite."""
    try:
        a = np.asarray(_get(data, key), dtype=float)
    except (TypeError, ValueError):
        raise UnsafeExportError(f"{key}: not an array of numbers") from None
    if a.ndim < len(shape_tail) or a.shape[a.ndim - len(shape_tail) :] != shape_tail:
        raise UnsafeExportError(f"{key}: shape {a.shape}, expected (..., {shape_tail})")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        where = f" at sample {idx[0]}" if a.ndim > len(shape_tail) else ""
        if a.ndim == 2 and shape_tail == (6,):
            where += f", {'joint' if key == 'joint_positions' else 'component'} {idx[1] + 1}"
        raise UnsafeExportError(f"{key}{where}: {float(a[tuple(idx)])} is not a finite number")
    return a


def _get(data: dict, key: str):
    node = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise UnsafeExportError(f"{key}: missing")
        node = node[part]
    return node


def _num(data: dict, key: str, lo: float, hi: float, lo_open: bool = False) -> float:
    """A finite number in [lo, hi] (or (lo, hi])."""
    v = _get(data, key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise UnsafeExportError(f"{key}: must be a number, got {v!r}")
    v = float(v)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        left = "(" if lo_open else "["
        raise UnsafeExportError(f"{key}: must be in {left}{lo:g}, {hi:g}], got {v!r}")
    return v


def _int(data: dict, key: str, lo: int, hi: int) -> int:
    v = _get(data, key)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise UnsafeExportError(f"{key}: must be an integer in [{lo}, {hi}], got {v!r}")
    return v


def _first_over(values: np.ndarray, limit: np.ndarray, key: str, what: str, unit: str, offset=0):
    """Raise naming the first sample / joint where ``values`` (N, 6) exceed ``limit`` (6,)."""
    over = values > limit
    if over.any():
        i, j = np.argwhere(over)[0]
        raise UnsafeExportError(
            f"{key} at sample {i + offset}, joint {j + 1}: {what} {values[i, j]:.4g} {unit} "
            f"exceeds {limit[j]:.4g} {unit}"
        )


def validate_export_data(data: dict, force_limit_max_N: float) -> None:
    """Raise ``UnsafeExportError`` (one line) unless ``data`` is safe to run.

    Args:
        data: the JSON data of an export (``export.to_json_data``, or ``json.load``-ed).
        force_limit_max_N: the highest force limit allowed: the study's (the simulator's,
            ``export.load_force_guard``).
    """
    if not isinstance(data, dict):
        raise UnsafeExportError("insertion.json: must be a JSON object")
    arm = _get(data, "cell.arm")
    if arm not in ARM_NAMES:
        raise UnsafeExportError(f"cell.arm: must be one of {', '.join(ARM_NAMES)}, got {arm!r}")
    kin = load_arm(arm)
    for key, want in (("robot.model", kin.model), ("robot.series", kin.series)):
        if _get(data, key) != want:
            raise UnsafeExportError(f"{key}: the {arm} arm is {want!r}, got {_get(data, key)!r}")
    rate = _num(data, "rate_hz", 0.0, 1e4, lo_open=True)
    if rate != kin.controller_rate_hz:
        raise UnsafeExportError(
            f"rate_hz: the {kin.model} ({kin.series}) controller runs at "
            f"{kin.controller_rate_hz:g} Hz, got {rate:g}"
        )
    dt = 1.0 / rate
    t = _arr(data, "times", ())
    if t.ndim != 1 or len(t) < 3:
        raise UnsafeExportError(f"times: needs at least 3 samples, got shape {t.shape}")
    steps = np.abs(t - dt * np.arange(len(t)))
    if steps.max() > 1e-9:
        i = int(np.argmax(steps > 1e-9))
        raise UnsafeExportError(
            f"times at sample {i}: {t[i]!r} s, expected {i * dt:.6g} s (uniform steps of 1/rate)"
        )
    n = len(t)
    q = _arr(data, "joint_positions", (6,))
    tcp = _arr(data, "tcp_pose_vectors", (6,))
    for key, a in (("joint_positions", q), ("tcp_pose_vectors", tcp)):
        if a.shape != (n, 6):
            raise UnsafeExportError(f"{key}: shape {a.shape}, expected ({n}, 6) like times")
    X_FT = _arr(data, "cell.X_FT", (4, 4))
    for key in ("cell.X_BH", "cell.X_TP"):
        _arr(data, key, (4, 4))
    lo, hi = kin.lower, kin.upper
    _first_over(q, hi, "joint_positions", "angle", "rad")
    _first_over(-q, -lo, "joint_positions", "minus the angle", "rad")
    qd = np.abs(np.diff(q, axis=0)) / dt
    _first_over(qd, kin.velocity, "joint_positions", "speed", "rad/s", offset=1)
    plan_qd = _arr(data, "robot.max_joint_speed_rad_s", (6,))
    _first_over(qd, plan_qd + MAXIMA_SLACK, "joint_positions", "speed above the plan's", "rad/s", 1)
    qdd = np.abs(np.diff(q, 2, axis=0)) / dt**2
    _first_over(qdd, np.full(6, MAX_JOINT_ACCEL_RAD_S2), "joint_positions", "acceleration",
                "rad/s^2", offset=1)  # fmt: skip
    if "max_joint_accel_rad_s2" in _get(data, "robot"):
        plan_qdd = _arr(data, "robot.max_joint_accel_rad_s2", (6,))
        _first_over(qdd, plan_qdd + MAXIMA_SLACK, "joint_positions",
                    "acceleration above the plan's", "rad/s^2", offset=1)  # fmt: skip
    # The joints must put the TCP where the file says (an edited joint or pose breaks this).
    X = fk(q, kin) @ X_FT
    X_file = pose_from_vector(tcp)
    dp = np.linalg.norm(X[:, :3, 3] - X_file[:, :3, 3], axis=1)
    dr = np.linalg.norm(X[:, :3, :3] - X_file[:, :3, :3], axis=(1, 2))
    bad = (dp > POSE_TOLERANCE) | (dr > POSE_TOLERANCE)
    if bad.any():
        i = int(np.argmax(bad))
        raise UnsafeExportError(
            f"joint_positions at sample {i}: the arm's kinematics put the TCP {dp[i] * 1e3:.3g} mm"
            f" / {math.degrees(dr[i]):.3g} deg from tcp_pose_vectors[{i}]"
        )
    _validate_safety(data, rate, kin, force_limit_max_N)


def _validate_safety(data: dict, rate: float, kin, force_limit_max_N: float) -> None:
    _num(data, "safety.start_tolerance_rad", 0.0, math.radians(30.0), lo_open=True)
    _num(data, "safety.force_limit_N", 0.0, force_limit_max_N, lo_open=True)
    window = _num(data, "safety.force_window_s", 0.0, 1.0)
    n_win = _int(data, "safety.force_window_samples", 1, int(rate))
    if n_win != max(1, int(round(window * rate))):
        raise UnsafeExportError(
            f"safety.force_window_samples: {n_win} cycles is not force_window_s = {window:g} s at"
            f" {rate:g} Hz"
        )
    _num(data, "safety.payload_kg", 0.0, kin.max_payload_kg, lo_open=True)
    cog = _arr(data, "safety.payload_cog_in_F_m", (3,))
    if cog.ndim != 1 or np.linalg.norm(cog) > 1.0:
        raise UnsafeExportError(
            f"safety.payload_cog_in_F_m: must be 3 values within 1 m, got {cog}"
        )
    if "run_options" in data:  # baked into the path by the exporter (robot/motion.py)
        _num(data, "run_options.speed_scale", 0.0, 1.0, lo_open=True)
        _num(data, "run_options.air_offset_m", 0.0, 0.2)
    look = _num(data, "safety.servoj_lookahead_s", *LOOKAHEAD_RANGE_S)
    _num(data, "safety.servoj_gain", *GAIN_RANGE)
    need = int(math.ceil(look * rate - 1e-9))
    _int(data, "safety.hold_samples", need, int(rate))
