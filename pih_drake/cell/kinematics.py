"""UR arm kinematics in numpy: forward kinematics and the closed-form inverse (8 branches).

The arms (UR5 / CB3, UR5e, UR10e, UR3e / e-Series) are data: ``models/arms/<arm>.yaml`` holds
Universal Robots' published standard DH table, joint limits, link masses and the controller
rate (``load_arm``). Convention: ``T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, joint zero =
DH zero = the controller's joint zero. ``fk`` gives the pose of the flange frame F (DH frame
6) in the base frame B (DH frame 0, which is the controller's *Base* feature, the frame of
``get_actual_tcp_pose()``). UR pose vectors ``p[x, y, z, rx, ry, rz]`` (rotation vector)
convert with ``pose_vector`` / ``pose_from_vector``. ``follow_branch`` turns a sequence of
flange poses into a continuous joint path on one branch, with the arm's limits checked
(``JointPath``; ``trajectory.joint_path`` feeds it an insertion).

The inverse follows Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10
arms" (2013). A pose has up to 8 solutions, one per *branch*; branch ``b`` is the bit pattern
``b = 4 * shoulder + 2 * wrist + elbow`` choosing the sign of the square-root term in the
formulas for q1, q5 and q3 (see ``BRANCH_NAMES``). Away from the three singularities
(shoulder: wrist centre on the q1 axis cylinder of radius d4; wrist: sin q5 = 0; elbow:
sin q3 = 0) each branch is a smooth function of the pose, so following one branch along a
smooth path gives a smooth joint path.

Pure numpy: nothing here imports pydrake (the module drives the real robot too).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from pih_drake.cell.transforms import inv_pose as _inv
from pih_drake.config import ConfigError, from_dict, load_yaml
from pih_drake.resources import MODELS_DIR

ARMS_DIR = MODELS_DIR / "arms"
#: Arms with a model file ``models/arms/<name>.yaml`` (the scenario's ``arm`` field).
ARM_NAMES: tuple[str, ...] = ("ur5", "ur5e", "ur10e", "ur3e")
DEFAULT_ARM = "ur5"
DEFAULT_ARM_FILE = ARMS_DIR / f"{DEFAULT_ARM}.yaml"

#: UR joint names in DH order (the URDFs' and ROS's names; q = DH theta).
JOINT_NAMES: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)

#: Human-readable names of the 8 IK branches (index = 4*shoulder + 2*wrist + elbow).
BRANCH_NAMES: tuple[str, ...] = tuple(
    f"shoulder{'+-'[s]}/wrist{'+-'[w]}/elbow{'+-'[e]}"
    for s in (0, 1)
    for w in (0, 1)
    for e in (0, 1)
)

# Tolerance on the arguments of acos beyond +-1 still accepted as "on the boundary".
_ACOS_TOL = 1e-9


class KinematicsError(ValueError):
    """Base class of kinematics errors (one-line messages)."""


class UnreachableError(KinematicsError):
    """A pose is out of reach, or a joint position / velocity limit is broken."""


@dataclass(frozen=True)
class DHTable:
    """Standard DH parameters of a 6-axis arm (metres, radians)."""

    d_m: tuple[float, float, float, float, float, float]
    a_m: tuple[float, float, float, float, float, float]
    alpha_rad: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class JointLimits:
    """Joint position, velocity and effort limits (radians, rad/s, N m)."""

    position_lower_rad: tuple[float, float, float, float, float, float]
    position_upper_rad: tuple[float, float, float, float, float, float]
    velocity_rad_s: tuple[float, float, float, float, float, float]
    effort_Nm: tuple[float, float, float, float, float, float]

    def __post_init__(self) -> None:
        lo, hi = np.array(self.position_lower_rad), np.array(self.position_upper_rad)
        if np.any(lo >= hi):
            j = int(np.argmax(lo >= hi))
            raise ConfigError(f"limits: joint {j + 1} lower limit must be below the upper limit")
        if np.any(np.array(self.velocity_rad_s) <= 0):
            raise ConfigError("limits.velocity_rad_s must all be > 0")


@dataclass(frozen=True)
class LinkInertia:
    """Link masses (kg) and centres of mass (m, in DH frame i), UR's published values."""

    mass_kg: tuple[float, float, float, float, float, float]
    com_m: tuple[
        tuple[float, float, float],
        tuple[float, float, float],
        tuple[float, float, float],
        tuple[float, float, float],
        tuple[float, float, float],
        tuple[float, float, float],
    ]

    def __post_init__(self) -> None:
        if any(not m > 0 for m in self.mass_kg):
            raise ConfigError("links.mass_kg must all be > 0")


