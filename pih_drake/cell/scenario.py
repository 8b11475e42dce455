"""The cell scenario: a YAML file loaded into a typed, frozen dataclass tree.

The scenario is data (as in Drake's ``examples/hardware_sim``): model files, the poses that
place them, part geometry, contact and spring parameters, the time step. ``cell.py`` builds
the Drake diagram from it; ``trajectory.py`` reads only the geometry and poses, so this
module must stay free of pydrake.

Frames:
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

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Literal

import numpy as np

from pih_drake.config import (
    ConfigError,
    between,
    from_dict,
    load_yaml,
    merge,
    nonnegative,
    positive,
    short_repr,
    to_dict,
)
from pih_drake.resources import MODELS_DIR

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


#: Physical ranges of a cell's numbers: finite, and generous for any real peg-in-hole cell
#: (a part smaller than 0.1 m across, a pose within 10 m of the world origin), so that a
#: typing slip (1e300, 1e-300, degrees for metres) is one line, not a NaN in a simulation.
Metres = Annotated[float, between(-10, 10)]
Degrees = Annotated[float, between(-360, 360)]


def _size(hi: float, lo_open: bool = True):
    """A size or material constant in (0, hi] (``lo_open=False``: [0, hi])."""
    return Annotated[float, between(0, hi, lo_open=lo_open)]


@dataclass(frozen=True)
class Pose:
    """A rigid transform: translation in metres, orientation as roll-pitch-yaw in degrees."""

    translation: tuple[Metres, Metres, Metres] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[Degrees, Degrees, Degrees] = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous matrix of this pose."""
        X = np.eye(4)
        X[:3, :3] = rpy_matrix(np.radians(self.rpy_deg))
        X[:3, 3] = self.translation
        return X


Positive = Annotated[float, positive()]
NonNegative = Annotated[float, nonnegative()]


@dataclass(frozen=True)
class PipeConfig:
    """The peg: a metal pipe, compliant-hydroelastic in contact.

    The pipe body frame is P (end-face centre, +z out of the end face); its inertia is that of
    a solid cylinder of the pipe's outer size with mass ``mass_kg`` (a steel tube, 1 mm wall).
    """

    radius_m: _size(0.1)
    length_m: _size(2.0)
    mass_kg: _size(50.0)


@dataclass(frozen=True)
class FittingConfig:
    """The brass fitting with its horizontal bore (entry face at H).

    Attributes:
        bore_sides: bore polygon side count; vertices sit at bore_radius_m / cos(pi / n) so
            that the flats (the narrowest bore section) are exactly at bore_radius_m.
        outer_across_flats_m: outer hexagon across flats.
        floor_m: material behind the bottom of the (blind) bore.
        mass_kg: moving mass on the slide (fitting and carriage).
    """

    bore_radius_m: _size(0.1)
    bore_depth_m: _size(0.5)
    chamfer_m: _size(0.05, lo_open=False)
    bore_sides: Annotated[int, between(8, 512)]
    outer_across_flats_m: _size(0.5)
    floor_m: _size(0.5)
    mass_kg: _size(50.0)

    def __post_init__(self) -> None:
        outer = self.bore_radius_m + self.chamfer_m
        if not self.outer_across_flats_m / 2 > outer + 0.002:
            raise ConfigError(
                f"fitting.outer_across_flats_m must exceed 2 * (bore_radius_m + chamfer_m) + 4 mm, "
                f"got {self.outer_across_flats_m!r}"
            )
        if not self.chamfer_m < self.bore_depth_m:
            raise ConfigError(f"fitting.chamfer_m must be < bore_depth_m, got {self.chamfer_m!r}")


@dataclass(frozen=True)
class FeederConfig:
    """The feeder slide: the fitting moves up (+x_H = world up) from its lower stop (q = 0).

    Spring force on the fitting: -(spring_preload_N + spring_stiffness_N_m * q), plus gravity;
    viscous damping damping_N_s_m; travel limits [0, travel_m].
    """

    spring_stiffness_N_m: _size(1e7)
    spring_preload_N: _size(1e4, lo_open=False)
    damping_N_s_m: _size(1e5, lo_open=False)
    travel_m: _size(0.5)


#: Robotiq 2F-85 grip force range, N. Robotiq's 2F-85/2F-140 instruction manual,
#: specifications: "Grip force 20 to 235 N" (2F-85).
GRIP_FORCE_RANGE_N = (20.0, 235.0)


