"""Ideal pipe against ideal fitting in the x_H-z_H section: first touch and penetration.

The whole action lies in the x_H-z_H plane, and for a pipe near the bore axis the parts'
extreme points towards each other lie in that plane too (a tilted cylinder's cross-section is
an ellipse whose extreme point along x_H is on the x_H axis), so the section decides contact
between the ideal parts there. Not always: a pipe whose end face crosses the entry plane far
off the axis (|x| of a few millimetres) can first touch the edge at the bore's sides, out of
the plane, where the section still sees a gap; ``pih_drake.trajectory.clearance`` bounds the 3D distance
for what must be certain (where an episode may start). The section is used for planning:

* pipe: the rectangle of width 2r behind the end face. With the end-face centre ``c`` and
  tilt ``theta`` (``z_P = (-sin theta, -cos theta)`` in (x, z)), its end rim points are
  ``A = c + r (cos theta, -sin theta)`` (the upper, leading one) and
  ``B = c - r (cos theta, -sin theta)``; its sides run back along ``b = (sin theta, cos theta)``.
* fitting: material at z <= 0 outside the bore |x| < R, with an optional 45 degree chamfer
  of leg ``ch`` at the entry edge, and the bore's bottom at z = -depth.

``first_touch_z`` moves the pipe along -z_H at fixed x (the bore axis direction) and returns
the end-face centre's z at the first contact, in closed form. ``penetration`` is an exact
separating-axis overlap depth, used to check paths.

Pure numpy (no pydrake).
"""

from __future__ import annotations

import math

import numpy as np

_FAR = 1.0  # m; "infinite" extent of the fitting's face pieces


def rim_points(c_xz, theta_rad: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    """End rim points (A leading/upper, B lower) in (x, z) for end-face centre ``c_xz``."""
    c = np.asarray(c_xz, dtype=float)
    u = np.array([math.cos(theta_rad), -math.sin(theta_rad)])
    return c + r * u, c - r * u


def first_touch_z(
    x_m: float, theta_rad: float, r: float, R: float, chamfer_m: float, depth_m: float
) -> float:
    """z_H of the end-face centre when the pipe, moved along -z_H at offset x, first touches.

    Candidates (the first contact is the one at the highest leading-point z):
    the leading rim point A on the face or on the chamfer; the lower rim point B on the face
    or chamfer; an entry-edge corner on the end face; an upper entry-edge corner on the
    pipe's upper side (the tip inside the bore, its upper side against the bore's edge);
    the tip on the bore's bottom.

    Args:
        x_m: x_H of the end-face centre.
        theta_rad: tilt (>= 0).
        r: pipe radius; R: bore radius; chamfer_m: chamfer leg; depth_m: bore depth.

    Returns:
        z_H of the end-face centre at first touch (metres).
    """
    s, c = math.sin(theta_rad), math.cos(theta_rad)
    xa, xb = x_m + r * c, x_m - r * c
    out = R + chamfer_m  # |x| where the flat face begins

    def surface_z(xp: float) -> float | None:
        """Top of the material at x (None over the bore opening)."""
        ax = abs(xp)
        if ax >= out:
            return 0.0
        if ax >= R:
            return -(out - ax)
        return None

    cands = [-depth_m]  # tip on the bore's bottom
    za = surface_z(xa)
    if za is not None:
        cands.append(za)
    zb = surface_z(xb)
    if zb is not None:
        cands.append(zb - 2 * r * s)  # z_A = z_B - 2 r sin(theta)
    edges = [(out, 0.0), (R, -chamfer_m)]  # entry-edge circles: (radius, z)
    for rq, qz in edges:
        # The end face against an edge circle: in 3-D, off the section plane.
        zc = _disc_on_circle(x_m, theta_rad, r, rq, qz)
        if zc is not None:
            cands.append(zc - r * s)
        # The pipe's upper side against the circle's top point (in the section plane: the
        # cylinder's section at the entry is an ellipse whose top is on the plane).
        if rq > xa and s > 1e-15:
            cands.append(qz - (rq - xa) * (c / s))
    return max(cands) + r * s


def _disc_on_circle(x_m: float, theta_rad: float, r: float, rq: float, qz: float):
    """End-face centre z at which the tilted end-face disc, moved along -z, meets the circle.

    The circle (radius ``rq`` about the bore axis, at z = ``qz``) point of abscissa u lies in
    the disc's footprint when ``(u - x)^2 / cos^2 + rq^2 - u^2 <= r^2``; the end-face plane,
    ``z = z_c - (u - x) tan``, meets the point of largest such u first.

    Returns:
        z_c of that contact, or None if the disc's footprint never covers the circle.
    """
    s, c = math.sin(theta_rad), math.cos(theta_rad)
    if s < 1e-15:
        return qz if abs(x_m) + r > rq else None
    k, c2 = (s / c) ** 2, c * c
    disc = x_m * x_m / c2 - k * (rq * rq - r * r)
    if disc < 0:
        return None
    root = math.sqrt(disc)
    u_hi, u_lo = (x_m / c2 + root) / k, (x_m / c2 - root) / k
    if u_hi < -rq or u_lo > rq:
        return None
    u = min(u_hi, rq)
    return qz + (u - x_m) * (s / c)


def _pipe_polygon(c_xz, theta_rad: float, r: float, length_m: float) -> np.ndarray:
    a, b = rim_points(c_xz, theta_rad, r)
    back = length_m * np.array([math.sin(theta_rad), math.cos(theta_rad)])
    return np.array([a, a + back, b + back, b])


def _fitting_pieces(R: float, chamfer_m: float, depth_m: float) -> list[np.ndarray]:
    """Convex polygons (x, z) of the fitting's material in the section."""
    out = R + chamfer_m
    bottom = -depth_m - _FAR
    top = [[R, -chamfer_m], [out, 0.0]] if chamfer_m > 0 else [[R, 0.0]]
    upper = np.array(top + [[_FAR, 0.0], [_FAR, bottom], [R, bottom]])
    lower = upper * np.array([-1.0, 1.0])
    base = np.array([[-R, -depth_m], [R, -depth_m], [R, bottom], [-R, bottom]])
    return [upper, lower[::-1], base]


def _overlap(P: np.ndarray, Q: np.ndarray) -> float:
    """Separating-axis overlap depth of two convex polygons (<= 0: apart or touching)."""
    depth = math.inf
    for poly in (P, Q):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        pp, qq = P @ normals.T, Q @ normals.T
        ov = np.minimum(pp.max(0) - qq.min(0), qq.max(0) - pp.min(0))
        depth = min(depth, float(ov.min()))
    return depth


def penetration(
    c_xz,
    theta_rad: float,
    r: float,
    R: float,
    chamfer_m: float,
    depth_m: float,
    length_m: float = 0.12,
) -> float:
    """Overlap depth (m) of the ideal pipe with the ideal fitting; <= 0 means no overlap."""
    pipe = _pipe_polygon(c_xz, theta_rad, r, length_m)
    return max(_overlap(pipe, piece) for piece in _fitting_pieces(R, chamfer_m, depth_m))
