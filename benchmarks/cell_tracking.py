"""UR5 joint PD tracking and static stiffness of the cell (no contact).

    python benchmarks/cell_tracking.py

Tracking: joint sinusoids about a pose 80 mm in front of the bore (wrist up to ~45 deg/s) fed
to ``ur5.desired_state`` by a TrajectorySource; prints the TCP position/orientation error
against the desired pose of the same instant and of the previous time step. Stiffness: the
translational compliance J K^-1 J^T at the pipe end face of the nominal pose.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.trajectories import PiecewisePolynomial

from pih_drake.cell import ArmTracking, nominal_configuration, prepare_context, set_arm_positions


def main() -> None:
    rig = ArmTracking()
    cell, plant, c0 = rig.cell, rig.cell.plant, rig.scratch
    q0 = nominal_configuration(cell, c0, standoff_m=0.08)
    cases = {
        "slow (joints 1-3 0.015 rad, wrists 0.1 rad)": np.array(
            [0.015, 0.015, 0.015, 0.1, 0.1, 0.1]
        ),
        "brisk (joints 1-3 0.05 rad, wrists 0.4 rad)": np.array([0.05, 0.05, 0.05, 0.4, 0.4, 0.4]),
    }
    w = np.array([1.0, 1.3, 1.1, 2.0, 1.8, 2.2])
    for name, amp in cases.items():
        ts = np.linspace(0.0, 2.5, 501)
        Q = q0[:, None] + amp[:, None] * np.sin(np.outer(w, ts))
        traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
            ts, Q, (amp * w)[:, None], (amp * w * np.cos(w * ts[-1]))[:, None]
        )
        r = rig.run(traj, q0, amp * w, t_end_s=2.0, skip_s=0.1)
        print(
            f"{name}: TCP up to {r['speed_m_s'].max() * 1e3:.0f} mm/s, "
            f"{np.degrees(r['omega_rad_s'].max()):.0f} deg/s; "
            f"error vs desired(t) {r['err_now_m'].max() * 1e3:.3f} mm, vs desired(t - dt) "
            f"{r['err_lag_m'].max() * 1e3:.4f} mm, {np.degrees(r['rot_lag_rad'].max()):.5f} deg"
        )

    prepare_context(cell, c0)
    set_arm_positions(cell, c0, nominal_configuration(cell, c0))
    J = plant.CalcJacobianSpatialVelocity(
        c0,
        JacobianWrtVariable.kV,
        cell.frames["pipe_end"],
        np.zeros(3),
        plant.world_frame(),
        plant.world_frame(),
    )[:, [j.velocity_start() for j in cell.arm_joints]]
    K = np.diag(
        [
            plant.get_joint_actuator(i).get_controller_gains().p
            for i in plant.GetJointActuatorIndices(cell.ur5)
        ]
    )
    C = (J @ np.linalg.inv(K) @ J.T)[3:, 3:] * 1e3
    print(f"compliance at the pipe end face, nominal pose (mm/N, world x y z):\n{np.round(C, 5)}")
    print(f"largest: {np.linalg.eigvalsh(C).max():.5f} mm/N")


if __name__ == "__main__":
    main()
