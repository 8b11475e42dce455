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
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from pih_drake.cell import add_cell, nominal_configuration, prepare_context, set_arm_positions


def main() -> None:
    builder = DiagramBuilder()
    cell = add_cell(builder)
    plant = cell.plant
    c0 = plant.CreateDefaultContext()
    prepare_context(cell, c0)
    q0 = nominal_configuration(cell, c0, standoff_m=0.08)
    dt = cell.scenario.sim.time_step_s
    cases = {
        "slow (joints 1-3 0.015 rad, wrists 0.1 rad)": np.array(
            [0.015, 0.015, 0.015, 0.1, 0.1, 0.1]
        ),
        "brisk (joints 1-3 0.05 rad, wrists 0.4 rad)": np.array([0.05, 0.05, 0.05, 0.4, 0.4, 0.4]),
    }
    w = np.array([1.0, 1.3, 1.1, 2.0, 1.8, 2.2])
    src = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial(np.zeros((6, 1))), output_derivative_order=1)
    )
    builder.Connect(src.get_output_port(), plant.get_desired_state_input_port(cell.ur5))
    log = builder.AddSystem(VectorLogSink(12))
    builder.Connect(plant.get_state_output_port(cell.ur5), log.get_input_port())
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    T = cell.frames["tcp"]

    def tcp(q):
        plant.SetPositions(c0, cell.ur5, q)
        return T.CalcPoseInWorld(c0)

    for name, amp in cases.items():
        ts = np.linspace(0.0, 2.5, 501)
        Q = q0[:, None] + amp[:, None] * np.sin(np.outer(w, ts))
        traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
            ts, Q, (amp * w)[:, None], (amp * w * np.cos(w * ts[-1]))[:, None]
        )
        src.UpdateTrajectory(traj)
        ctx.SetTime(0.0)
        log.FindMutableLog(ctx).Clear()
        prepare_context(cell, pc)
        set_arm_positions(cell, pc, q0)
        plant.SetVelocities(pc, cell.ur5, amp * w)
        Simulator(diagram, ctx).AdvanceTo(2.0)
        data = log.FindLog(ctx)
        e_now, e_lag, r_lag, speed, omega = [], [], [], [], []
        for t, x in zip(data.sample_times(), data.data().T):
            if t < 0.1:
                continue
            X, Xd, Xp = tcp(x[:6]), tcp(traj.value(t).ravel()), tcp(traj.value(t - dt).ravel())
            e_now.append(np.linalg.norm(X.translation() - Xd.translation()))
            e_lag.append(np.linalg.norm(X.translation() - Xp.translation()))
            r_lag.append(X.rotation().InvertAndCompose(Xp.rotation()).ToAngleAxis().angle())
            speed.append(np.linalg.norm(Xd.translation() - Xp.translation()) / dt)
            omega.append(Xd.rotation().InvertAndCompose(Xp.rotation()).ToAngleAxis().angle() / dt)
        print(
            f"{name}: TCP up to {max(speed) * 1e3:.0f} mm/s, {np.degrees(max(omega)):.0f} deg/s; "
            f"error vs desired(t) {max(e_now) * 1e3:.3f} mm, vs desired(t - dt) "
            f"{max(e_lag) * 1e3:.4f} mm, {np.degrees(max(r_lag)):.5f} deg"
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
