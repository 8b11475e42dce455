"""Run an exported insertion: start check, slow move to the start, servoJ stream, force guard.

``run_insertion(robot, export, log_path)`` drives any object with ``URRTDE``'s methods (the
real controller, or a recorded stand-in in the tests) through the same steps as the URScript
program of ``pih_drake.robot.export``, with the same numbers (read from insertion.json):

1. the actual joints against the path's first sample (``export.start_check``): refuse to
   move if any joint is off by more than the tolerance or would turn more than 180 deg, or
   if the speed slider is below 100% (the controller would stretch each servoJ and the
   fixed-period stream would skip samples, docs/robot.md);
2. set the TCP and payload, move slowly to the first sample (moveJ), tare the force sensor
   (e-Series);
3. one servoJ per controller cycle (``initPeriod`` / ``waitPeriod``), the last sample held
   for the lookahead time; every cycle the actual joints, TCP pose and TCP force are logged
   and the mean TCP force over the force window is compared with the limit: above it,
   servoStop and stopJ at once;
4. the log written as CSV (atomically, with every cycle run: also after Ctrl-C or a robot
   error, which first stop the arm), the final TCP pose against the plan.

``dry_run=True`` does all of it except sending anything to the robot: it reads the state at
the controller rate for the length of the path (the arm stands still), so the start check,
the force readings and the log can be looked at before the first motion.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pih_drake.cell.kinematics import pose_vector
from pih_drake.files import atomic_write_text
from pih_drake.robot.export import (
    FORMAT_NAME,
    MOVEJ_ACCEL,
    MOVEJ_SPEED,
    STOP_DECEL_RAD_S2,
    start_check,
)

#: The stream runs only with the speed slider (and any speed scaling) at 100%.
MIN_SPEED_SCALING = 0.999


class ExportFileError(ValueError):
    """An export folder is missing or its insertion.json is not one (one line)."""


class StartCheckError(RuntimeError):
    """The robot is not at the path's start: nothing was moved."""


@dataclass(frozen=True)
class LoadedExport:
    """What the runner reads from an export's insertion.json."""

    model: str
    series: str
    rate_hz: float
    times: np.ndarray
    q: np.ndarray
    tcp_pose_vectors: np.ndarray
    tcp_in_flange: np.ndarray
    payload_kg: float
    payload_cog_m: np.ndarray
    start_tolerance_rad: float
    force_limit_N: float
    force_window_samples: int
    lookahead_s: float
    gain: float
    hold_samples: int


def load_export(folder: str | Path) -> LoadedExport:
    """Read ``folder/insertion.json`` (JSON only: a received file is data)."""
    p = Path(folder) / "insertion.json"
    if not p.is_file():
        raise ExportFileError(
            f"EXPORT_DIR: {p} not found (python -m pih_drake.robot.export writes it)"
        )
    try:
        d = json.loads(p.read_text())
        if d.get("format") != FORMAT_NAME or d.get("version") != 2:
            raise ExportFileError(
                f"EXPORT_DIR: {p} is not a {FORMAT_NAME} version 2 file; export it again"
            )
        s, r = d["safety"], d["robot"]
        ex = LoadedExport(
            model=str(r["model"]),
            series=str(r["series"]),
            rate_hz=float(d["rate_hz"]),
            times=np.array(d["times"], dtype=float),
            q=np.array(d["joint_positions"], dtype=float),
            tcp_pose_vectors=np.array(d["tcp_pose_vectors"], dtype=float),
            tcp_in_flange=pose_vector(np.array(d["cell"]["X_FT"], dtype=float)),
            payload_kg=float(s["payload_kg"]),
            payload_cog_m=np.array(s["payload_cog_in_F_m"], dtype=float),
            start_tolerance_rad=float(s["start_tolerance_rad"]),
            force_limit_N=float(s["force_limit_N"]),
            force_window_samples=int(s["force_window_samples"]),
            lookahead_s=float(s["servoj_lookahead_s"]),
            gain=float(s["servoj_gain"]),
            hold_samples=int(s["hold_samples"]),
        )
    except ExportFileError:
        raise
    except (KeyError, TypeError, ValueError) as e:
        raise ExportFileError(
            f"EXPORT_DIR: {p} is not a valid export ({type(e).__name__}: {e})"
        ) from None
    n = len(ex.times)
    if ex.q.shape != (n, 6) or ex.tcp_pose_vectors.shape != (n, 6) or n < 2:
        raise ExportFileError(f"EXPORT_DIR: {p} has inconsistent sample arrays")
    return ex


@dataclass
class RunResult:
    """How a run ended."""

    reason: str  # "done", "force_limit", "dry_run"
    samples_sent: int
    max_force_N: float
    final_tcp_error_m: float
    log: Path | None


