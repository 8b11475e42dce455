"""Episode simulation: one perturbed insertion in Drake, judged success or failure, fast.

``EpisodeRunner`` builds the cell diagram once (``pih_drake.cell.diagram.add_cell``) plus a trajectory
source feeding the UR5's joint PD controllers, and runs any number of episodes by resetting
one context:

    runner = EpisodeRunner()                      # default cell
    result = runner.run(ActionParams(1.2, 12.0), seed=7)
    result.success, result.reason                 # True, "inserted"

An episode is fixed by (parameters, seed): the seed draws the grasp perturbation
(``pih_drake.sim.perturbation``), which is set on the cell's locked grasp-offset joints without
rebuilding anything; the simulation itself is deterministic.

Control: the planned joint path (``trajectory.joint_path``: closed-form UR5 IK on one branch)
is a C1 cubic spline in a ``TrajectorySource`` whose [q, qdot] output drives the plant's
desired-state port, i.e. the PD-controlled joint actuators of the URDF. Drake integrates
those PD terms implicitly inside the SAP-family contact solve, so stiff gains are stable at
the 2 ms step and cost nothing extra; an InverseDynamicsController would be explicit (stiff
gains need a smaller step), needs a second plant and evaluates inverse dynamics in every step.
Gravity on the arm is compensated ideally (the cell disables it on the arm, gripper and pipe).

Outcome (``SimSettings``, numbers in models/default_sim.yaml, reasons in ``REASONS``):

* ``inserted``: the end-face centre is inside the bore, at least ``success_depth_m`` past the
  entry face of the (moving) fitting, once only straight motion along the bore axis is left
  (movement 3, or any time for theta = 0), or at the end of the path; or earlier, in any
  movement, once the whole end face (its shallowest rim point) is ``early_success_depth_m``
  past the entry face inside the bore (past a chamfer by that much) while the arm keeps up
  with its command (no failing episode of the fidelity set got its whole end face more than
  0.03 mm past the entry face: docs/simulation.md, "Cost and speed").
* ``jammed``: the TCP lags its command by more than ``jam_lag_m`` for ``jam_timeout_s``
  (the pipe is stopped by the fitting while the robot pushes on).
* ``excessive_force``: the contact force on the pipe, averaged over ``force_window_s``,
  exceeds ``force_limit_N`` (a protective stop) while the end face is inside the bore; the
  same stop with the pipe still in front of the bore counts as ``jammed``.
* ``missed``: the path ended (plus ``settle_s``) and the pipe is not inserted.
* ``unreachable``: planning or IK failed; nothing was simulated.
* ``sim_error``: the solver raised, the state became non-finite or the episode overran
  ``max_wall_s``; the runner stays usable.

The episode stops as soon as one of the first three is certain, and a planned episode starts
where the first contact becomes possible (``start_clearance_m``): the free approach before it
is skipped, with the arm on its commanded path at the commanded speed.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import numpy as np

from pih_drake.cell.scenario import Scenario, load_scenario
from pih_drake.config import between, load_file
from pih_drake.params import ActionParams
from pih_drake.resources import MODELS_DIR
from pih_drake.sim.perturbation import GraspPerturbation, sample_perturbation

DEFAULT_SIM = MODELS_DIR / "default_sim.yaml"

#: Every value ``EpisodeResult.reason`` can take.
REASONS = ("inserted", "jammed", "missed", "excessive_force", "sim_error", "unreachable")


@dataclass(frozen=True)
class SimSettings:
    """The simulator's own numbers (models/default_sim.yaml; docs/simulation.md)."""

    success_depth_m: Annotated[float, between(1e-4, 0.5)] = 0.010
    stop_at_success: bool = True
    jam_lag_m: Annotated[float, between(1e-6, 0.1)] = 0.0005
    jam_timeout_s: Annotated[float, between(0.0, 10.0)] = 0.06
    force_limit_N: Annotated[float, between(1e-3, 1e6)] = 150.0
    force_window_s: Annotated[float, between(0.0, 1.0)] = 0.01
    settle_s: Annotated[float, between(0.0, 10.0)] = 0.1
    max_wall_s: Annotated[float, between(1e-3, 1e5)] = 60.0
    time_step_s: Annotated[float | None, between(0, 0.01, lo_open=True, null=True)] = None
    motion: str | None = None
    record_fps: Annotated[float, between(1.0, 1000.0)] = 30.0
    #: Start the simulation (in movement 1 or 2) where the pipe, at its actual grasp offset,
    #: could first come this close (>= both hydroelastic margins) to the ideal fitting, by a
    #: 3D distance bound (pih_drake.trajectory.clearance); the free approach before it is skipped.
    #: null: simulate the whole path.
    start_clearance_m: Annotated[float | None, between(0.0, 0.01, null=True)] = 0.0005
    #: The insertion is certain, in any movement, once the whole end face (its shallowest rim
    #: point) is this far past the entry face, inside the bore, while the arm keeps up with
    #: its command. null: only at success_depth_m in movement 3.
    early_success_depth_m: Annotated[float | None, between(1e-4, 0.5, null=True)] = 0.0005
    #: Estimate the penetration (a diagnostic, a Python loop) every n-th step.
    penetration_every: Annotated[int, between(1, 1000)] = 10


