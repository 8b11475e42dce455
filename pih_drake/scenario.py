"""The cell scenario: a YAML file loaded into a typed, frozen dataclass tree.

The scenario is data (as in Drake's ``examples/hardware_sim``): model files, the poses that
place them, part geometry, contact and spring parameters, the time step. ``cell.py`` builds
the Drake diagram from it; ``trajectory.py`` reads only the geometry and poses, so this
module must stay free of pydrake.

Frames (../shared/DESIGN.md):
    W  world, z up.
    B  UR5 base = DH frame 0 of the published UR5 DH table (z up along joint 1).
    F  UR5 flange = DH frame 6 (z out of the flange).
    T  tool centre point of the gripper (between the finger pads), fixed in F.
    P  pipe end face: origin at the centre of the end face, +z_P along the pipe axis out of
       the end face (the insertion direction). Fixed in T for the nominal grasp.
    H  hole: origin at the centre of the bore's entry face, +z_H along the bore axis out of
       the fitting towards the arriving pipe, +x_H world up. Fitting at its lower stop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pih_drake.config import ConfigError, from_dict, load_yaml

#: Root of the repository's models (``package://pih_drake/...`` resolves here).
MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
DEFAULT_SCENARIO = MODELS_DIR / "default_scenario.yaml"


def rpy_matrix(rpy_rad: np.ndarray) -> np.ndarray:
    """Rotation matrix of roll-pitch-yaw angles, R = Rz(yaw) Ry(pitch) Rx(roll) (Drake's)."""
    r, p, y = rpy_rad
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class Pose:
    """A rigid transform: translation in metres, orientation as roll-pitch-yaw in degrees."""

    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous matrix of this pose."""
        X = np.eye(4)
        X[:3, :3] = rpy_matrix(np.radians(self.rpy_deg))
        X[:3, 3] = self.translation
        return X


def _positive(where: str, value: float) -> None:
    if not value > 0:
        raise ConfigError(f"{where} must be > 0, got {value!r}")


@dataclass(frozen=True)
class PipeConfig:
    """The peg: a metal pipe, compliant-hydroelastic in contact."""

    radius_m: float = 0.006
    length_m: float = 0.120

    def __post_init__(self) -> None:
        _positive("pipe.radius_m", self.radius_m)
        _positive("pipe.length_m", self.length_m)


@dataclass(frozen=True)
class FittingConfig:
    """The brass fitting with its horizontal bore (entry face at H)."""

    bore_radius_m: float = 0.0064
    bore_depth_m: float = 0.020
    chamfer_m: float = 0.0

    def __post_init__(self) -> None:
        _positive("fitting.bore_radius_m", self.bore_radius_m)
        _positive("fitting.bore_depth_m", self.bore_depth_m)
        if self.chamfer_m < 0:
            raise ConfigError(f"fitting.chamfer_m must be >= 0, got {self.chamfer_m!r}")


@dataclass(frozen=True)
class CellPoses:
    """Where things are. All poses are those of the frames listed in the module docstring."""

    X_WB: Pose = Pose()  # UR5 base in world
    X_WH: Pose = Pose((0.55, 0.0, 0.20), (0.0, -90.0, 0.0))  # hole at rest in world
    X_FT: Pose = Pose((0.0, 0.0, 0.15))  # TCP in flange
    X_TP: Pose = Pose((0.0, 0.0, 0.07))  # pipe end face in TCP (nominal grasp)


@dataclass(frozen=True)
class Scenario:
    """A whole cell. Fields are extended by the cell builder; keep these names stable."""

    pipe: PipeConfig = field(default_factory=PipeConfig)
    fitting: FittingConfig = field(default_factory=FittingConfig)
    poses: CellPoses = field(default_factory=CellPoses)

    def __post_init__(self) -> None:
        if self.fitting.bore_radius_m <= self.pipe.radius_m:
            clearance = self.fitting.bore_radius_m - self.pipe.radius_m
            raise ConfigError(
                f"fitting.bore_radius_m must exceed pipe.radius_m (clearance {clearance:+.4g} m)"
            )

    @property
    def clearance_m(self) -> float:
        """Radial clearance between bore and pipe."""
        return self.fitting.bore_radius_m - self.pipe.radius_m

    # Convenience matrices for the planner and the robot mapping.
    @property
    def X_BH(self) -> np.ndarray:
        """Hole frame H in the UR5 base frame B (fitting at rest), 4x4."""
        return np.linalg.inv(self.poses.X_WB.matrix()) @ self.poses.X_WH.matrix()

    @property
    def X_FT(self) -> np.ndarray:
        return self.poses.X_FT.matrix()

    @property
    def X_TP(self) -> np.ndarray:
        return self.poses.X_TP.matrix()


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load a scenario YAML file (default: the default cell) strictly.

    Raises:
        ConfigError: one line naming the file and the offending field.
    """
    p = Path(path) if path is not None else DEFAULT_SCENARIO
    data = load_yaml(p)
    try:
        return from_dict(Scenario, data)
    except ConfigError as e:
        raise ConfigError(f"{p.name}: {e}") from None
