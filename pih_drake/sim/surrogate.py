"""An analytic stand-in for the peg-in-hole simulation (for tests and benchmarks).

Not physics and not a replacement for Drake: a cheap, deterministic function
``(params, perturbation) -> success`` with the qualitative landscape of the tight-fitting
insertion, and with its true success probability computable on any grid. Numbers in mm
and degrees.

The perturbation (``pih_drake.sim.perturbation``): the pipe is displaced in the gripper by ``u``
(in the motion plane, perpendicular to the pipe) and ``v`` (out of the plane), each drawn
from N(0, 0.35 mm) and redrawn while its magnitude exceeds the per-axis bound ``max_mm``.
A study's surrogate backend passes its rule's bound (``SimSpec.max_mm``: 0.35 mm for the
default rule ``per_axis_sigma``; ``pih_drake.sim.perturbation.truncation_mm`` turns a rule into
this bound). Built alone, the model keeps 0.49 mm (rule ``per_axis_mm``): the learner
benchmarks' surrogate landscapes and the figures below were measured with it.

The capture model. With tilt ``theta`` and rotation-point distance ``y`` the ideal offset
at first touch is

    x*(theta, y) = -(r (1 - cos theta) + k_y y sin theta)

(the lip of a tilted pipe must land inside the bore, and the circular movement about the
rotation point carries the end face by about ``y sin theta``). The realised error in the
compliance direction is ``e = x - x* + u cos theta``; the episode succeeds when

    (e / U)^2 + (v / C_v)^2 < 1   with  U = U(theta, phi) if e >= 0 else L(theta),

    L(theta)      = c + k_l sin theta           pipe too low: it hits the face below
                                                 the bore (the fitting cannot move down)
    U(theta, phi) = (c + k_u sin theta) g       pipe too high: the tilted end face wedges
                                                 the fitting up its compliant slide
    g(theta, phi) = clip(1 - max(0, phi - theta - 10 deg) / 40 deg, 0.25, 1)
                                                 an approach much steeper than the tilt
                                                 leads with the pipe's side
    C_v(theta)    = c + k_v sin theta           out of plane: the lip self-centres a little

with the radial clearance ``c`` = 0.4 mm and the pipe radius ``r`` = 6 mm. So a straight
push (x = 0, theta = 0) succeeds only when the perturbation is within the clearance
(68 %), a wedge of tilted insertions (theta >~ 10 deg, x near x*) succeeds every time,
and gross misses fail. On the paper's grid: 12.6 % of the points have p = 1, 15.5 %
p >= 0.99, 63 % p < 0.01, mean 0.27.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import ndtr

from pih_drake.params import PARAM_NAMES, ActionParams, ParameterError, ParameterGrid
from pih_drake.sim.perturbation import MAX_MM, SIGMA_MM, truncated_normal


@dataclass(frozen=True)
class SurrogateSimulator:
    """The analytic capture model of the module docstring.

    Attributes:
        clearance_mm: radial clearance c between pipe and bore.
        pipe_radius_mm: pipe outer radius r.
        k_y: share of ``y sin theta`` in the ideal offset.
        k_low_mm, k_up_mm, k_v_mm: growth of the capture half-widths with ``sin theta``.
        sigma_mm: standard deviation of each perturbation axis.
        max_mm: perturbations beyond this magnitude are redrawn (the per-axis bound of the
            perturbation rule, ``pih_drake.sim.perturbation.truncation_mm``).
    """

    clearance_mm: float = 0.4
    pipe_radius_mm: float = 6.0
    k_y: float = 0.5
    k_low_mm: float = 1.5
    k_up_mm: float = 8.0
    k_v_mm: float = 1.0
    sigma_mm: float = SIGMA_MM
    max_mm: float = MAX_MM

    # --- the model -------------------------------------------------------------------
    def _window(self, points: np.ndarray):
        """Per point: e0 = x - x*, cos theta, L, U, C_v (arrays)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if p.shape[-1] != 4:
            raise ParameterError(f"points must have 4 columns {PARAM_NAMES}, got {p.shape}")
        x, th, ph, y = p[:, 0], np.radians(p[:, 1]), p[:, 2], p[:, 3]
        s, c = np.sin(th), np.cos(th)
        x_star = -(self.pipe_radius_mm * (1.0 - c) + self.k_y * y * s)
        g = np.clip(1.0 - np.maximum(0.0, ph - p[:, 1] - 10.0) / 40.0, 0.25, 1.0)
        lo = self.clearance_mm + self.k_low_mm * s
        up = (self.clearance_mm + self.k_up_mm * s) * g
        cv = self.clearance_mm + self.k_v_mm * s
        return x - x_star, c, lo, up, cv

    def success(self, points: Any, u_mm: Any, v_mm: Any) -> np.ndarray:
        """Outcome for parameter rows ``points`` (N, 4) and perturbations ``u``, ``v`` (N,)."""
        e0, c, lo, up, cv = self._window(points)
        e = e0 + np.asarray(u_mm, dtype=float) * c
        half = np.where(e >= 0.0, up, lo)
        return (e / half) ** 2 + (np.asarray(v_mm, dtype=float) / cv) ** 2 < 1.0

    def sample_perturbation(self, rng: np.random.Generator, size: int = 1) -> np.ndarray:
        """(size, 2) perturbations (u, v) in mm: N(0, sigma) redrawn while |.| > max."""
        return truncated_normal(rng, self.sigma_mm, self.max_mm, size=(size, 2))

    def simulate(self, params: Any, seed: int) -> bool:
        """One episode: success of ``params`` under the perturbation drawn from ``seed``."""
        row = as_param_row(params)
        uv = self.sample_perturbation(np.random.default_rng(seed), 1)[0]
        return bool(self.success(row[None, :], uv[0:1], uv[1:2])[0])

    __call__ = simulate

    # --- the truth ---------------------------------------------------------------------
    def true_probability(self, points: Any, nodes: int = 96) -> np.ndarray:
        """Exact-to-quadrature success probability of parameter rows (N, 4).

        For fixed ``v`` the success set in ``u`` is an interval, whose probability is a
        difference of normal CDFs; ``v`` is integrated by Gauss-Legendre quadrature (with
        ``v = C_v sin t`` when the ellipse ends inside the truncation, to remove the square
        root singularity). Accurate to about 3e-5 with the default nodes (the clipped u-bounds
        have kinks in v), checked against 800 nodes and Monte Carlo in the tests.
        """
        e0, c, lo, up, cv = self._window(points)
        m, sd = self.max_mm, self.sigma_mm
        z_norm = ndtr(m / sd) - ndtr(-m / sd)
        t, wt = np.polynomial.legendre.leggauss(nodes)
        inner = cv <= m
        # v nodes per point (N, nodes) and their quadrature weights including the density
        half_t = 0.5 * math.pi
        v_sub = cv[:, None] * np.sin(half_t * t[None, :])
        w_sub = half_t * wt[None, :] * cv[:, None] * np.cos(half_t * t[None, :])
        v_lin = np.broadcast_to(m * t[None, :], v_sub.shape)
        w_lin = np.broadcast_to(m * wt[None, :], v_sub.shape)
        v = np.where(inner[:, None], v_sub, v_lin)
        w = np.where(inner[:, None], w_sub, w_lin)
        dens = np.exp(-0.5 * (v / sd) ** 2) / (sd * math.sqrt(2.0 * math.pi) * z_norm)
        s = np.sqrt(np.clip(1.0 - (v / cv[:, None]) ** 2, 0.0, None))
        a = (-lo[:, None] * s - e0[:, None]) / c[:, None]
        b = (up[:, None] * s - e0[:, None]) / c[:, None]
        a = np.clip(a, -m, m)
        b = np.clip(b, -m, m)
        pu = np.maximum(ndtr(b / sd) - ndtr(a / sd), 0.0) / z_norm
        return np.clip(np.sum(w * dens * pu, axis=1), 0.0, 1.0)

    def true_probability_on_grid(self, grid: ParameterGrid, nodes: int = 96) -> np.ndarray:
        """True success probability of every grid point, shape (G,)."""
        return self.true_probability(full_points(grid), nodes)

    def grid_simulator(self, grid: ParameterGrid):
        """``simulate(index, seed) -> bool`` over the grid's flat indices."""
        pts = full_points(grid)

        def simulate(index: int, seed: int) -> bool:
            return self.simulate(pts[int(index)], seed)

        return simulate


def full_points(grid: ParameterGrid) -> np.ndarray:
    """(G, 4) rows ``[x_mm, theta_deg, phi_deg, y_mm]`` of a grid (fixed values filled in)."""
    g = len(grid)
    out = np.empty((g, len(PARAM_NAMES)))
    for d, name in enumerate(PARAM_NAMES):
        if name in grid.names:
            out[:, d] = grid.points[:, grid.names.index(name)]
        else:
            out[:, d] = grid.fixed[name]
    return out


def as_param_row(params: Any) -> np.ndarray:
    """``[x_mm, theta_deg, phi_deg, y_mm]`` from ActionParams, a mapping or 4 numbers."""
    if isinstance(params, ActionParams):
        return params.as_array()
    if isinstance(params, Mapping):
        return ActionParams.from_mapping(params).as_array()
    if isinstance(params, Sequence | np.ndarray):
        row = np.asarray(params, dtype=float)
        if row.shape == (4,):
            return row
    raise ParameterError(
        f"params must be ActionParams, a mapping or 4 numbers {PARAM_NAMES}, got {params!r}"
    )