@dataclass(frozen=True)
class ArmKinematics:
    """One UR arm: DH table, limits, link inertia and controller, as in models/arms/*.yaml.

    Attributes:
        model: the robot's name as UR writes it (``UR5``, ``UR5e``, ...).
        series: ``CB3`` (125 Hz controller) or ``e-Series`` (500 Hz).
        controller_rate_hz: the controller's real-time rate, the only servoj rate exported.
        urdf: the simulated arm, a file in ``models/``.
        max_payload_kg: rated payload (data sheet).
        reach_m: rated reach (data sheet).
    """

    model: str
    series: Literal["CB3", "e-Series"]
    controller_rate_hz: float
    urdf: str
    max_payload_kg: float
    reach_m: float
    dh: DHTable
    limits: JointLimits
    links: LinkInertia

    def __post_init__(self) -> None:
        expected = 125.0 if self.series == "CB3" else 500.0
        if self.controller_rate_hz != expected:
            raise ConfigError(
                f"controller_rate_hz must be {expected:g} for a {self.series} arm, "
                f"got {self.controller_rate_hz!r}"
            )
        d, a, al = self.dh.d_m, self.dh.a_m, self.dh.alpha_rad
        # The closed-form inverse assumes the UR joint layout (parallel joints 2-4).
        ok = (
            abs(a[0]) < 1e-12
            and abs(a[3]) < 1e-12
            and abs(a[4]) < 1e-12
            and abs(a[5]) < 1e-12
            and abs(d[1]) < 1e-12
            and abs(d[2]) < 1e-12
            and np.allclose(al, [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0], atol=1e-9)
        )
        if not ok:
            raise ConfigError("dh: the closed-form inverse needs the UR joint layout")

    @property
    def d(self) -> np.ndarray:
        return np.asarray(self.dh.d_m, dtype=float)

    @property
    def a(self) -> np.ndarray:
        return np.asarray(self.dh.a_m, dtype=float)

    @property
    def alpha(self) -> np.ndarray:
        return np.asarray(self.dh.alpha_rad, dtype=float)

    @property
    def lower(self) -> np.ndarray:
        return np.asarray(self.limits.position_lower_rad, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.asarray(self.limits.position_upper_rad, dtype=float)

    @property
    def velocity(self) -> np.ndarray:
        return np.asarray(self.limits.velocity_rad_s, dtype=float)


def load_arm_file(path: str | Path | None = None) -> ArmKinematics:
    """Load an arm model file strictly (default that of ``DEFAULT_ARM``, models/arms/ur5.yaml)."""
    p = Path(path) if path is not None else DEFAULT_ARM_FILE
    data = load_yaml(p)  # its errors name the file already
    try:
        return from_dict(ArmKinematics, data)
    except ConfigError as e:
        raise ConfigError(f"{p.name}: {e}") from None


_ARMS: dict[str, ArmKinematics] = {}


def load_arm(name: str = DEFAULT_ARM) -> ArmKinematics:
    """The arm ``name`` (one of ``ARM_NAMES``) from models/arms/<name>.yaml (cached)."""
    if name not in ARM_NAMES:
        raise ConfigError(f"arm must be one of {', '.join(ARM_NAMES)}, got {name!r}")
    if name not in _ARMS:
        _ARMS[name] = load_arm_file(ARMS_DIR / f"{name}.yaml")
    return _ARMS[name]


def default_arm() -> ArmKinematics:
    """The default arm, ``DEFAULT_ARM`` (cached)."""
    return load_arm(DEFAULT_ARM)


# --- forward kinematics -----------------------------------------------------------------
def dh_transform(theta, d, a, alpha) -> np.ndarray:
    """Standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha); theta may be an array."""
    theta = np.asarray(theta, dtype=float)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def fk(q, kin: ArmKinematics | None = None) -> np.ndarray:
    """Pose of the flange F in the base B: ``q`` of shape (..., 6) -> (..., 4, 4)."""
    kin = kin or default_arm()
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != 6:
        raise KinematicsError(f"q must have 6 joint values in its last axis, got {q.shape}")
    d, a, al = kin.d, kin.a, kin.alpha
    T = dh_transform(q[..., 0], d[0], a[0], al[0])
    for i in range(1, 6):
        T = T @ dh_transform(q[..., i], d[i], a[i], al[i])
    return T


def fk_frames(q, kin: ArmKinematics | None = None) -> np.ndarray:
    """Poses of DH frames 0..6 in B for one configuration ``q`` (6,) -> (7, 4, 4)."""
    kin = kin or default_arm()
    out = [np.eye(4)]
    for i in range(6):
        out.append(out[-1] @ dh_transform(q[i], kin.d[i], kin.a[i], kin.alpha[i]))
    return np.array(out)


# --- inverse kinematics -----------------------------------------------------------------
def _ik_branch(T: np.ndarray, T60: np.ndarray, kin: ArmKinematics, branch: int, q6_singular):
    """Solution of one branch for poses T (N, 4, 4): ``(q (N, 6), valid (N,))``."""
    sign1 = -1.0 if branch & 4 else 1.0
    sign5 = -1.0 if branch & 2 else 1.0
    sign3 = -1.0 if branch & 1 else 1.0
    d1, _, _, d4, d5, d6 = kin.d
    a2, a3 = kin.a[1], kin.a[2]
    # q1: the wrist centre P05 = P06 - d6 z6 must lie on a tangent of the circle of radius d4.
    p06 = T[:, :3, 3]
    p05 = p06 - d6 * T[:, :3, 2]
    r = np.hypot(p05[:, 0], p05[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        c1arg = d4 / r
    ok = np.abs(c1arg) <= 1 + _ACOS_TOL
    q1 = np.arctan2(p05[:, 1], p05[:, 0]) + sign1 * np.arccos(np.clip(c1arg, -1, 1)) + np.pi / 2
    s1, c1 = np.sin(q1), np.cos(q1)
    # q5 from the flange position along the q1-dependent normal.
    c5 = (p06[:, 0] * s1 - p06[:, 1] * c1 - d4) / d6
    ok &= np.abs(c5) <= 1 + _ACOS_TOL
    q5 = sign5 * np.arccos(np.clip(c5, -1, 1))
    s5 = np.sin(q5)
    sing = np.abs(s5) < 1e-12
    s5safe = np.where(sing, 1.0, s5)
    X60, Y60 = T60[:, :3, 0], T60[:, :3, 1]
    q6 = np.arctan2(
        (-X60[:, 1] * s1 + Y60[:, 1] * c1) / s5safe, (X60[:, 0] * s1 - Y60[:, 0] * c1) / s5safe
    )
    q6 = np.where(sing, q6_singular, q6)
    # T14 = T01^-1 T06 (T45 T56)^-1: a planar 3R problem for q2, q3, q4.
    T01 = dh_transform(q1, d1, 0.0, np.pi / 2)
    T46 = dh_transform(q5, d5, 0.0, -np.pi / 2) @ dh_transform(q6, d6, 0.0, 0.0)
    T14 = _inv(T01) @ T @ _inv(T46)
    P13 = T14[:, :3, 3] - d4 * T14[:, :3, 1]
    L2 = np.einsum("ij,ij->i", P13, P13)
    c3 = (L2 - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    ok &= np.abs(c3) <= 1 + _ACOS_TOL
    q3 = sign3 * np.arccos(np.clip(c3, -1, 1))
    with np.errstate(invalid="ignore", divide="ignore"):
        q2 = -np.arctan2(P13[:, 1], -P13[:, 0]) + np.arcsin(
            np.clip(a3 * np.sin(q3) / np.sqrt(L2), -1, 1)
        )
    T13 = dh_transform(q2, 0.0, a2, 0.0) @ dh_transform(q3, 0.0, a3, 0.0)
    T34 = _inv(T13) @ T14
    q4 = np.arctan2(T34[:, 1, 0], T34[:, 0, 0])
    q = np.stack([q1, q2, q3, q4, q5, q6], axis=1)
    q = np.pi - (np.pi - q) % (2 * np.pi)  # wrap to (-pi, pi]
    q[~ok] = np.nan
    return q, ok


def _as_pose_stack(X_BF) -> tuple[np.ndarray, bool]:
    T = np.asarray(X_BF, dtype=float)
    if T.shape[-2:] != (4, 4):
        raise KinematicsError(f"poses must have shape (..., 4, 4), got {T.shape}")
    single = T.ndim == 2
    return (T[None] if single else T.reshape(-1, 4, 4)), single


def ik(X_BF, kin: ArmKinematics | None = None, q6_singular: float = 0.0):
    """All closed-form inverse-kinematics solutions of flange poses.

    Args:
        X_BF: flange poses in the base, shape (4, 4) or (N, 4, 4).
        kin: the arm (default the UR5).
        q6_singular: value of q6 used where the wrist is singular (sin q5 = 0), where only
            q4 + q6 is determined.

    Returns:
        ``(Q, valid)``: joint solutions of shape (8, 6) or (N, 8, 6), every angle in
        (-pi, pi], indexed by branch (``BRANCH_NAMES``), and a boolean (8,) / (N, 8) mask of
        the branches that exist (a pose out of reach has none). Invalid entries are NaN.
    """
    kin = kin or default_arm()
    T, single = _as_pose_stack(X_BF)
    T60 = _inv(T)
    sols = [_ik_branch(T, T60, kin, b, q6_singular) for b in range(8)]
    Q = np.stack([s[0] for s in sols], axis=1)
    valid = np.stack([s[1] for s in sols], axis=1)
    if single:
        return Q[0], valid[0]
    return Q, valid


def ik_branch(X_BF, branch: int, kin: ArmKinematics | None = None, q6_singular: float = 0.0):
    """The solution of one branch: ``(q (..., 6), valid (...))``, NaN where it does not exist."""
    if not (isinstance(branch, (int, np.integer)) and 0 <= branch < 8):
        raise KinematicsError(f"branch must be an integer in [0, 7], got {branch!r}")
    kin = kin or default_arm()
    T, single = _as_pose_stack(X_BF)
    q, ok = _ik_branch(T, _inv(T), kin, int(branch), q6_singular)
    if single:
        return q[0], ok[0]
    return q, ok


def pose_error(X_a: np.ndarray, X_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) and rotation error (rad) between poses (..., 4, 4)."""
    dp = np.linalg.norm(X_a[..., :3, 3] - X_b[..., :3, 3], axis=-1)
    Rrel = np.swapaxes(X_a[..., :3, :3], -1, -2) @ X_b[..., :3, :3]
    # Small-angle-safe: ||R - I||_F / sqrt(2) equals 2 sin(angle/2) ~ angle.
    dr = np.linalg.norm(Rrel - np.eye(3), axis=(-2, -1)) / np.sqrt(2)
    return dp, dr


# --- joint paths --------------------------------------------------------------------------
#: Default IK branch in the default cell: shoulder+/wrist+/elbow+ = elbow up (elbow above the
#: shoulder-wrist line, upper arm leaning back over the base), wrist above the flange, every
#: link well above the table. Works for every point of ParameterGrid.paper() (tests).
DEFAULT_BRANCH = 0


@dataclass(frozen=True)
class JointPath:
    """A joint-space path: unpacks as ``times, q = joint_path(...)``.

    Attributes:
        times: (N,) seconds.
        q: (N, 6) joint angles (radians), continuous (unwrapped) along the path.
        branch: the IK branch followed (``kinematics.BRANCH_NAMES``).
        X_BT: (N, 4, 4) TCP poses in the base the joints reproduce.
        qd_max: (6,) largest finite-difference joint speed per joint (rad/s).
    """

    times: np.ndarray
    q: np.ndarray
    branch: int
    X_BT: np.ndarray
    qd_max: np.ndarray

    def __iter__(self):
        yield self.times
        yield self.q

    @property
    def qd(self) -> np.ndarray:
        """(N, 6) joint velocities (rad/s), second-order finite differences of ``q``."""
        if len(self.times) < 2:
            return np.zeros_like(self.q)
        return np.gradient(self.q, self.times, axis=0)


def follow_branch(
    times: np.ndarray,
    X_BF: np.ndarray,
    kin=None,
    q_seed=None,
    branch: int | None = None,
    label=None,
):
    """Joint path of flange poses on one continuous IK branch, with limits checked.

    Args:
        times: (N,) increasing times, seconds.
        X_BF: (N, 4, 4) flange poses in the base.
        kin: the arm (default the UR5, models/arms/ur5.yaml).
        q_seed: optional (6,) configuration; the branch whose first solution is nearest to
            it is followed and the path is shifted by whole turns to start nearest to it.
        branch: branch to follow when no seed is given (default ``DEFAULT_BRANCH``).
        label: optional ``label(t) -> str`` naming the part of the path at time t in error
            messages (the trajectory passes the movement's name).

    Returns:
        ``(q (N, 6), branch, qd_max (6,))``.

    Raises:
        UnreachableError: a pose has no solution on the branch, or a joint position or
            velocity limit is broken (one line, with the time and joint).
    """
    kin = kin or default_arm()
    times = np.asarray(times, dtype=float)
    if q_seed is not None:
        seed = np.asarray(q_seed, dtype=float)
        if seed.shape != (6,) or not np.all(np.isfinite(seed)):
            raise KinematicsError(f"q_seed must be 6 finite joint angles, got {q_seed!r}")
        Q0, ok0 = ik(X_BF[0], kin)
        if not ok0.any():
            raise UnreachableError(
                f"start pose at t={times[0]:.3f} s{_label(label, times[0])} is out of reach"
            )
        dist = np.abs(_wrap(Q0 - seed)).max(axis=1)
        dist[~ok0] = np.inf
        branch = int(np.argmin(dist))
    elif branch is None:
        branch = DEFAULT_BRANCH
    q, ok = ik_branch(X_BF, branch, kin)
    if not ok.all():
        i = int(np.argmin(ok))
        _, any_ok = ik(X_BF[i], kin)
        t = times[i]
        if any_ok.any():
            others = ", ".join(BRANCH_NAMES[b] for b in np.flatnonzero(any_ok))
            raise UnreachableError(
                f"pose at t={t:.3f} s{_label(label, t)} has no IK solution on branch "
                f"{BRANCH_NAMES[branch]} (reachable on: {others})"
            )
        raise UnreachableError(
            f"pose at t={t:.3f} s{_label(label, t)} is out of reach of the {kin.model} "
            f"(flange at {np.round(X_BF[i, :3, 3], 4).tolist()} m in the base)"
        )
    q = np.unwrap(q, axis=0)
    if q_seed is not None:
        q = q - 2 * np.pi * np.round((q[0] - seed) / (2 * np.pi))
    lo, hi = kin.lower, kin.upper
    bad = (q < lo - 1e-12) | (q > hi + 1e-12)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise UnreachableError(
            f"joint {j + 1} at {q[i, j]:.4f} rad leaves its limits [{lo[j]:.4f}, {hi[j]:.4f}] "
            f"at t={times[i]:.3f} s{_label(label, times[i])}"
        )
    if len(times) > 1:
        dt = np.diff(times)
        qd = np.abs(np.diff(q, axis=0)) / dt[:, None]
        qd_max = qd.max(axis=0)
        vel = kin.velocity
        over = qd > vel
        if over.any():
            i, j = np.argwhere(over)[0]
            raise UnreachableError(
                f"joint {j + 1} speed {qd[i, j]:.3f} rad/s exceeds its limit {vel[j]:.3f} rad/s "
                f"at t={times[i]:.3f} s{_label(label, times[i])} (near a singularity?)"
            )
    else:
        qd_max = np.zeros(6)
    return q, branch, qd_max


def _wrap(a):
    return np.pi - (np.pi - np.asarray(a)) % (2 * np.pi)


def _label(label, t: float) -> str:
    return label(t) if label is not None else ""


# --- UR pose vectors ----------------------------------------------------------------------
def rotvec_to_matrix(rv) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) (axis * angle, rad)."""
    rv = np.asarray(rv, dtype=float)
    th = np.linalg.norm(rv, axis=-1)[..., None, None]
    K = np.zeros(rv.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -rv[..., 2], rv[..., 1], -rv[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    with np.errstate(invalid="ignore", divide="ignore"):
        # sin(t)/t and (1 - cos t)/t^2, with their series near 0.
        a = np.where(th < 1e-8, 1.0 - th**2 / 6.0, np.sin(th) / th)
        b = np.where(th < 1e-8, 0.5 - th**2 / 24.0, (1.0 - np.cos(th)) / th**2)
    return np.eye(3) + a * K + b * (K @ K)


def matrix_to_rotvec(R) -> np.ndarray:
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3), angle in [0, pi]."""
    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    out = np.zeros((len(flat), 3))
    for k, M in enumerate(flat):
        w = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
        # atan2 keeps the angle accurate near 0 and near a half turn (acos does not).
        th = np.arctan2(0.5 * np.linalg.norm(w), (np.trace(M) - 1.0) / 2.0)
        if th < 1e-6:
            out[k] = 0.5 * w  # R ~ I + [w]x
        elif np.pi - th < 1e-4:
            # Near a half turn: the axis is the dominant column of (R + I) / 2 = n n^T.
            S = (M + np.eye(3)) / 2.0
            i = int(np.argmax(np.diag(S)))
            n = S[:, i] / np.sqrt(S[i, i])
            if np.dot(n, w) < 0:
                n = -n
            out[k] = n * th
        else:
            out[k] = w * th / (2.0 * np.sin(th))
    return out.reshape(R.shape[:-2] + (3,))


def pose_vector(X) -> np.ndarray:
    """UR pose vectors ``[x, y, z, rx, ry, rz]`` (m, rotation vector in rad) of poses (..., 4, 4)."""
    X = np.asarray(X, dtype=float)
    return np.concatenate([X[..., :3, 3], matrix_to_rotvec(X[..., :3, :3])], axis=-1)


def pose_from_vector(p) -> np.ndarray:
    """4x4 poses (..., 4, 4) of UR pose vectors ``[x, y, z, rx, ry, rz]`` (..., 6)."""
    p = np.asarray(p, dtype=float)
    if p.shape[-1] != 6:
        raise KinematicsError(f"a UR pose has 6 values [x, y, z, rx, ry, rz], got {p.shape[-1]}")
    X = np.zeros(p.shape[:-1] + (4, 4))
    X[..., :3, :3] = rotvec_to_matrix(p[..., 3:])
    X[..., :3, 3] = p[..., :3]
    X[..., 3, 3] = 1.0
    return X
