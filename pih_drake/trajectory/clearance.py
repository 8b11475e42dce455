"""A lower bound of the 3D distance between the pipe and the ideal fitting (pure numpy).

Used to skip the free approach of an episode (``InsertionPath.first_contact_time``): the
simulation may start at any time before which the distance stays above the contact margins.

* Fitting: axisymmetric about the bore axis z_H, so the distance of a point to it is a 2D
  distance in (rho, z) = (distance from the axis, height) to the material
  ``{z <= 0, rho >= R} U {z <= -depth}`` (entry face outside the bore, bore bottom). A
  chamfer only removes material and the part's outer faces only bound it, so leaving both out
  can only make the distance smaller: the bound stays a bound.
* Pipe: points on its surface (end-face disc and side), in the pipe end frame P shifted by
  the grasp offset. The distance of the solid pipe is attained on its surface, and every
  surface point lies within the cell radius ``e`` of a sample, so
  ``min over samples (distance - e)`` is a lower bound (the distance is 1-Lipschitz). The
  front of the pipe, where contact begins, is sampled finely, the rest coarsely with its own
  (larger) cell radius.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

#: Sample spacing on the front of the pipe (end face and the first ``FRONT_M`` of its side).
FINE_M = 5e-4
FRONT_M = 0.015
#: Sample spacing on the rest of the side.
COARSE_M = 3e-3


def fitting_distance(rho: np.ndarray, z: np.ndarray, R: float, depth: float) -> np.ndarray:
    """Distance (m) of points at (rho, z) in the hole frame to the ideal fitting's material.

    Args:
        rho: distance from the bore axis; z: height above the entry face (metres).
        R: bore radius; depth: bore depth (metres).
    """
    above = np.maximum(z, 0.0)
    # to {z <= 0, rho >= R}: straight down onto the face, sideways to the wall, or the edge
    d_face = np.where(rho >= R, above, np.hypot(R - rho, above))
    d_bottom = np.maximum(z + depth, 0.0)
    return np.minimum(d_face, d_bottom)


@lru_cache(maxsize=8)
def pipe_samples(r: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Surface samples of a pipe (end face at the origin of P, body along -z_P).

    Returns:
        ``(points (N, 3) in P, cell radius (N,))``: every point of the end-face disc and of
        the side lies within the cell radius of some sample (the far end face, behind the
        gripper, is left out: it is never near the fitting).
    """
    pts, rad = [], []

    def side(s0: float, s1: float, h: float) -> None:
        n_ang = max(8, math.ceil(2 * math.pi * r / h))
        n_ax = max(1, math.ceil((s1 - s0) / h))
        a = np.arange(n_ang) * 2 * math.pi / n_ang
        s = s0 + (np.arange(n_ax + 1)) * (s1 - s0) / n_ax
        A, S = np.meshgrid(a, s)
        pts.append(np.stack([r * np.cos(A).ravel(), r * np.sin(A).ravel(), -S.ravel()], 1))
        # arc spacing 2 pi r / n_ang (the chord is shorter), axial spacing (s1 - s0) / n_ax
        e = 0.5 * math.hypot(2 * math.pi * r / n_ang, (s1 - s0) / n_ax)
        rad.append(np.full(A.size, e))

    # end-face disc: rings of radius k h_r, each with points at most h apart along the ring
    n_r = max(1, math.ceil(r / FINE_M))
    h_r = r / n_r
    for k in range(n_r + 1):
        rr = k * h_r
        n = max(1, math.ceil(2 * math.pi * rr / FINE_M))
        a = np.arange(n) * 2 * math.pi / n
        pts.append(np.stack([rr * np.cos(a), rr * np.sin(a), np.zeros(n)], 1))
        # the cell spans radii rr +- h_r / 2 (the centre's: up to h_r / 2), its arc is longest
        # at the outer edge
        e = 0.5 * math.hypot(h_r, 2 * math.pi * (rr + 0.5 * h_r) / n) if k else 0.5 * h_r
        rad.append(np.full(n, e))
    side(0.0, min(FRONT_M, length), FINE_M)
    if length > FRONT_M:
        side(FRONT_M, length, COARSE_M)
    return np.concatenate(pts), np.concatenate(rad)


def gap_lower_bound(
    X_HP: np.ndarray,
    offset_m: tuple[float, float],
    r: float,
    length: float,
    R: float,
    depth: float,
) -> float:
    """A lower bound (m) of the distance between the pipe and the ideal fitting.

    Args:
        X_HP: 4x4 pose of the nominal pipe end frame P in the hole frame H.
        offset_m: the pipe's grasp offsets (dx, dy) along x_P / y_P (metres).
        r, length: pipe radius and length; R, depth: bore radius and depth (metres).

    Returns:
        A number <= the true distance (negative when the parts may overlap).
    """
    p, e = pipe_samples(float(r), float(length))
    q = (p + np.array([offset_m[0], offset_m[1], 0.0])) @ X_HP[:3, :3].T + X_HP[:3, 3]
    d = fitting_distance(np.hypot(q[:, 0], q[:, 1]), q[:, 2], R, depth)
    return float(np.min(d - e))