def load_sim_settings(path: str | Path | None = None) -> SimSettings:
    """Load simulator settings from YAML (default models/default_sim.yaml), strictly."""
    return load_file(SimSettings, path if path is not None else DEFAULT_SIM)


@dataclass(frozen=True)
class EpisodeResult:
    """Outcome and diagnostics of one episode.

    Attributes:
        params: the action parameters.
        seed: the episode seed (it fixed the perturbation).
        success: the pipe was inserted (``reason == "inserted"``).
        reason: one of ``REASONS``.
        depth_m: final depth of the end-face centre past the fitting's entry face (negative:
            in front of it), in the moving hole frame.
        lateral_m: final distance of the end-face centre from the bore axis.
        peak_force_N: largest window-averaged contact force on the pipe.
        peak_travel_m: largest upward travel of the fitting on its slide.
        max_penetration_m: largest penetration estimated from the peak hydroelastic pressure
            (``p_max / E * pipe radius``; the pipe's pressure field is E at its axis).
        insert_depth_m: largest depth of the whole end face (its shallowest rim point:
            ``depth - pipe radius * sin(tilt)``) past the entry face, with its centre inside
            the bore, at any time; what the early success rule compares (NaN: never).
        start_time_s: path time at which the simulation started (the free approach before
            it is skipped, ``SimSettings.start_clearance_m``).
        sim_time_s: simulated time at the end of the episode.
        contact_time_s: simulated time with the pipe in contact (the costly part).
        first_contact_s: time of the first step with a contact force on the pipe (NaN:
            none).
        wall_time_s: wall-clock time of the episode (planning included).
        perturbation: the grasp offsets of this seed.
        message: detail for ``sim_error`` / ``unreachable`` (empty otherwise).
    """

    params: ActionParams
    seed: int
    success: bool
    reason: str
    depth_m: float = float("nan")
    lateral_m: float = float("nan")
    peak_force_N: float = 0.0
    peak_travel_m: float = 0.0
    max_penetration_m: float = 0.0
    insert_depth_m: float = float("nan")
    start_time_s: float = 0.0
    sim_time_s: float = 0.0
    contact_time_s: float = 0.0
    first_contact_s: float = float("nan")
    wall_time_s: float = 0.0
    perturbation: GraspPerturbation = field(default_factory=GraspPerturbation)
    message: str = ""

    def to_dict(self) -> dict:
        """Plain dict (parameters and perturbation flattened) for tables and JSON."""
        d = dataclasses.asdict(self)
        d.update(d.pop("params"))
        p = d.pop("perturbation")
        d["perturbation_dx_mm"], d["perturbation_dy_mm"] = p["dx_mm"], p["dy_mm"]
        return d

    def outcome_key(self) -> tuple:
        """Everything except the wall time (equal for identical episodes)."""
        d = self.to_dict()
        d.pop("wall_time_s")
        # NaN != NaN: a diagnostic that never got a value compares as None
        return tuple((k, None if isinstance(v, float) and v != v else v) for k, v in d.items())