@dataclass(frozen=True)
class GraspConfig:
    """A compliant grasp: the pipe held by friction and pad compliance, not welded.

    Two grasp degrees of freedom are driven by SAP-implicit PD actuators (stiffness and
    critical damping), each clamped at its slip limit (Coulomb friction of the two pads):

    * ``pipe_grasp_axial``: a slide along the pipe axis z_P, stiffness ``axial_stiffness_N_m``,
      slip force ``2 mu F`` (two pads, each pressing with the grip force F).
    * ``pipe_grasp_pivot``: a rotation about the pad normal through the TCP, stiffness
      ``pivot_stiffness_N_m_rad``, slip torque ``mu F L / 2`` (a line contact of length L on
      each pad, uniform pressure: mu F L / 4 per pad).

    Every default is a guess (no datasheet states a pad stiffness or friction);
    docs/cell.md gives the bench procedure that measures them on a real 2F-85.

    Attributes:
        grip_force_N: the gripper's force setting (2F-85 range 20-235 N).
        pad_mu: pad-pipe friction coefficient.
        pad_contact_length_m: length of the pad's line contact along the pipe.
        axial_stiffness_N_m, pivot_stiffness_N_m_rad: grasp stiffness before slip.
        damping_ratio: of each grasp degree of freedom with the pipe's inertia.
    """

    grip_force_N: Annotated[float, between(*GRIP_FORCE_RANGE_N)] = 80.0
    pad_mu: Annotated[float, between(0.0, 2.0, lo_open=True)] = 0.5
    pad_contact_length_m: Annotated[float, between(0.0, 0.1, lo_open=True)] = 0.0375
    axial_stiffness_N_m: Annotated[float, between(1.0, 1e8)] = 1.0e5
    pivot_stiffness_N_m_rad: Annotated[float, between(1e-3, 1e5)] = 50.0
    damping_ratio: Annotated[float, between(0.0, 10.0, lo_open=True)] = 1.0

    @property
    def axial_slip_N(self) -> float:
        """Axial force at which the pipe slides in the pads: 2 mu F."""
        return 2.0 * self.pad_mu * self.grip_force_N

    @property
    def pivot_slip_N_m(self) -> float:
        """Torque about the pad normal at which the pipe turns in the pads: mu F L / 2."""
        return self.pad_mu * self.grip_force_N * self.pad_contact_length_m / 2.0


@dataclass(frozen=True)
class GripperConfig:
    """Robotiq 2F-85 finger opening (distance between the pads; stroke 0..0.085 m).

    ``grasp_width_m: null`` means the pipe's diameter. ``grasp`` (None here) welds the pipe
    to the gripper (two locked offset joints); a scenario file says ``grasp: weld``, since
    its nulls keep the default cell's mappings. A mapping (``{}``: the defaults of
    :class:`GraspConfig`, the default cell's) holds it compliantly.
    """

    grasp_width_m: Annotated[float | None, between(0.0, 0.085, null=True)]
    grasp: GraspConfig | None = None


@dataclass(frozen=True)
class PartContact:
    """Contact properties of one part (Drake proximity properties).

    Attributes:
        hydroelastic_modulus_Pa: ``null`` makes the part rigid-hydroelastic.
        margin_m: hydroelastic margin: contact constraints are formed this far before the
            surfaces touch, so a step of fast motion cannot overshoot into a sharp edge
            (docs/simulation.md).
        radius_compensation: how a compliant cylinder's radius is handed to Drake, which
            tessellates it with ``ceil(2 pi r / resolution_hint_m)`` vertices on the radius
            (so its flats lie inside it): ``none`` hands the radius as it is; ``mean_width``
            enlarges it so that the polygon's mean width (perimeter / pi) is the cylinder's
            diameter (:func:`pih_drake.cell.models.compensated_radius`). A geometric
            correction only: at the 1 mm hint it moves the outcomes further from the
            converged mesh's (docs/simulation.md, "At margin 0"). The pipe only.
    """

    hydroelastic_modulus_Pa: Annotated[float | None, between(0, 1e13, lo_open=True, null=True)]
    resolution_hint_m: Annotated[float | None, between(0, 0.1, lo_open=True, null=True)]
    hunt_crossley_dissipation_s_m: _size(1e3, lo_open=False)
    margin_m: _size(0.01, lo_open=False)
    mu_static: _size(10.0, lo_open=False)
    mu_dynamic: _size(10.0, lo_open=False)
    radius_compensation: Literal["none", "mean_width"]

    def __post_init__(self) -> None:
        if self.radius_compensation not in ("none", "mean_width"):
            raise ValueError(
                "radius_compensation must be one of 'none', 'mean_width', got "
                f"{self.radius_compensation!r}"
            )
        if self.radius_compensation != "none" and (
            self.hydroelastic_modulus_Pa is None
            or self.resolution_hint_m is None
            or self.margin_m > 0
        ):
            # Drake meshes a margin's inflated cylinder: its side count would not be ours
            raise ValueError(
                "radius_compensation must be 'none' unless the part is compliant with a "
                f"resolution_hint_m and margin_m 0, got {self.radius_compensation!r}"
            )
        if self.mu_dynamic > self.mu_static:
            # Plain ValueError: the loader prefixes the dotted path of the enclosing section.
            raise ValueError(f"mu_dynamic must be <= mu_static, got {self.mu_dynamic!r}")


