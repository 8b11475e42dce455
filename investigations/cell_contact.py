"""Cost and behaviour of the cell in free motion and in a straight pipe-into-bore push.

    python investigations/cell_contact.py

Builds the default cell once (add_cell + a joint-space TrajectorySource, fed one time step
ahead), then for each case resets the context and simulates a straight push along the bore
axis from 5 mm out to 15 mm deep in 1 s (20 mm/s): the pipe end-face centre offset x from the
bore axis (in x_H, world up) is 0 (no contact: clearance 0.4 mm), 0.8 mm (rim contact, the
spring-loaded fitting lifts to let it in) and 3 mm (lands on the entry face: a real pipe jams; see docs/cell.md). Prints
the final end-face position in H, the fitting lift, the contact kinds seen, and wall time per
simulated second.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from pih_drake.cell.diagram import (
    add_cell,
    frame_pose,
    prepare_context,
    set_arm_positions,
    solve_pipe_pose,
)


def main() -> None:
    builder = DiagramBuilder()
    cell = add_cell(builder)
    plant = cell.plant
    dt = cell.scenario.sim.time_step_s
    n_q = 6
    src = builder.AddSystem(
        TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.zeros((n_q, 2))),
            output_derivative_order=1,
        )
    )
    builder.Connect(src.get_output_port(), plant.get_desired_state_input_port(cell.arm))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    sim = Simulator(diagram, ctx)
    R = RotationMatrix(np.diag([1.0, -1.0, -1.0]))
    ts = np.linspace(0.0, 1.0, 51)
    print(
        f"time step {dt * 1e3:.1f} ms, discrete approximation {cell.scenario.contact.discrete_approximation}"
    )
    for x_mm in (0.0, 0.8, 3.0):
        q = np.radians(cell.scenario.models.home_q_deg)
        prepare_context(cell, pc)
        Q = []
        for z in 0.005 - 0.020 * ts:
            q = solve_pipe_pose(cell, RigidTransform(R, [x_mm * 1e-3, 0.0, z]), q, pc)
            Q.append(q)
        Q = np.array(Q).T
        src.UpdateTrajectory(PiecewisePolynomial.FirstOrderHold(ts + dt, Q))  # one step ahead
        ctx.SetTime(0.0)
        prepare_context(cell, pc)
        set_arm_positions(cell, pc, Q[:, 0])
        sim.Initialize()
        kinds = set()
        lift = f_max = 0.0
        t0 = time.perf_counter()
        for t in np.arange(0.02, 1.0 + 1e-9, 0.02):
            sim.AdvanceTo(t)
            cr = plant.get_contact_results_output_port().Eval(pc)
            for i in range(cr.num_hydroelastic_contacts()):
                kinds.add("hydroelastic")
                f_max = max(
                    f_max, np.linalg.norm(cr.hydroelastic_contact_info(i).F_Ac_W().translational())
                )
            for i in range(cr.num_point_pair_contacts()):
                kinds.add("point")
                f_max = max(f_max, np.linalg.norm(cr.point_pair_contact_info(i).contact_force()))
            lift = max(lift, cell.slide.get_translation(pc))
        wall = time.perf_counter() - t0
        p = frame_pose(cell, pc, "pipe_end", "hole")[:3, 3] * 1e3
        print(
            f"x {x_mm:3.1f} mm: end face in H ({p[0]:+.3f}, {p[1]:+.3f}, {p[2]:+.3f}) mm, "
            f"max lift {lift * 1e3:.3f} mm, contact {sorted(kinds) or 'none'} "
            f"(max force {f_max:.1f} N, sampled every 20 ms), "
            f"wall {wall:.2f} s per simulated s"
        )


if __name__ == "__main__":
    main()