class _Rig:
    """One built diagram (cell + trajectory source), its simulator and per-episode state."""

    def __init__(self, scenario: Scenario, settings: SimSettings, meshcat=None):
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import TrajectorySource
        from pydrake.trajectories import PiecewisePolynomial

        from pih_drake.cell import diagram as C

        builder = DiagramBuilder()
        self.cell = C.add_cell(builder, scenario, None)
        plant = self.plant = self.cell.plant
        dummy = PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.zeros((6, 2)))
        self.source = builder.AddSystem(TrajectorySource(dummy, output_derivative_order=1))
        self.source.set_name("joint_path")
        builder.Connect(
            self.source.get_output_port(), plant.get_desired_state_input_port(self.cell.ur5)
        )
        self.meshcat = meshcat
        if meshcat is not None:
            from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
            from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

            period = 1.0 / settings.record_fps
            vp = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=period)
            MeshcatVisualizer.AddToBuilder(builder, self.cell.scene_graph, meshcat, vp)
            cp = ContactVisualizerParams()
            cp.publish_period = period
            cp.newtons_per_meter = 1000.0  # a 100 N force is a 10 cm arrow
            ContactVisualizer.AddToBuilder(builder, plant, meshcat, cp)
            self.arrow_scales = (cp.newtons_per_meter, cp.newton_meters_per_meter)
        self.diagram = builder.Build()
        self.cell.diagram = self.diagram
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        C.prepare_context(self.cell, self.plant_context)
        self.default_context = self.context.Clone()
        self.frames = self.cell.frames
        self.pipe_E = scenario.contact.pipe.hydroelastic_modulus_Pa
        self.contact_port = plant.get_contact_results_output_port()


