"""Classical quasi-static peg-in-hole theory (Simunovic 1979, Whitney 1982) for one rig.

A rigid, chamferless peg of diameter ``d`` in a rigid hole of diameter ``D`` (radial clearance
``c = (D - d) / 2``, Whitney's clearance ratio ``c* = (D - d) / D``) is held by a compliant
support: a lateral spring ``K_x`` and an angular spring ``K_theta`` acting at the compliance
centre C, a point on the peg axis a distance ``L`` behind the tip (the end-face centre T).
The support's compliance matrix at C is diagonal (a lateral force at C only translates the
peg, a moment only rotates it); along the hole axis the support is a rigid driver that moves C
slowly inwards. Coulomb friction ``mu`` at every contact, quasi-static (no inertia), rigid
parts, motion in the plane of the initial tilt. Everything is exact in the angle (no small-
angle approximation in :func:`trajectory`); the small-angle forms are given alongside.

Plane coordinates (metres, radians): ``x`` lateral (hole axis at x = 0), ``z`` depth below the
entry face (positive into the hole). The peg's tilt ``theta > 0`` points its tip towards -x:
peg axis (inwards) ``u = (-sin theta, cos theta)``. Contacts:

* A: the tip's corner on the -x side against the hole wall x = -R (normal force ``f1`` on the
  peg along +x, friction ``mu f1`` outwards);
* B: the entry edge (x = +R, z = 0) against the peg's +x side, a distance ``l`` behind the
  tip's face plane (normal force ``f2`` along the side's inward normal, friction ``mu f2``
  along -u).

docs/simulation.md ("Against the quasi-static theory") derives every formula here; the Drake
rig that checks them is ``benchmarks/quasistatic.py``. Pure numpy: nothing downstream.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Phase labels of :func:`trajectory`.
FREE = "free"
ONE_A = "one-point A"
ONE_B = "one-point B"
TWO = "two-point"
WEDGED = "wedged"
JAMMED = "jammed"


@dataclass(frozen=True)
class Rig:
    """Geometry, support and friction (SI units).

    Attributes:
        peg_diameter_m: d.
        hole_diameter_m: D (> d).
        K_x_N_m: lateral stiffness of the support at the compliance centre.
        K_theta_Nm_rad: angular stiffness about the compliance centre.
        L_m: compliance centre's distance behind the tip along the peg axis (0 = at the tip).
        mu: Coulomb friction coefficient (same at both contacts).
    """

    peg_diameter_m: float
    hole_diameter_m: float
    K_x_N_m: float
    K_theta_Nm_rad: float
    L_m: float
    mu: float

    def __post_init__(self) -> None:
        if not 0 < self.peg_diameter_m < self.hole_diameter_m:
            raise ValueError(
                f"peg_diameter_m must be in (0, hole_diameter_m={self.hole_diameter_m!r}), "
                f"got {self.peg_diameter_m!r}"
            )
        for name in ("K_x_N_m", "K_theta_Nm_rad"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not self.L_m >= 0:
            raise ValueError(f"L_m must be >= 0, got {self.L_m!r}")
        if not self.mu >= 0:
            raise ValueError(f"mu must be >= 0, got {self.mu!r}")

    @property
    def r(self) -> float:
        return self.peg_diameter_m / 2

    @property
    def R(self) -> float:
        return self.hole_diameter_m / 2

    @property
    def clearance_m(self) -> float:
        """Radial clearance c = (D - d) / 2."""
        return self.R - self.r

    @property
    def clearance_ratio(self) -> float:
        """Whitney's clearance ratio c* = (D - d) / D."""
        return (self.hole_diameter_m - self.peg_diameter_m) / self.hole_diameter_m


# --- geometry --------------------------------------------------------------------------------


def two_point_length(d_m: float, D_m: float, theta_rad) -> np.ndarray:
    """Length l (along the peg side, tip face plane to entry edge) at which a peg tilted by
    theta touches the wall with its tip and the entry edge with its side: exact
    l sin(theta) + d cos(theta) = D."""
    th = np.asarray(theta_rad, dtype=float)
    return (D_m - d_m * np.cos(th)) / np.sin(th)


def two_point_length_small_angle(d_m: float, D_m: float, theta_rad) -> np.ndarray:
    """Small-angle form of :func:`two_point_length`: l = c* D / theta = 2 c / theta (the
    next terms are + d theta / 2 + c theta / 3)."""
    return (D_m - d_m) / np.asarray(theta_rad, dtype=float)


