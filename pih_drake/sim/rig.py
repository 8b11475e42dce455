"""The built diagram an episode runs on: the cell, the trajectory source, the simulator.

``Rig`` builds one diagram (``pih_drake.cell.diagram.add_cell`` plus a ``TrajectorySource``
feeding the arm's joint PD controllers, and with a drawn spring stiffness a force on the
fitting's slide) and keeps its simulator, its contexts and the handles an episode needs.
``apply_model`` sets an episode's unknowns (``pih_drake.sim.uncertainty``) on the reset
context. ``pih_drake.sim.runner`` builds the rigs and runs the episodes on them. pydrake
loads when the first rig is built.
"""

from __future__ import annotations

import math

import numpy as np

from pih_drake.cell.scenario import Scenario
from pih_drake.sim import recording
from pih_drake.sim.settings import SimSettings
from pih_drake.sim.uncertainty import ModelDraw


class Rig:
    """One built diagram (cell + trajectory source), its simulator and per-episode state."""

    def __init__(self, scenario: Scenario, settings: SimSettings, meshcat=None, crop=True):
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import TrajectorySource
        from pydrake.trajectories import PiecewisePolynomial

        from pih_drake.cell import diagram as C

        u = settings.uncertainty
        drawn = u.mode == "drawn"
        builder = DiagramBuilder()
        self.cell = C.add_cell(
            builder,
            scenario,
            None,
            grasp_dofs=drawn and (u.grasp_tilt_deg is not None or u.grasp_axial_mm is not None),
            crop=crop,
        )
        plant = self.plant = self.cell.plant
        dummy = PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.zeros((6, 2)))
        self.source = builder.AddSystem(TrajectorySource(dummy, output_derivative_order=1))
        self.source.set_name("joint_path")
        builder.Connect(
            self.source.get_output_port(), plant.get_desired_state_input_port(self.cell.arm)
        )
        self.spring = None
        self.stick = None  # the compliant grasp's stick points (apply_model, per episode)
        if drawn and u.spring_stiffness_scale is not None:
            self.spring = builder.AddSystem(_spring_correction(plant, self.cell.slide))
            builder.Connect(plant.get_state_output_port(), self.spring.get_input_port())
            builder.Connect(
                self.spring.get_output_port(), plant.get_applied_generalized_force_input_port()
            )
        self.k_spring = scenario.feeder.spring_stiffness_N_m
        self.meshcat = meshcat
        if meshcat is not None:
            self.arrow_scales = recording.add_visualizers(
                builder, self.cell, meshcat, settings.record_fps
            )
        self.diagram = builder.Build()
        self.cell.diagram = self.diagram
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        C.prepare_context(self.cell, self.plant_context)
        self.default_context = self.context.Clone()
        self.frames = self.cell.frames
        self.time_step_s = scenario.sim.time_step_s
        self.pipe_E = scenario.contact.pipe.hydroelastic_modulus_Pa
        self.contact_port = plant.get_contact_results_output_port()
        self.scene_graph = self.cell.scene_graph
        self.sg_context = self.scene_graph.GetMyMutableContextFromRoot(self.context)

    def set_friction(self, mu: float) -> None:
        """Give the pipe and the fitting friction ``mu`` (static and dynamic) in the context.

        Drake combines equal coefficients to the same value. Only the episode's context
        changes; the next reset restores the scenario's friction.
        """
        from pydrake.geometry import ProximityProperties, RoleAssign
        from pydrake.multibody.plant import CoulombFriction

        plant, sg = self.plant, self.scene_graph
        inspector = sg.model_inspector()
        for name in ("pipe", "fitting"):
            for b in plant.GetBodyIndices(self.cell.instances[name]):
                for gid in plant.GetCollisionGeometriesForBody(plant.get_body(b)):
                    props = ProximityProperties(inspector.GetProximityProperties(gid))
                    props.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
                    sg.AssignRole(
                        self.sg_context,
                        plant.get_source_id(),
                        gid,
                        props,
                        RoleAssign.kReplace,
                    )


def _spring_correction_class():
    from pydrake.systems.framework import BasicVector, LeafSystem

    class SpringCorrection(LeafSystem):
        """The feeder spring's drawn stiffness change: ``-dk q`` on the slide (explicit).

        ``dk`` is set per episode (``dk_N_m``). Explicit is stable here: 400 N/m on the
        fitting's 0.15 kg is 52 rad/s, far below the 1 ms step's limit (2000 rad/s).
        """

        def __init__(self, plant, slide):
            super().__init__()
            self.dk_N_m = 0.0
            self._q = slide.position_start()
            self._nv = plant.num_velocities()
            self._iv = slide.velocity_start()
            self.DeclareVectorInputPort("state", plant.num_multibody_states())
            self.DeclareVectorOutputPort("force", BasicVector(self._nv), self._calc)

        def _calc(self, context, out):
            f = np.zeros(self._nv)
            f[self._iv] = -self.dk_N_m * self.get_input_port().Eval(context)[self._q]
            out.SetFromVector(f)

    return SpringCorrection


def _spring_correction(plant, slide):
    return _spring_correction_class()(plant, slide)


def apply_model(rig: Rig, draw: ModelDraw) -> None:
    """Set the episode's unknowns (and a compliant grasp's gains) on the reset context.

    A compliant grasp's gains and slip limits are set every episode (the plant holds them,
    not the context), so no episode inherits another's.
    """
    from pih_drake.cell import grasp as G

    cell, pc = rig.cell, rig.plant_context
    compliant = cell.scenario.gripper.grasp is not None
    scales = (draw.grasp_stiffness_scale or 1.0, draw.grasp_slip_scale or 1.0)
    pose = ((draw.grasp_axial_mm or 0.0) * 1e-3, math.radians(draw.grasp_tilt_deg or 0.0))
    if compliant:
        G.set_grasp_compliance(cell, stiffness_scale=scales[0], slip_scale=scales[1])
    if cell.grasp_dofs:
        G.set_grasp_pose(cell, pc, *pose)
    # the pads hold a slid pipe where it slid to (set after the pose: it starts there)
    rig.stick = (
        G.StickPoints(cell, pc, pose, G.grasp_reach(cell.scenario.gripper.grasp, *scales))
        if compliant
        else None
    )
    if draw.mu is not None:
        rig.set_friction(draw.mu)
    if rig.spring is not None:
        rig.spring.dk_N_m = ((draw.spring_stiffness_scale or 1.0) - 1.0) * rig.k_spring