@dataclass(frozen=True)
class ContactConfig:
    """Contact model: only the pipe-fitting (and finger-fitting) pairs are enabled.

    ``point_stiffness_N_m``: point contact (fingers and gripper against the fitting, fallback).
    """

    model: Literal["hydroelastic_with_fallback", "hydroelastic", "point"]
    discrete_approximation: Literal["sap", "lagged", "similar"]
    pipe: PartContact
    fitting: PartContact
    point_stiffness_N_m: _size(1e9)

    def __post_init__(self) -> None:
        if self.fitting.radius_compensation != "none":  # the bore is a mesh of its own
            raise ValueError(
                "fitting.radius_compensation must be 'none' (the bore mesh sets its own "
                f"polygon: fitting.bore_sides), got {self.fitting.radius_compensation!r}"
            )


@dataclass(frozen=True)
class SimConfig:
    """Discrete plant settings.

    ``gravity_compensation``: ideal gravity compensation of the arm, gripper and pipe (as the
    UR controller does): gravity is disabled on those model instances; it stays on for the
    fitting.
    """

    time_step_s: Annotated[float, between(1e-6, 0.01)]  # a step below 1 us never ends
    gravity_compensation: bool


@dataclass(frozen=True)
class ModelFiles:
    """Model files. Relative paths are relative to the models directory.

    ``home_q_deg``: initial guess (deg) for the nominal arm configuration (elbow up, wrist
    away).
    """

    directives: str
    home_q_deg: tuple[Degrees, Degrees, Degrees, Degrees, Degrees, Degrees]

    def path(self, name: str) -> Path:
        p = Path(name)
        return p if p.is_absolute() else MODELS_DIR / p

    def __post_init__(self) -> None:
        p = self.path(self.directives)
        if not p.is_file():
            raise ConfigError(f"models.directives: model file not found: {p}")


@dataclass(frozen=True)
class CellPoses:
    """Where things are. All poses are those of the frames listed in the module docstring.

    Attributes:
        X_WB: UR5 base in world.
        X_WH: hole at rest in world.
        X_FT: TCP in flange.
        X_TP: pipe end face in TCP (nominal grasp).
        table_top_z_m: height of the table top in W (the feeder stands on it).
        table_xy_m: centre of the table top in W (the table is visual only).
    """

    X_WB: Pose
    X_WH: Pose
    X_FT: Pose
    X_TP: Pose
    table_top_z_m: Metres
    table_xy_m: tuple[Metres, Metres]


@dataclass(frozen=True)
class Scenario:
    """A whole cell. Keep these names stable (planner, runner and studies read them).

    Sections: ``arm`` (which UR arm), ``pipe``, ``fitting`` (part geometry and masses), ``poses`` (frame placement),
    ``feeder`` (the fitting's spring-loaded slide), ``gripper`` (grasp width), ``contact``
    (hydroelastic model and per-part properties), ``sim`` (time step, gravity compensation),
    ``models`` (directives file, nominal IK guess). Every value is in
    models/default_scenario.yaml (the one source; a scenario file states what differs) and
    docs/cell.md explains every number.
    """

    #: The arm that runs the insertion, real and simulated: ``models/arms/<arm>.yaml``
    #: (kinematics, limits, controller rate) and its URDF (``pih_drake.cell.kinematics.ARM_NAMES``).
    arm: Literal["ur5", "ur5e", "ur10e", "ur3e"]
    pipe: PipeConfig
    fitting: FittingConfig
    poses: CellPoses
    feeder: FeederConfig
    gripper: GripperConfig
    contact: ContactConfig
    sim: SimConfig
    models: ModelFiles

    def __post_init__(self) -> None:
        if self.fitting.bore_radius_m <= self.pipe.radius_m:
            clearance = self.fitting.bore_radius_m - self.pipe.radius_m
            raise ConfigError(
                f"fitting.bore_radius_m must exceed pipe.radius_m (clearance {clearance:+.4g} m)"
            )

    @property
    def grasp_width_m(self) -> float:
        """Finger opening: the scenario's, or the pipe's diameter."""
        w = self.gripper.grasp_width_m
        return 2.0 * self.pipe.radius_m if w is None else w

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