def tip_depth_from_length(r_m: float, l_m, theta_rad) -> np.ndarray:
    """Depth of the tip-face centre when the side point at length l is at the entry plane."""
    th = np.asarray(theta_rad, dtype=float)
    return np.asarray(l_m) * np.cos(th) - r_m * np.sin(th)


def wedging_possible(l_m, mu: float, d_m: float) -> np.ndarray:
    """Two-point contact at length l can wedge (the two friction cones contain the line
    between the contacts): l < mu d. Exact for this geometry (docs/simulation.md)."""
    return np.asarray(l_m) < mu * d_m


def wedging_angle_range(d_m: float, D_m: float, mu: float) -> tuple[float, float] | None:
    """Tilts (rad) at which two-point contact starts with l < mu d (wedging possible).

    l(theta) < mu d  <=>  d (cos theta + mu sin theta) > D, so a range exists only when
    mu > sqrt(D^2 / d^2 - 1); None otherwise.
    """
    amp = d_m * np.hypot(1.0, mu)
    if amp <= D_m:
        return None
    half = np.arccos(D_m / amp)
    phi = np.arctan(mu)
    return float(max(phi - half, 0.0)), float(phi + half)


def wedging_angle_small_angle(d_m: float, D_m: float, mu: float) -> float:
    """Whitney's small-angle wedging threshold: 2c / theta < mu d  <=>  theta > (D - d) / (mu d)
    (about c* / mu)."""
    return (D_m - d_m) / (mu * d_m) if mu > 0 else np.inf


def jam_length(rig: Rig, theta_rad: float) -> float:
    """Length l below which two-point sliding needs unbounded insertion force (det = 0).

    l_jam = sin(th) [(1 - mu^2)(L sin th + r cos th) + 2 mu (L cos th - r sin th)]; small
    angles: theta ((1 - mu^2) r + 2 mu L). A compliance centre far behind the tip (large L)
    jams at a longer l.
    """
    s, k, mu, L, r = np.sin(theta_rad), np.cos(theta_rad), rig.mu, rig.L_m, rig.r
    return float(s * ((1 - mu * mu) * (L * s + r * k) + 2 * mu * (L * k - r * s)))


# --- statics ---------------------------------------------------------------------------------


def _tip(rig: Rig, x_c: float, z_c: float, th: float) -> tuple[float, float]:
    return x_c - rig.L_m * np.sin(th), z_c + rig.L_m * np.cos(th)


def _side_length(rig: Rig, z_c: float, th: float) -> float:
    """l: distance from the tip face plane, along the +x side, to the entry plane."""
    _, z_t = _tip(rig, 0.0, z_c, th)
    return (z_t + rig.r * np.sin(th)) / np.cos(th)


def gaps(rig: Rig, x_c: float, z_c: float, th: float) -> tuple[float, float]:
    """(g_A, g_B) >= 0 when admissible: corner A's distance from the wall x = -R, and the
    entry edge's distance outside the +x side (inf while that side is above the entry)."""
    x_t, _ = _tip(rig, x_c, z_c, th)
    s, k = np.sin(th), np.cos(th)
    g_a = x_t - rig.r * k + rig.R
    length = _side_length(rig, z_c, th)
    g_b = rig.R - (x_t + rig.r * k + length * s) if length > 0 else np.inf
    return float(g_a), float(g_b)


def contact_coefficients(rig: Rig, z_c: float, th: float) -> np.ndarray:
    """Rows (x force, moment about C, axial force) per unit normal force of contacts A and B,
    sliding inwards (friction at mu, outwards): a 3 x 2 matrix. The driver's force equals
    minus the axial row (it supplies the insertion force at C, no moment)."""
    s, k, mu, L, r = np.sin(th), np.cos(th), rig.mu, rig.L_m, rig.r
    length = _side_length(rig, z_c, th)
    # A: force (1, -mu) at a1 = (-L s - r k, L k - r s) from C; moment a_x F_z - a_z F_x.
    m_a = mu * (L * s + r * k) - (L * k - r * s)
    # B: force (-k + mu s, -s - mu k) at the side point; its moment simplifies to L - l - mu r.
    m_b = L - length - mu * r
    return np.array([[1.0, -k + mu * s], [m_a, m_b], [-mu, -s - mu * k]])


def _spring(rig: Rig, x_c: float, th: float, x_c0: float, th0: float) -> np.ndarray:
    """(F_x, M) the springs apply to the peg at C."""
    return np.array([-rig.K_x_N_m * (x_c - x_c0), -rig.K_theta_Nm_rad * (th - th0)])


