"""The robot-side geometry of a run: speeds, stops, the air offset, time scaling, start checks.

Pure numpy functions on an export's data (joint samples at the controller rate, TCP poses in
the controller's Base, the taught hole frame H), shared by the exporter, the URScript
program and the RTDE runner so that they compute the same numbers.
"""

from __future__ import annotations

import numpy as np


def joint_accel_max(q: np.ndarray, rate_hz: float) -> np.ndarray:
    """(6,) largest per-sample joint acceleration (second differences), rad/s^2."""
    q = np.asarray(q, dtype=float)
    if len(q) < 3:
        return np.zeros(6)
    return (np.abs(np.diff(q, 2, axis=0)) * rate_hz**2).max(axis=0)
