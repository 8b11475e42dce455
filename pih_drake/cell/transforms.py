"""Rigid transforms as 4x4 numpy arrays (pure numpy; the robot-side modules share it)."""

from __future__ import annotations

import numpy as np


def inv_pose(X: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4): ``[R^T, -R^T p]``."""
    X = np.asarray(X, dtype=float)
    Xi = np.zeros_like(X)
    Rt = np.swapaxes(X[..., :3, :3], -1, -2)
    Xi[..., :3, :3] = Rt
    Xi[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, X[..., :3, 3])
    Xi[..., 3, 3] = 1.0
    return Xi