class EpisodeRunner:
    """Build the cell once, then run perturbed insertion episodes by resetting the context.

    Args:
        scenario: the cell (default ``load_scenario()``).
        settings: simulator settings (default ``load_sim_settings()``).

    The first ``run(..., record=path)`` builds a second diagram with a Meshcat visualiser
    (localhost); episodes without ``record`` never pay for visualisation.
    """

    def __init__(self, scenario: Scenario | None = None, settings: SimSettings | None = None):
        from pih_drake.trajectory import movements as T

        t0 = time.perf_counter()
        self.settings = settings if settings is not None else load_sim_settings()
        sc = scenario if scenario is not None else load_scenario()
        if self.settings.time_step_s is not None:
            sc = dataclasses.replace(
                sc, sim=dataclasses.replace(sc.sim, time_step_s=self.settings.time_step_s)
            )
        self.scenario = sc
        motion = self.settings.motion
        self.timing = T.load_motion(MODELS_DIR / motion) if motion else T.default_timing()
        self._rig = _Rig(sc, self.settings)
        self._rec_rig: _Rig | None = None
        self.time_step_s = sc.sim.time_step_s
        self.build_time_s = time.perf_counter() - t0
        self._X_WH = sc.poses.X_WH.matrix()

    # -- public ---------------------------------------------------------------------------
    def run(
        self,
        params: ActionParams,
        seed: int,
        record: str | Path | None = None,
        perturbation: GraspPerturbation | None = None,
    ) -> EpisodeResult:
        """Run one episode: plan, perturb the grasp by ``seed``, simulate, judge.

        Args:
            params: action parameters.
            seed: non-negative integer; fixes the grasp perturbation.
            record: optional path of a self-contained Meshcat HTML replay to write (a
                directory gets ``episode_<x>_<theta>_<phi>_<y>_s<seed>.html``).
            perturbation: use these grasp offsets instead of the seed's draw (for
                controlled experiments, e.g. the unperturbed grasp ``GraspPerturbation()``).
        """
        from pih_drake.cell.kinematics import KinematicsError
        from pih_drake.trajectory import movements as T

        t0 = time.perf_counter()
        params = params if isinstance(params, ActionParams) else ActionParams(*params)
        pert = perturbation if perturbation is not None else sample_perturbation(seed)
        try:
            path = T.plan_insertion(params, self.scenario, self.timing)
            jp = T.joint_path(path, self.scenario)
        except (T.PlanningError, KinematicsError) as e:
            return EpisodeResult(
                params,
                int(seed),
                False,
                "unreachable",
                perturbation=pert,
                wall_time_s=time.perf_counter() - t0,
                message=str(e),
            )
        return self._simulate(
            params, int(seed), pert, path, jp.times, jp.q, record, t0, planned=True
        )

    def run_batch(self, jobs: Iterable[tuple[ActionParams, int]]) -> list[EpisodeResult]:
        """Run ``(params, seed)`` pairs in order on this runner."""
        return [self.run(p, s) for p, s in jobs]

    def run_joint_path(
        self,
        params: ActionParams,
        seed: int,
        times: Sequence[float],
        q: np.ndarray,
        X_HP: np.ndarray | None = None,
        record: str | Path | None = None,
        perturbation: GraspPerturbation | None = None,
    ) -> EpisodeResult:
        """Run an episode on a given joint path instead of the plan of ``params``.

        For tests and tools that feed their own arm motion (variants of the three
        movements, corrupted commands).

        Args:
            params: recorded in the result; its plan gives the phase times (success is
                judged from the start of movement 3) unless ``X_HP`` is given.
            seed, record, perturbation: as for ``run``.
            times: (N,) increasing times, s.
            q: (N, 6) UR5 joint angles, rad.
            X_HP: optional (N, 4, 4) commanded poses of the nominal pipe end P in H at
                ``times`` (for the jam test); default the plan of ``params``.
        """
        from pih_drake.trajectory import movements as T

        t0 = time.perf_counter()
        path = T.plan_insertion(params, self.scenario, self.timing)
        pert = perturbation if perturbation is not None else sample_perturbation(seed)
        times, q = np.asarray(times, float), np.asarray(q, float)
        cmd = (times, np.asarray(X_HP, float)) if X_HP is not None else None
        return self._simulate(params, int(seed), pert, path, times, q, record, t0, cmd)

    # -- internals ------------------------------------------------------------------------
    def _recording_rig(self) -> _Rig:
        if self._rec_rig is None:
            from pih_drake.cell.diagram import make_meshcat

            mc = make_meshcat()
            self._rec_rig = _Rig(self.scenario, self.settings, mc)
            # Look at the bore entry from the side, a little from above and from the robot,
            # close enough that millimetre motion of the pipe in the (see-through) fitting
            # reads in the replay (the whole cell is 1 m across).
            h = self._X_WH[:3, 3]
            mc.SetCameraPose(h + REPLAY_CAMERA_FROM_HOLE_M, h + REPLAY_TARGET_FROM_HOLE_M)
        return self._rec_rig

    def _simulate(
        self, params, seed, pert, path, times, q, record, t0, cmd=None, planned=False
    ) -> EpisodeResult:
        from pydrake.trajectories import PiecewisePolynomial

        rig = self._recording_rig() if record is not None else self._rig
        st = self.settings
        base = dict(params=params, seed=seed, perturbation=pert)
        T_end = float(times[-1])
        # Hold the final configuration for the settle time (zero-velocity end knots).
        tt = np.r_[times, T_end + st.settle_s + 1.0]
        qq = np.vstack([q, q[-1]]).T
        try:
            pp = PiecewisePolynomial.CubicShapePreserving(tt, qq, True)
        except Exception as e:  # noqa: BLE001 - bad path data: not simulable
            return EpisodeResult(
                **base,
                success=False,
                reason="sim_error",
                wall_time_s=time.perf_counter() - t0,
                message=_one_line(e),
            )
        rig.source.UpdateTrajectory(pp)
        # Commanded position of the nominal pipe end in world, at the path's sample times.
        t_cmd, X_HP = cmd if cmd is not None else path.sample()
        p_cmd = (self._X_WH[:3, :3] @ X_HP[:, :3, 3].T).T + self._X_WH[:3, 3]
        # Success may stop the episode once only straight motion along the bore axis is left:
        # from the start of movement 3, or at once for theta = 0 (no rotation at all).
        straight = cmd is not None or path.theta_rad == 0.0
        t_insert = 0.0 if straight else path.segment_times[2]
        # Skip the free approach of a planned path: start where the first contact becomes
        # possible, on a plant step (a joint path given by the caller is simulated whole).
        t_start = 0.0
        if st.start_clearance_m is not None and planned:
            dt = self.time_step_s
            t_c = path.first_contact_time(st.start_clearance_m, offset_m=pert.as_m())
            t_start = math.floor(t_c / dt) * dt
        mon = self._advance(rig, pp, q, pert, t_start, t_cmd, p_cmd, t_insert, T_end, t0, record)
        if mon.reason == "restart":  # in contact at the start: simulate the whole approach
            t_start = 0.0
            mon = self._advance(rig, pp, q, pert, 0.0, t_cmd, p_cmd, t_insert, T_end, t0, record)
        if record is not None:
            rig.meshcat.StopRecording()
            rig.meshcat.PublishRecording()
        reason = mon.reason or mon.final_reason()
        depth, lateral = mon.depth, mon.lateral
        if not (math.isfinite(depth) and math.isfinite(lateral)) and reason != "sim_error":
            reason, mon.message = "sim_error", "non-finite state"
        result = EpisodeResult(
            **base,
            success=reason == "inserted",
            reason=reason,
            depth_m=depth,
            lateral_m=lateral,
            peak_force_N=mon.peak_force,
            peak_travel_m=mon.peak_travel,
            max_penetration_m=mon.max_pen,
            insert_depth_m=mon.insert_depth if mon.insert_depth > -math.inf else float("nan"),
            start_time_s=t_start,
            sim_time_s=float(rig.context.get_time()),
            contact_time_s=mon.contact_steps * self.time_step_s,
            first_contact_s=mon.first_contact,
            wall_time_s=time.perf_counter() - t0,
            message=mon.message,
        )
        if record is not None:
            _write_replay(rig, record, result, path, st)
        return result

    def _advance(self, rig, pp, q, pert, t_start, t_cmd, p_cmd, t_insert, T_end, t0, record):
        """Reset the context to the episode's state at ``t_start`` and simulate to the end."""
        from pih_drake.cell import diagram as C

        st = self.settings
        ctx, pc = rig.context, rig.plant_context
        ctx.SetTimeStateAndParametersFrom(rig.default_context)
        if t_start > 0.0:
            # On the commanded path at full speed: the stiff PD has no error to correct.
            ctx.SetTime(t_start)
            rig.cell.plant.SetPositions(pc, rig.cell.ur5, pp.value(t_start).ravel())
            rig.cell.plant.SetVelocities(pc, rig.cell.ur5, pp.EvalDerivative(t_start, 1).ravel())
        else:
            C.set_arm_positions(rig.cell, pc, q[0])
        dx, dy = pert.as_m()
        C.set_grasp_offset(rig.cell, pc, dx, dy)
        mon = _Monitor(rig, st, self.scenario, t_cmd, p_cmd, t_insert, T_end, t0, t_start)
        sim = rig.simulator
        sim.set_monitor(mon)
        if record is not None:
            rig.meshcat.DeleteRecording()
            rig.meshcat.StartRecording(st.record_fps, False)
        try:
            sim.Initialize()
            sim.AdvanceTo(T_end + st.settle_s)
        except Exception as e:  # noqa: BLE001 - solver failures surface as RuntimeError
            mon.reason, mon.message = "sim_error", _one_line(e)
        finally:
            sim.clear_monitor()
        return mon