def _newton(fun, v0: np.ndarray, tol: float = 1e-12, iters: int = 60) -> np.ndarray | None:
    v = np.array(v0, dtype=float)
    for _ in range(iters):
        f = fun(v)
        if np.max(np.abs(f)) < tol:
            return v
        J = np.empty((len(f), len(v)))
        for j in range(len(v)):
            h = 1e-7 * max(1.0, abs(v[j]))
            dv = v.copy()
            dv[j] += h
            J[:, j] = (fun(dv) - f) / h
        try:
            step = np.linalg.solve(J, -f)
        except np.linalg.LinAlgError:
            return None
        v = v + step
    return v if np.max(np.abs(fun(v))) < 1e-9 else None


def trajectory(
    rig: Rig,
    theta0_rad: float,
    tip_x0_m: float,
    z_c_m: np.ndarray,
    force_cap_N: float = 1e4,
    stop_at_wedge: bool = True,
) -> dict[str, np.ndarray]:
    """Quasi-static insertion: the state at each compliance-centre depth ``z_c_m`` (increasing).

    The springs are relaxed at the start: tilt ``theta0_rad`` and tip-centre lateral position
    ``tip_x0_m`` (the tip must be inside the hole's projection: chamferless, it cannot cross
    the entry face otherwise). Each depth is solved from the previous one (continuation).

    Returns arrays per depth: ``z_tip_m`` (tip-centre depth), ``theta_rad``, ``x_c_m``,
    ``f1_N`` / ``f2_N`` (normal forces at A / B), ``Fz_N`` (insertion force), ``Fx_N`` / ``M_Nm``
    (spring reactions at C), ``l_m`` (side length at the entry plane, nan above it),
    ``phase`` (labels above). Once wedged or jammed the state is frozen (the peg stalls; the
    theory bounds no force) and the insertion force is inf. With ``stop_at_wedge=False`` a
    two-point contact that could wedge is followed on its sliding branch instead (rigid
    Coulomb statics admit both there: the squeeze that holds a wedged peg is not determined).

    Raises:
        ValueError: if the tip starts outside the hole's projection.
    """
    x_c0 = tip_x0_m + rig.L_m * np.sin(theta0_rad)
    r, R = rig.r, rig.R
    if not (tip_x0_m - r * np.cos(theta0_rad) > -R and tip_x0_m + r * np.cos(theta0_rad) < R):
        raise ValueError(
            f"tip_x0_m must keep the tip's projection inside the hole (|x| < {R - r:.6g} m "
            f"+ r (1 - cos theta0)), got {tip_x0_m!r}"
        )
    zs = np.asarray(z_c_m, dtype=float)
    out = {
        k: np.full(len(zs), np.nan)
        for k in ("z_tip_m", "theta_rad", "x_c_m", "f1_N", "f2_N", "Fz_N", "Fx_N", "M_Nm", "l_m")
    }
    phases: list[str] = []
    x_c, th, phase = x_c0, theta0_rad, FREE
    f = np.zeros(2)
    frozen_z = None
    for i, z in enumerate(zs):
        if phase in (WEDGED, JAMMED):
            z = frozen_z
        else:
            x_c, th, f, phase, z = _solve_depth(
                rig, z, x_c, th, f, phase, x_c0, theta0_rad, stop_at_wedge
            )
            if phase in (WEDGED, JAMMED):
                frozen_z = z
        length = _side_length(rig, z, th)
        fx, m = _spring(rig, x_c, th, x_c0, theta0_rad)
        fz = float(-(contact_coefficients(rig, z, th)[2] @ f))
        if phase in (WEDGED, JAMMED) or fz > force_cap_N:
            fz = np.inf
        vals = dict(
            z_tip_m=_tip(rig, x_c, z, th)[1],
            theta_rad=th,
            x_c_m=x_c,
            f1_N=f[0],
            f2_N=f[1],
            Fz_N=fz,
            Fx_N=fx,
            M_Nm=m,
            l_m=length if length > 0 else np.nan,
        )
        for k, v in vals.items():
            out[k][i] = v
        phases.append(phase)
    out["phase"] = np.array(phases)
    return out


