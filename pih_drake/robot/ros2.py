"""The joint path as a ROS 2 ``trajectory_msgs/JointTrajectory`` (UR ROS 2 driver).

``ros2_trajectory_yaml(data)`` writes ``insertion_ros2.yaml``: the goal of a
``control_msgs/action/FollowJointTrajectory`` whose ``trajectory`` is the export's joint path
for the driver's ``scaled_joint_trajectory_controller`` (ur_robot_driver, Humble and later):
joint names in the driver's order (``shoulder_pan_joint`` ... ``wrist_3_joint``, with an
optional ``tf_prefix``), one point per controller cycle with positions and velocities, times
from the start. The driver's joint angles are the controller's, so the nominal joints are
sent as they are; the first sample (the start, where the robot must already be: move there
and check it as docs/robot.md says) is left out, since a point at time 0 that differs from
the current state is rejected by the controller.

Send it with::

    ros2 action send_goal /scaled_joint_trajectory_controller/follow_joint_trajectory \\
        control_msgs/action/FollowJointTrajectory "$(cat insertion_ros2.yaml)"

Pure Python (robot side; YAML by hand, so no ROS is needed to write it).
"""

from __future__ import annotations

import math

import numpy as np

from pih_drake.cell.kinematics import JOINT_NAMES

#: ur_robot_driver's joint names, in its order (= the controller's joints 1-6, DH order).
UR_JOINT_NAMES = JOINT_NAMES


def _duration(t: float) -> str:
    sec = int(math.floor(t + 1e-12))
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return f"{{sec: {sec}, nanosec: {nanosec}}}"


def _list(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def ros2_trajectory_yaml(data: dict, tf_prefix: str = "") -> str:
    """The FollowJointTrajectory goal (YAML text) of an export's JSON data."""
    q = np.array(data["joint_positions"], dtype=float)
    t = np.array(data["times"], dtype=float)
    qd = np.gradient(q, t, axis=0)
    qd[-1] = 0.0  # the end is held
    r = data["robot"]
    lines = [
        f"# pih_drake insertion for the {r['model']} ({r['series']}): the UR ROS 2 driver's",
        "# scaled_joint_trajectory_controller, FollowJointTrajectory goal (docs/robot.md).",
        f"# Start (move there first, the start check of docs/robot.md): {_list(q[0])}",
        "trajectory:",
        "  joint_names: [" + ", ".join(f"{tf_prefix}{n}" for n in UR_JOINT_NAMES) + "]",
        "  points:",
    ]
    for i in range(1, len(t)):
        lines.append(
            f"  - {{positions: {_list(q[i])}, velocities: {_list(qd[i])},"
            f" time_from_start: {_duration(t[i] - t[0])}}}"
        )
    return "\n".join(lines) + "\n"