class _Monitor:
    """Per-step outcome watcher: returns ReachedTermination once the outcome is certain."""

    def __init__(
        self,
        rig: _Rig,
        st: SimSettings,
        sc: Scenario,
        t_cmd,
        p_cmd,
        t_insert,
        T_end,
        t0,
        t_start=0.0,
    ):
        from pydrake.systems.framework import EventStatus

        self._done = lambda: EventStatus.ReachedTermination(rig.diagram, self.reason)
        self._ok = EventStatus.Succeeded
        self.rig, self.st = rig, st
        self.t_insert, self.T_end, self.t0 = float(t_insert), float(T_end), t0
        self.bore_r = sc.fitting.bore_radius_m
        self.pipe_r = sc.pipe.radius_m
        self.P, self.H = rig.frames["pipe_end"], rig.frames["hole"]
        self.G = rig.frames["grasp_nominal"]
        self.slide = rig.cell.slide
        self.dt = dt = sc.sim.time_step_s
        # The command at every plant step (the monitor runs once per step).
        self.n0 = round(t_start / dt)
        ts = np.arange(self.n0, int(math.ceil(T_end / dt)) + 2) * dt
        ts = np.minimum(ts, T_end)
        self.cmd = np.stack([np.interp(ts, t_cmd, p_cmd[:, j]) for j in range(3)], axis=1).tolist()
        n = max(1, int(round(st.force_window_s / dt)))
        self.window = [0.0] * n
        self.window_sum = 0.0
        self.k = 0
        self.reason = ""
        self.message = ""
        self.depth = float("nan")
        self.lateral = float("nan")
        self.insert_depth = -math.inf  # none yet (NaN in the result)
        self.peak_force = 0.0
        self.peak_travel = 0.0
        self.max_pen = 0.0
        self.lag_since: float | None = None
        self.contact_steps = 0
        self.first_contact = float("nan")
        self.last_step = self.n0 - 1
        self.t_start = float(t_start)
        # past the chamfer too: on a chamfer the whole end face can be below the entry plane
        # without being in the bore
        d = st.early_success_depth_m
        self.d_early = d + sc.fitting.chamfer_m if d is not None else None

    def __call__(self, context):
        # Runs after every plant step: kept lean (locals, plain floats from .tolist(), the
        # rim only when it can matter); about 65 us a step (docs/simulation.md).
        t = context.get_time()
        # Judge only right after plant steps: the replay's publish events make the simulator
        # stop (and call the monitor) between steps, and those calls must not count.
        n = round(t / self.dt)
        if n <= self.last_step or abs(t - n * self.dt) > 1e-9:
            return self._ok()
        self.last_step = n
        rig, st, pc = self.rig, self.st, self.rig.plant_context
        X_HP = self.P.CalcPose(pc, self.H).GetAsMatrix34().tolist()
        depth, lateral = -X_HP[2][3], math.hypot(X_HP[0][3], X_HP[1][3])
        self.depth, self.lateral = depth, lateral
        if not (math.isfinite(depth) and math.isfinite(lateral)):
            self.reason, self.message = "sim_error", f"non-finite state at t={t:.3f} s"
            return self._done()
        travel = self.slide.get_translation(pc)
        if travel > self.peak_travel:
            self.peak_travel = travel
        # contact force on the pipe (only the fitting touches anything)
        cr = rig.contact_port.Eval(pc)
        nh = cr.num_hydroelastic_contacts()
        npp = cr.num_point_pair_contacts()
        # The contact results of the first step are those of the starting configuration (the
        # sampled results before it are the reset context's): any contact there means the
        # skipped approach was not free, so start again at 0.
        if n == self.n0 + 1 and self.t_start > 0.0 and nh + npp > 0:
            self.reason = "restart"
            return self._done()
        f = 0.0
        if nh:
            pen_now = rig.pipe_E and self.k % st.penetration_every == 0
            for i in range(nh):
                info = cr.hydroelastic_contact_info(i)
                f += math.hypot(*info.F_Ac_W().translational().tolist())
                if pen_now:
                    cs = info.contact_surface()
                    e = cs.tri_e_MN() if cs.is_triangle() else cs.poly_e_MN()
                    pmax = max(e.EvaluateAtVertex(v) for v in range(cs.num_vertices()))
                    self.max_pen = max(self.max_pen, pmax / rig.pipe_E * self.pipe_r)
        for i in range(npp):
            f += math.hypot(*cr.point_pair_contact_info(i).contact_force().tolist())
        if f > 0.0:
            if self.contact_steps == 0:
                self.first_contact = t
            self.contact_steps += 1
        w = self.window
        slot = self.k % len(w)
        self.window_sum += f - w[slot]
        w[slot] = f
        self.k += 1
        f_avg = self.window_sum / len(w) if self.k >= len(w) else 0.0
        if f_avg > self.peak_force:
            self.peak_force = f_avg
        if f_avg > st.force_limit_N:
            # A protective stop. Stuck in front of the bore (the pipe's end face not inside
            # it) is a jam; wedged inside the bore, the force itself is the failure.
            self.reason = "excessive_force" if depth > st.jam_lag_m else "jammed"
            return self._done()
        d_early = self.d_early
        if lateral < self.bore_r and (
            depth > self.insert_depth
            or (d_early is not None and depth >= d_early)
            or (t >= self.t_insert and depth >= st.success_depth_m)
        ):
            # The shallowest point of the end-face rim: the centre's depth less r sin(tilt),
            # tilt the angle between the pipe axis z_P and the bore axis z_H. The rim is never
            # deeper than the centre, so with the centre no deeper than the deepest rim so far
            # and short of both success depths, nothing here can change.
            cz = X_HP[2][2]
            rim = depth - self.pipe_r * math.sqrt(max(0.0, 1.0 - cz * cz))
            if rim > self.insert_depth:
                self.insert_depth = rim
            # Certain: deep enough once only straight motion is left, or (early rule) the whole
            # end face past the entry by the early depth while the arm keeps up with its
            # command (not being stalled by the fitting).
            # (never at the start itself: the check for a start in contact comes first)
            certain = n > self.n0 and (
                (t >= self.t_insert and depth >= st.success_depth_m)
                or (d_early is not None and rim >= d_early and self.lag_since is None)
            )
            if certain and (st.stop_at_success or t >= self.T_end):
                self.reason = "inserted"
                return self._done()
        # jam: the TCP (nominal pipe end, fixed in the TCP) lags its command
        c = self.cmd[min(n - self.n0, len(self.cmd) - 1)]
        gx, gy, gz = self.G.CalcPoseInWorld(pc).translation().tolist()
        lag = math.sqrt((gx - c[0]) ** 2 + (gy - c[1]) ** 2 + (gz - c[2]) ** 2)
        if lag > st.jam_lag_m:
            if self.lag_since is None:
                self.lag_since = t
            elif t - self.lag_since >= st.jam_timeout_s:
                self.reason = "jammed"
                return self._done()
        else:
            self.lag_since = None
        if time.perf_counter() - self.t0 > st.max_wall_s:
            self.reason = "sim_error"
            self.message = f"episode exceeded max_wall_s={st.max_wall_s:g} s at t={t:.3f} s"
            return self._done()
        return self._ok()

    def final_reason(self) -> str:
        """Outcome when the path ran out without a certain outcome."""
        st = self.st
        if self.depth >= st.success_depth_m and self.lateral < self.bore_r:
            return "inserted"
        return "missed"