def _solve_depth(rig, z, x_c, th, f, phase, x_c0, th0, stop_at_wedge=True):
    """Advance the active set to depth z; returns (x_c, theta, f, phase, z)."""
    for _ in range(4):  # a depth step changes the active set at most a few times
        if phase == FREE:
            x_n, th_n, f_n = x_c0, th0, np.zeros(2)
        elif phase == ONE_A:
            sol = _newton(lambda v: _res_one(rig, z, v, 0, x_c0, th0), np.r_[x_c, th, f[0]])
            if sol is None:
                return x_c, th, f, JAMMED, z
            x_n, th_n, f_n = sol[0], sol[1], np.r_[sol[2], 0.0]
        elif phase == ONE_B:
            sol = _newton(lambda v: _res_one(rig, z, v, 1, x_c0, th0), np.r_[x_c, th, f[1]])
            if sol is None:
                return x_c, th, f, JAMMED, z
            x_n, th_n, f_n = sol[0], sol[1], np.r_[0.0, sol[2]]
        else:  # TWO
            th_n = _two_point_angle(rig, z, th)
            x_n = rig.L_m * np.sin(th_n) + rig.r * np.cos(th_n) - rig.R
            A = contact_coefficients(rig, z, th_n)[:2]
            if np.linalg.det(A) >= 0:
                return x_c, th, f, JAMMED, z
            f_n = np.linalg.solve(A, -_spring(rig, x_n, th_n, x_c0, th0))
        g_a, g_b = gaps(rig, x_n, z, th_n)
        tol = 1e-10
        new = phase
        if phase == FREE:
            new = ONE_B if g_b < -tol else (ONE_A if g_a < -tol else FREE)
        elif phase == ONE_A:
            new = FREE if f_n[0] < 0 else (TWO if g_b < -tol else ONE_A)
        elif phase == ONE_B:
            new = FREE if f_n[1] < 0 else (TWO if g_a < -tol else ONE_B)
        elif f_n[0] < 0 and f_n[1] < 0:
            return x_c, th, f, JAMMED, z
        elif f_n[0] < 0:
            new = ONE_B
        elif f_n[1] < 0:
            new = ONE_A
        if new == phase:
            return x_n, th_n, f_n, phase, z
        if new == TWO and phase != TWO and stop_at_wedge:
            length = _side_length(rig, z, th_n)
            if wedging_possible(length, rig.mu, rig.peg_diameter_m):
                return x_n, th_n, f_n, WEDGED, z
        phase = new
    return x_n, th_n, f_n, phase, z


def _res_one(rig: Rig, z: float, v: np.ndarray, which: int, x_c0: float, th0: float):
    """Residual of one-point contact (A: which=0, B: 1): gap = 0 and the spring balance."""
    x_c, th, fn = v
    coef = contact_coefficients(rig, z, th)[:2, which]
    bal = _spring(rig, x_c, th, x_c0, th0) + coef * fn
    g = gaps(rig, x_c, z, th)[which]
    return np.r_[g, bal]


def _two_point_angle(rig: Rig, z_c: float, th_hint: float) -> float:
    """Tilt with both A and B in contact at compliance-centre depth z_c (bisection).

    The two gaps give l sin(th) + d cos(th) = D with l = (z_c + L cos th + r sin th) / cos th.
    """

    def h(th):
        return (
            _side_length(rig, z_c, th) * np.sin(th)
            + rig.peg_diameter_m * np.cos(th)
            - (rig.hole_diameter_m)
        )

    lo, hi = 1e-12, max(th_hint, 1e-6)
    while h(hi) < 0 and hi < 1.5:
        hi = min(1.5, hi * 1.5)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if h(mid) < 0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-15:
            break
    return 0.5 * (lo + hi)


def events(traj: dict[str, np.ndarray]) -> dict[str, float]:
    """Tip depths (m) where one-point and two-point contact begin (nan if never), whether and
    where the peg stalls (wedged / jammed), the tilt at two-point onset and the side length l
    there."""
    ph, z = traj["phase"], traj["z_tip_m"]

    def first(mask):
        idx = np.flatnonzero(mask)
        return (float(z[idx[0]]), int(idx[0])) if len(idx) else (np.nan, -1)

    one, _ = first((ph == ONE_A) | (ph == ONE_B))
    two, i2 = first((ph == TWO) | (ph == WEDGED) | (ph == JAMMED))
    stall, i_s = first((ph == WEDGED) | (ph == JAMMED))
    return dict(
        one_point_depth_m=one,
        two_point_depth_m=two,
        theta_two_point_rad=float(traj["theta_rad"][i2]) if i2 >= 0 else np.nan,
        l_two_point_m=float(traj["l_m"][i2]) if i2 >= 0 else np.nan,
        stall_depth_m=stall,
        stall=str(ph[i_s]) if i_s >= 0 else "",
    )


def jamming_line_moment(rig: Rig, l_m: float, fx_over_fz: float) -> float:
    """Whitney's two-point jamming line (small angles, compliance centre at the tip, moments
    about the tip): the peg slides in iff M / (r F_z) <= lam + mu (1 + lam) F_x / F_z with
    lam = l / (mu d); a larger moment for the push jams it."""
    lam = l_m / (rig.mu * rig.peg_diameter_m)
    return lam + rig.mu * (1 + lam) * fx_over_fz
