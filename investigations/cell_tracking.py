"""UR5 joint PD tracking and static stiffness of the cell (no contact).

    python investigations/cell_tracking.py

Tracking: joint sinusoids about a pose 80 mm in front of the bore (wrist up to ~45 deg/s) fed
to ``arm.desired_state`` by a TrajectorySource; prints the TCP position/orientation error
against the desired pose of the same instant and of the previous time step. Stiffness: the
translational compliance J K^-1 J^T at the pipe end face of the nominal pose.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from pih_drake.cell.diagram import (
    add_cell,
    nominal_configuration,
    prepare_context,
    set_arm_positions,
)
from pih_drake.cell.scenario import Scenario


class ArmTracking:
    """The cell's arm driven through ``arm.desired_state`` by a joint trajectory, its state
    logged: how closely the joint PD follows, as TCP errors. No contact is involved.

    Built once (one plant), then :meth:`run` per trajectory. Used by this benchmark and
    the tracking test in tests/test_cell.py.
    """

    def __init__(self, scenario: Scenario | None = None) -> None:
        builder = DiagramBuilder()
        self.cell = add_cell(builder, scenario)
        plant = self.cell.plant
        self.scratch = plant.CreateDefaultContext()  # for forward kinematics
        prepare_context(self.cell, self.scratch)
        self._source = builder.AddSystem(
            TrajectorySource(PiecewisePolynomial(np.zeros((6, 1))), output_derivative_order=1)
        )
        builder.Connect(
            self._source.get_output_port(), plant.get_desired_state_input_port(self.cell.arm)
        )
        self._log = builder.AddSystem(VectorLogSink(12))
        builder.Connect(plant.get_state_output_port(self.cell.arm), self._log.get_input_port())
        self.diagram = builder.Build()
        self._context = self.diagram.CreateDefaultContext()

    def tcp_pose(self, q: np.ndarray) -> RigidTransform:
        """World pose of the TCP at arm angles ``q`` (rad)."""
        self.cell.plant.SetPositions(self.scratch, self.cell.arm, np.asarray(q, dtype=float))
        return self.cell.frames["tcp"].CalcPoseInWorld(self.scratch)

    def run(self, traj, q0: np.ndarray, v0: np.ndarray, t_end_s: float, skip_s: float) -> dict:
        """Simulate from (q0, v0) following ``traj`` (a 6-row PiecewisePolynomial) to t_end_s.

        Returns arrays over the logged samples after ``skip_s``: ``err_now_m`` (TCP distance
        to the desired pose of the same instant), ``err_lag_m`` / ``rot_lag_rad`` (to the
        desired pose one time step earlier: the PD's input is sampled once per step),
        ``speed_m_s`` and ``omega_rad_s`` (of the desired TCP motion).
        """
        plant, ctx = self.cell.plant, self._context
        self._source.UpdateTrajectory(traj)
        ctx.SetTime(0.0)
        self._log.FindMutableLog(ctx).Clear()
        pc = plant.GetMyMutableContextFromRoot(ctx)
        prepare_context(self.cell, pc)
        set_arm_positions(self.cell, pc, q0)
        plant.SetVelocities(pc, self.cell.arm, np.asarray(v0, dtype=float))
        Simulator(self.diagram, ctx).AdvanceTo(t_end_s)
        data = self._log.FindLog(ctx)
        dt = self.cell.scenario.sim.time_step_s
        rows = []
        for t, x in zip(data.sample_times(), data.data().T):
            if t < skip_s:
                continue
            X = self.tcp_pose(x[:6])
            Xd, Xp = self.tcp_pose(traj.value(t).ravel()), self.tcp_pose(traj.value(t - dt).ravel())
            rows.append(
                (
                    np.linalg.norm(X.translation() - Xd.translation()),
                    np.linalg.norm(X.translation() - Xp.translation()),
                    X.rotation().InvertAndCompose(Xp.rotation()).ToAngleAxis().angle(),
                    np.linalg.norm(Xd.translation() - Xp.translation()) / dt,
                    Xd.rotation().InvertAndCompose(Xp.rotation()).ToAngleAxis().angle() / dt,
                )
            )
        cols = np.array(rows).T
        names = ("err_now_m", "err_lag_m", "rot_lag_rad", "speed_m_s", "omega_rad_s")
        return dict(zip(names, cols))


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
            for i in plant.GetJointActuatorIndices(cell.arm)
        ]
    )
    C = (J @ np.linalg.inv(K) @ J.T)[3:, 3:] * 1e3
    print(f"compliance at the pipe end face, nominal pose (mm/N, world x y z):\n{np.round(C, 5)}")
    print(f"largest: {np.linalg.eigvalsh(C).max():.5f} mm/N")


if __name__ == "__main__":
    main()
