"""How the pipe hangs in the gripper: the grasp joints, their limits and their per-episode setters.

:func:`add_grasp_joints` hangs the pipe under the nominal grasp frame (``X_TP`` in ``tcp``) on
two prismatic joints ``pipe_grasp_x`` / ``pipe_grasp_y`` along the pipe's own x/y axes, which
the episode runner locks at the grasp perturbation (:func:`set_grasp_offset`). With a
compliant grasp (``gripper.grasp``) or ``grasp_dofs``, below them an axial slide and a pivot
about the pad normal (:func:`set_grasp_pose`, :func:`set_grasp_compliance`). The fingers stay
locked at the grasp width (:func:`set_grasp_width`).

The setters take a built cell (``pih_drake.cell.diagram.Cell``); this module does not import
the diagram, which imports it.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    Frame,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
)
from pydrake.systems.framework import Context

from pih_drake.cell.scenario import Scenario

FINGER_JOINTS = ("left_finger_joint", "right_finger_joint")
GRASP_JOINTS = ("pipe_grasp_x", "pipe_grasp_y")
#: Range of the grasp-offset joints (the paper's perturbation stays below 0.49 mm).
GRASP_OFFSET_LIMIT_M = 0.005
#: The compliant grasp's joints: a slide along the pipe axis, a pivot about the pad normal.
GRASP_DOF_JOINTS = ("pipe_grasp_axial", "pipe_grasp_pivot")
#: Travel of the axial joint out of the pads and of the pivot: beyond any slip an episode
#: survives. Into the gripper the pipe slides until its back end meets the palm.
GRASP_AXIAL_LIMIT_M = 0.02
GRASP_PIVOT_LIMIT_RAD = 0.35
#: The 2F-85's palm (the housing's collision box top, models/robotiq_2f85.sdf) from the flange.
PALM_FROM_FLANGE_M = 0.095


def palm_gap_m(s: Scenario) -> float:
    """How far the pipe can slide into the gripper before its back end meets the palm, m.

    Along the flange's z axis: the TCP (``X_FT``) less the palm, less the pipe's length behind
    the TCP (its length less ``X_TP``'s reach past the TCP). At least 0.1 mm.
    """
    behind_tcp = s.pipe.length_m - s.poses.X_TP.translation[2]
    return max(1e-4, s.poses.X_FT.translation[2] - PALM_FROM_FLANGE_M - behind_tcp)


# --- building (called by add_cell before the plant is finalized) -----------------------------


def add_grasp_joints(
    plant: MultibodyPlant, s: Scenario, pipe_inst, grasp: Frame, with_dofs: bool
) -> tuple[list[PrismaticJoint], list]:
    """Hang the pipe under ``grasp`` (the nominal grasp frame); returns (x/y joints, dofs).

    The x and y joints run through massless carriers; ``with_dofs`` adds the axial slide and
    the pivot below them (:func:`add_grasp_dofs`), else ``dofs`` is empty.
    """
    carrier = plant.AddRigidBody("pipe_carrier", pipe_inst, SpatialInertia.Zero())
    pipe_body = plant.GetBodyByName("pipe", pipe_inst)
    lim = GRASP_OFFSET_LIMIT_M
    gx = plant.AddJoint(
        PrismaticJoint("pipe_grasp_x", grasp, carrier.body_frame(), [1.0, 0.0, 0.0], -lim, lim)
    )
    y_child = pipe_body
    if with_dofs:  # the pipe hangs further on: y, then the axial slide and the pivot
        y_child = plant.AddRigidBody("pipe_carrier_y", pipe_inst, SpatialInertia.Zero())
    gy = plant.AddJoint(
        PrismaticJoint(
            "pipe_grasp_y", carrier.body_frame(), y_child.body_frame(), [0.0, 1.0, 0.0], -lim, lim
        )
    )
    dofs = add_grasp_dofs(plant, s, pipe_inst, y_child, pipe_body) if with_dofs else []
    return [gx, gy], dofs


def add_grasp_dofs(plant: MultibodyPlant, s: Scenario, pipe_inst, parent, pipe_body) -> list:
    """The axial slide (along z_P) and the pivot (about the pad normal, through the TCP).

    The pad normal is the fingers' closing direction x_T; the pivot's axis passes through
    the TCP (the pads' centre). With a compliant grasp each joint gets a PD actuator whose
    effort limit is its slip limit (:func:`set_grasp_compliance` sets gains and limits).
    """
    X_TP = s.X_TP
    R_PT = X_TP[:3, :3].T
    n_P = R_PT @ np.array([1.0, 0.0, 0.0])  # pad normal in P
    c_P = -R_PT @ X_TP[:3, 3]  # the TCP in P
    mid = plant.AddRigidBody("pipe_carrier_axial", pipe_inst, SpatialInertia.Zero())
    axial = plant.AddJoint(
        PrismaticJoint(
            "pipe_grasp_axial",
            parent.body_frame(),
            mid.body_frame(),
            [0.0, 0.0, 1.0],
            -palm_gap_m(s),
            GRASP_AXIAL_LIMIT_M,
        )
    )
    on_mid = plant.AddFrame(
        FixedOffsetFrame("grasp_pivot_parent", mid.body_frame(), RigidTransform(c_P))
    )
    on_pipe = plant.AddFrame(
        FixedOffsetFrame("grasp_pivot_child", pipe_body.body_frame(), RigidTransform(c_P))
    )
    b = GRASP_PIVOT_LIMIT_RAD
    pivot = plant.AddJoint(RevoluteJoint("pipe_grasp_pivot", on_mid, on_pipe, n_P, -b, b, 0.0))
    g = s.gripper.grasp
    if g is not None:
        for j, limit in ((axial, g.axial_slip_N), (pivot, g.pivot_slip_N_m)):
            act = plant.AddJointActuator(f"{j.name()}_pads", j, limit)
            act.set_controller_gains(PdControllerGains(p=1.0, d=0.0))  # set per episode
    return [axial, pivot]


# --- per-episode settings (no rebuild) -------------------------------------------------------


def set_grasp_offset(cell, plant_context: Context, dx_m: float, dy_m: float) -> None:
    """Displace the pipe in the gripper along its own x and y axes and lock it there.

    The offsets are those of the pipe frame P relative to the nominal grasp
    (``X_TP_actual = X_TP @ translation(dx_m, dy_m, 0)``); the joints stay locked (a
    compliant grasp gives only axially and about the pad normal, docs/cell.md).
    """
    for j, v in zip(cell.grasp_joints, (dx_m, dy_m)):
        if not abs(v) <= GRASP_OFFSET_LIMIT_M:
            raise ValueError(
                f"grasp offset {j.name()} must be in [-{GRASP_OFFSET_LIMIT_M}, "
                f"{GRASP_OFFSET_LIMIT_M}] m, got {v!r}"
            )
        j.Unlock(plant_context)
        j.set_translation(plant_context, float(v))
        j.set_translation_rate(plant_context, 0.0)
        j.Lock(plant_context)


def grasp_pd_gains(stiffness: float, damping_ratio: float, inertia: float) -> PdControllerGains:
    """PD gains of one grasp degree of freedom: ``stiffness``, damping ``2 zeta sqrt(k m)``."""
    return PdControllerGains(p=stiffness, d=2.0 * damping_ratio * np.sqrt(stiffness * inertia))


def _grasp_inertias(cell) -> tuple[float, float]:
    """The pipe's mass (axial slide) and its moment of inertia about the pivot axis."""
    pivot = cell.grasp_dofs[1]
    body = pivot.child_body()
    X_PC = pivot.frame_on_child().GetFixedPoseInBodyFrame()
    M = body.default_spatial_inertia().Shift(X_PC.translation())
    n = np.asarray(pivot.revolute_axis())
    return body.default_mass(), float(n @ M.CalcRotationalInertia().CopyToFullMatrix3() @ n)


def stick_point(position: float, set_point: float, reach: float) -> float:
    """Where the pads hold a grasp coordinate once it has moved to ``position``.

    Within ``reach`` (the slip limit over the stiffness: the elastic range) of its set point
    the pads deflect, and the set point stays. Beyond it the pipe has slid: the set point
    follows to ``reach`` from the position, so the pads grip it where it slid to.
    """
    return min(max(set_point, position - reach), position + reach)


class StickPoints:
    """The compliant grasp's PD set points, moved by slip (Coulomb friction in the pads).

    A PD clamped at the slip limit alone would spring a slid pipe back to where it was
    gripped once the load drops. Friction keeps it where it slid. So ``update``, called after
    every plant step, moves each set point the pipe has left behind beyond its elastic range
    (:func:`stick_point`): a spring in series with a Coulomb slider, per grasp joint.
    """

    def __init__(self, cell, plant_context: Context, set_point, reach):
        self.axial, self.pivot = cell.grasp_dofs
        self.port = cell.plant.get_desired_state_input_port(cell.instances["pipe"])
        self.port.FixValue(plant_context, np.array([*set_point, 0.0, 0.0]))
        self.s = [float(v) for v in set_point]
        self.reach = [float(v) for v in reach]
        self.slips = 0  # steps at which a set point moved

    def update(self, plant_context: Context) -> None:
        """Move a set point the pipe has slid away from (after a plant step)."""
        s, r = self.s, self.reach
        a = self.axial.get_translation(plant_context)
        b = self.pivot.get_angle(plant_context)
        if abs(a - s[0]) <= r[0] and abs(b - s[1]) <= r[1]:
            return
        s[0], s[1] = stick_point(a, s[0], r[0]), stick_point(b, s[1], r[1])
        self.port.FixValue(plant_context, np.array([s[0], s[1], 0.0, 0.0]))
        self.slips += 1


def scaled_grasp(g, stiffness_scale: float = 1.0, slip_scale: float = 1.0):
    """``(stiffnesses, slip limits)`` of the axial and pivot joints of grasp config ``g``
    (N/m and N m/rad; N and N m), scaled as an episode draws them."""
    stiff = (g.axial_stiffness_N_m * stiffness_scale, g.pivot_stiffness_N_m_rad * stiffness_scale)
    return stiff, (g.axial_slip_N * slip_scale, g.pivot_slip_N_m * slip_scale)


def grasp_reach(g, stiffness_scale: float = 1.0, slip_scale: float = 1.0):
    """The elastic ranges of grasp config ``g``: (axial m, pivot rad), slip limit over
    stiffness."""
    stiff, limits = scaled_grasp(g, stiffness_scale, slip_scale)
    return tuple(limit / k for limit, k in zip(limits, stiff))


def set_grasp_compliance(
    cell, stiffness_scale: float = 1.0, slip_scale: float = 1.0
) -> tuple[float, float]:
    """Set the compliant grasp's PD gains and slip limits (scaled); returns the slip limits.

    Both are model values of the plant's actuators (Drake 1.51 keeps them there, not in a
    context): the runner sets them before every episode, so each episode states its own.

    Raises:
        ValueError: the cell's grasp is a weld.
    """
    g = cell.scenario.gripper.grasp
    if g is None:
        raise ValueError("gripper.grasp is null (a weld): there is no grasp compliance to set")
    plant = cell.plant
    mass, inertia = _grasp_inertias(cell)
    stiff, limits = scaled_grasp(g, stiffness_scale, slip_scale)
    for j, k, m, limit in zip(cell.grasp_dofs, stiff, (mass, inertia), limits):
        act = plant.GetJointActuatorByName(f"{j.name()}_pads")
        act.set_controller_gains(grasp_pd_gains(k, g.damping_ratio, m))
        act.set_effort_limit(limit)
    return limits


def set_grasp_pose(cell, plant_context: Context, axial_m: float, pivot_rad: float) -> None:
    """Put the pipe at an axial offset and a pivot angle in the pads, at rest.

    A welded grasp locks its joints there; a compliant grasp makes it the PD set point (the
    pipe rests there and gives under load).

    Raises:
        ValueError: the cell has no grasp joints (built without ``grasp_dofs``).
    """
    if not cell.grasp_dofs:
        if axial_m == 0.0 and pivot_rad == 0.0:
            return
        raise ValueError("the cell has no grasp axial/pivot joints (build with grasp_dofs)")
    axial, pivot = cell.grasp_dofs
    compliant = cell.scenario.gripper.grasp is not None
    axial.Unlock(plant_context)
    pivot.Unlock(plant_context)
    axial.set_translation(plant_context, float(axial_m))
    axial.set_translation_rate(plant_context, 0.0)
    pivot.set_angle(plant_context, float(pivot_rad))
    pivot.set_angular_rate(plant_context, 0.0)
    if compliant:
        port = cell.plant.get_desired_state_input_port(cell.instances["pipe"])
        port.FixValue(plant_context, np.array([axial_m, pivot_rad, 0.0, 0.0]))
    else:
        axial.Lock(plant_context)
        pivot.Lock(plant_context)


def set_grasp_width(cell, plant_context: Context, width_m: float) -> None:
    """Set the gripper opening (distance between the pads) and lock both fingers."""
    if not 0.0 <= width_m <= 0.085:
        raise ValueError(f"grasp width must be in [0, 0.085] m, got {width_m!r}")
    for j in cell.finger_joints:
        j.Unlock(plant_context)
        j.set_translation(plant_context, width_m / 2)
        j.set_translation_rate(plant_context, 0.0)
        j.Lock(plant_context)