LOG_COLUMNS = (
    ["t_s", "sample"]
    + [f"q_cmd_{j}" for j in range(1, 7)]
    + [f"q_act_{j}" for j in range(1, 7)]
    + [f"tcp_plan_{k}" for k in ("x", "y", "z", "rx", "ry", "rz")]
    + [f"tcp_act_{k}" for k in ("x", "y", "z", "rx", "ry", "rz")]
    + ["fx", "fy", "fz", "force_N", "force_mean_N", "speed_scaling"]
)


def _write_csv(path: Path, rows: list[list[float]]) -> None:
    lines = [",".join(LOG_COLUMNS)] + [",".join(f"{v:.9g}" for v in r) for r in rows]
    atomic_write_text(path, "".join(line + "\n" for line in lines))


def run_insertion(
    robot, ex: LoadedExport, log_path: str | Path, dry_run: bool = False, sleep=time.sleep
) -> RunResult:
    """Run (or dry-run) the export ``ex`` on ``robot``; write the CSV log to ``log_path``.

    ``sleep`` paces the dry run (which sends no servoJ, whose waitPeriod would pace it).

    Raises:
        StartCheckError: the robot is not at the path's start (nothing was sent).
    """
    log_path = Path(log_path)
    q_now = robot.actual_q()
    why = start_check(q_now, ex.q[0], ex.start_tolerance_rad)
    if why:
        raise StartCheckError(f"start check: {why}")
    scaling = robot.speed_scaling()
    if not dry_run and scaling < MIN_SPEED_SCALING:
        raise StartCheckError(
            f"start check: the speed slider is at {scaling * 100:.0f}%: a fixed-period servoJ "
            "stream skips samples when the controller slows down; set it to 100% (for a slow "
            "first run use the URScript program, docs/robot.md)"
        )
    if not dry_run:
        robot.set_tcp(ex.tcp_in_flange)
        robot.set_payload(ex.payload_kg, ex.payload_cog_m)
        robot.move_j(ex.q[0], MOVEJ_SPEED, MOVEJ_ACCEL)
        if ex.series == "e-Series":
            robot.zero_ft_sensor()
    targets = np.concatenate([ex.q[1:], np.repeat(ex.q[-1:], ex.hold_samples, axis=0)])
    plan = np.concatenate(
        [ex.tcp_pose_vectors[1:], np.repeat(ex.tcp_pose_vectors[-1:], ex.hold_samples, axis=0)]
    )
    rows: list[list[float]] = []
    try:
        reason, max_force = _stream(robot, ex, targets, plan, rows, dry_run, sleep)
    except BaseException:
        # Ctrl-C, a refused command, a lost connection: stop the arm, keep the log so far.
        if not dry_run:
            _stop_quietly(robot)
        _write_csv(log_path, rows)
        raise
    _write_csv(log_path, rows)
    final = robot.actual_tcp_pose()
    err = float(np.linalg.norm(final[:3] - ex.tcp_pose_vectors[-1, :3]))
    return RunResult(reason, 0 if dry_run else len(rows), max_force, err, log_path)


def _stream(robot, ex: LoadedExport, targets, plan, rows, dry_run: bool, sleep):
    """The servoJ loop; appends one log row per cycle. Returns ``(reason, max mean force)``."""
    dt, n = 1.0 / ex.rate_hz, len(ex.times)
    window = np.zeros(ex.force_window_samples)
    reason, max_force = "dry_run" if dry_run else "done", 0.0
    for k, (q_cmd, tcp_plan) in enumerate(zip(targets, plan)):
        t_start = None if dry_run else robot.init_period()
        if not dry_run:
            robot.servo_j(q_cmd, dt, ex.lookahead_s, ex.gain)
        q_act, tcp, f = robot.actual_q(), robot.actual_tcp_pose(), robot.actual_tcp_force()
        f_norm = float(np.linalg.norm(f[:3]))
        window[k % len(window)] = f_norm
        f_mean = float(window.mean())
        max_force = max(max_force, f_mean)
        rows.append([ex.times[0] + (k + 1) * dt, min(k + 1, n - 1), *q_cmd, *q_act, *tcp_plan,
                     *tcp, *f[:3], f_norm, f_mean, robot.speed_scaling()])  # fmt: skip
        if f_mean > ex.force_limit_N:
            if not dry_run:
                robot.servo_stop(STOP_DECEL_RAD_S2)
                robot.stop_j(STOP_DECEL_RAD_S2)
            return "force_limit", max_force
        if dry_run:
            sleep(dt)  # read at about the controller rate; nothing is sent
        else:
            robot.wait_period(t_start)
    if not dry_run:
        robot.servo_stop(STOP_DECEL_RAD_S2)
    return reason, max_force


def _stop_quietly(robot) -> None:
    for stop in (robot.servo_stop, robot.stop_j):
        try:
            stop(STOP_DECEL_RAD_S2)
        except Exception:  # noqa: BLE001 - best effort: the connection may be gone
            pass