def scenario_from_data(data: dict | None, where: str = "") -> Scenario:
    """The default cell with ``data`` (a scenario file's mapping) laid over it, strictly.

    Raises:
        ConfigError: one line naming the offending field.
    """
    return _over_default_cell(data, where)


def _over_default_cell(data: dict | None, where: str = "") -> Scenario:
    """A scenario file's data laid over the default cell, its grasp word read, validated."""
    _refuse_null_grasp(data)
    return from_dict(Scenario, _weld_word(merge(load_yaml(DEFAULT_SCENARIO), data)), where)


#: ``gripper.grasp``'s word for the weld: a null keeps the default cell's mapping (the
#: compliant grasp), as a null does for every mapping of a scenario file.
WELD = "weld"


def _refuse_null_grasp(data) -> None:
    """Refuse a file's explicit ``gripper.grasp: null``: it meant the weld before the default
    cell held the pipe compliantly (calibrate wrote it so), and would now keep the compliant
    default. The file must say which."""
    gripper = data.get("gripper") if isinstance(data, dict) else None
    if isinstance(gripper, dict) and "grasp" in gripper and gripper["grasp"] is None:
        raise ConfigError(
            f"gripper.grasp: null is ambiguous: say {WELD} (the pipe welded to the gripper, what"
            " null meant before the default cell held it compliantly) or {} (the compliant"
            " grasp's defaults)"
        )


def _weld_word(data: dict) -> dict:
    """Merged scenario data with ``gripper.grasp: weld`` as the dataclass's None."""
    gripper = data.get("gripper") if isinstance(data, dict) else None
    grasp = gripper.get("grasp") if isinstance(gripper, dict) else None
    if isinstance(grasp, str):
        if grasp != WELD:
            raise ConfigError(
                f"gripper.grasp must be a mapping (the compliant grasp; {{}}: its defaults) or"
                f" {WELD} (the pipe welded to the gripper), got {short_repr(grasp)}"
            )
        return {**data, "gripper": {**gripper, "grasp": None}}
    return data


def scenario_data(scenario: Scenario) -> dict:
    """``scenario`` as the mapping of a scenario file that loads back to it (the weld as
    ``grasp: weld``)."""
    data = to_dict(scenario)
    if scenario.gripper.grasp is None:
        data["gripper"]["grasp"] = WELD
    return data


def welded(scenario: Scenario) -> Scenario:
    """``scenario`` with the pipe welded to the gripper (``gripper.grasp: weld``)."""
    return replace(scenario, gripper=replace(scenario.gripper, grasp=None))


def study_scenario(path: str | Path | None, grasp: str = "scenario") -> Scenario:
    """The cell a study simulates: the scenario file over the default cell, welded when the
    study's ``simulator.grasp`` is ``weld`` (``scenario``: the file's own grasp)."""
    sc = load_scenario(path)
    return welded(sc) if grasp == "weld" else sc


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load a scenario YAML file (default: the default cell) strictly.

    A file's hole pose must be one the arm can insert into (``hole_pose.scenario_hole_problem``:
    the bore axis towards the robot, above the table and the base plane, within reach with a
    joint margin), the same check as ``calibrate`` and ``export``.

    Raises:
        ConfigError: one line naming the file and the offending field.
    """
    p = Path(path if path is not None else DEFAULT_SCENARIO)
    data = load_yaml(p) if path is not None else None
    try:
        sc = _over_default_cell(data)
    except ConfigError as e:
        raise ConfigError(f"{p.name}: {e}") from None
    if path is not None:
        from pih_drake.cell.hole_pose import scenario_hole_problem

        why = scenario_hole_problem(sc)
        if why:
            raise ConfigError(f"{Path(path).name}: {why}")
    return sc