def _one_line(e: BaseException) -> str:
    s = str(e).strip()
    return f"{type(e).__name__}: {s.splitlines()[0] if s else ''}"


#: Replay camera position and target relative to the hole entry, world frame, m.
REPLAY_CAMERA_FROM_HOLE_M = np.array([-0.015, -0.075, 0.02])
REPLAY_TARGET_FROM_HOLE_M = np.array([-0.008, 0.0, 0.0])
#: Illustration geometry of the fitting body in Meshcat (see-through in replays).
FITTING_MESHCAT_PATH = "/drake/visualizer/fitting/fitting/fitting/body"


def _write_replay(rig: _Rig, record: str | Path, result: EpisodeResult, path, st) -> Path:
    """Write the episode just recorded on ``rig`` as a captioned replay page."""
    from pih_drake.sim import replay_page

    mc = rig.meshcat
    if not mc.HasPath(FITTING_MESHCAT_PATH):
        raise RuntimeError(f"no fitting geometry at {FITTING_MESHCAT_PATH} to make see-through")
    mc.SetProperty(FITTING_MESHCAT_PATH, "modulated_opacity", replay_page.FITTING_OPACITY)
    info = result.to_dict()
    info["phases"] = path.segments
    names = ("success_depth_m", "force_limit_N", "jam_lag_m", "jam_timeout_s")
    info["limits"] = {k: getattr(st, k) for k in names if hasattr(st, k)}
    info["force_N_per_m"], info["moment_Nm_per_m"] = rig.arrow_scales
    params, seed = result.params, result.seed
    p = Path(record)
    if p.is_dir():
        name = (
            f"episode_{params.x_mm:g}_{params.theta_deg:g}_{params.phi_deg:g}_{params.y_mm:g}"
            f"_s{seed}.html"
        )
        p = p / re.sub(r"[^\w.\-]", "_", name)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(replay_page.replay_page(mc.StaticHtml(), info))
    return p
