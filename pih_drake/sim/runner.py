"""Episode simulation: one perturbed insertion in Drake, judged success or failure, fast.

``EpisodeRunner`` builds the cell diagram once (a ``pih_drake.sim.rig.Rig``: the cell plus a
trajectory source feeding the arm's joint PD controllers), and runs any number of episodes by
resetting one context:

    runner = EpisodeRunner()                      # default cell
    result = runner.run(ActionParams(1.2, 12.0), seed=7)
    result.success, result.reason                 # True, "inserted"

An episode is fixed by (parameters, seed): the seed draws the grasp perturbation
(``pih_drake.sim.perturbation``), which is set on the cell's locked grasp-offset joints without
rebuilding anything; the simulation itself is deterministic. With
``SimSettings.uncertainty.mode: drawn`` the seed also draws the model's unknowns
(``pih_drake.sim.uncertainty``, a stream of its own), set per episode the same way: friction
in the geometry context, the grasp's pose, gains and slip limits, a spring correction, and a
taught hole pose the arm is planned to (the real hole stays where the scenario puts it).

Control: the planned joint path (``trajectory.joint_path``: closed-form IK on one branch)
is a C1 cubic spline in a ``TrajectorySource`` whose [q, qdot] output drives the plant's
desired-state port, i.e. the PD-controlled joint actuators of the URDF. Drake integrates
those PD terms implicitly inside the SAP-family contact solve, so stiff gains are stable at
the scenario's step (``sim.time_step_s``, 1 ms by default) and cost nothing extra; an InverseDynamicsController would be explicit (stiff
gains need a smaller step), needs a second plant and evaluates inverse dynamics in every step.
Gravity on the arm is compensated ideally (the cell disables it on the arm, gripper and pipe).

An episode is planned (``EpisodePlan``: the command, the outcome rules, the start), then
simulated with the per-step monitor (``pih_drake.sim.monitor``) that stops it as soon as the
outcome is certain; the rules are ``pih_drake.sim.outcome`` (numbers in
models/default_sim.yaml, ``SimSettings``). A planned episode starts where the first contact
becomes possible (``start_clearance_m``): the free approach before it is skipped, with the
arm on its commanded path at the commanded speed. Replays: ``pih_drake.sim.recording``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pih_drake.cell.scenario import Scenario, load_scenario
from pih_drake.params import ActionParams
from pih_drake.resources import MODELS_DIR
from pih_drake.sim import recording
from pih_drake.sim.monitor import EpisodeMonitor
from pih_drake.sim.outcome import (
    REASONS,
    DeepRule,
    EpisodeResult,
    OutcomeRules,
    final_reason,
)
from pih_drake.sim.perturbation import GraspPerturbation, sample_perturbation
from pih_drake.sim.plan import EpisodePlan
from pih_drake.sim.rig import Rig, apply_model
from pih_drake.sim.settings import SimSettings, load_sim_settings
from pih_drake.sim.uncertainty import ModelDraw, draw_unknowns, taught_hole_offset

#: The fixed model's draw (nothing drawn).
NOMINAL = ModelDraw()

__all__ = [
    "REASONS",
    "EpisodePlan",
    "EpisodeResult",
    "EpisodeRunner",
    "SimSettings",
    "load_sim_settings",
]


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
        self._crop = self.settings.collision_crop
        self._rig = Rig(sc, self.settings, crop=self._crop)
        self._rec_rig: Rig | None = None
        # built when an episode's pipe nears the cropped mesh's edge: (record, crop) -> rig
        self._more_rigs: dict[tuple[bool, bool], Rig] = {}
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
        draw = draw_unknowns(self.settings.uncertainty, seed)
        taught = self._taught_scenario(draw)
        try:
            path = T.plan_insertion(params, taught, self.timing)
            jp = T.joint_path(path, taught)
        except (T.PlanningError, KinematicsError) as e:
            return EpisodeResult(
                params,
                int(seed),
                False,
                "unreachable",
                perturbation=pert,
                wall_time_s=time.perf_counter() - t0,
                message=str(e),
                diagnostics=self._diagnostics(draw),
            )
        return self._simulate(
            params,
            int(seed),
            pert,
            path,
            jp.times,
            jp.q,
            t0=t0,
            record=record,
            planned=True,
            draw=draw,
        )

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
            q: (N, 6) arm joint angles, rad.
            X_HP: optional (N, 4, 4) commanded poses of the nominal pipe end P in H at
                ``times`` (for the jam test); default the plan of ``params``.
        """
        from pih_drake.trajectory import movements as T

        t0 = time.perf_counter()
        draw = draw_unknowns(self.settings.uncertainty, seed)
        path = T.plan_insertion(params, self._taught_scenario(draw), self.timing)
        pert = perturbation if perturbation is not None else sample_perturbation(seed)
        times, q = np.asarray(times, float), np.asarray(q, float)
        cmd = (times, np.asarray(X_HP, float)) if X_HP is not None else None
        return self._simulate(
            params, int(seed), pert, path, times, q, t0=t0, record=record, cmd=cmd, draw=draw
        )

    # -- internals ------------------------------------------------------------------------
    def _taught_scenario(self, draw: ModelDraw) -> Scenario:
        """The cell as the arm was taught it: the hole at its taught pose (the drawn error)."""
        if not draw.moves_hole:
            return self.scenario
        from pydrake.math import RollPitchYaw, RotationMatrix

        from pih_drake.cell.scenario import Pose

        X = self._X_WH @ taught_hole_offset(draw)
        rpy = RollPitchYaw(RotationMatrix(X[:3, :3])).vector()
        pose = Pose(tuple(X[:3, 3].tolist()), tuple(np.degrees(rpy).tolist()))
        poses = dataclasses.replace(self.scenario.poses, X_WH=pose)
        return dataclasses.replace(self.scenario, poses=poses)

    def _diagnostics(
        self, draw: ModelDraw, mon: EpisodeMonitor | None = None, rig: Rig | None = None
    ) -> dict:
        """The result's diagnostics: the draw, the stop that fired (TCP stop on), the slip.

        With a compliant grasp, ``grasp_slip_axial_mm`` / ``grasp_slip_pivot_deg`` are how
        far the pipe ended from where it was gripped (the drawn grasp pose): its slide in the
        pads plus the pads' elastic deflection (+ axial: pushed into the gripper).
        """
        d = {}
        if not draw.is_nominal:
            d["draw"] = draw.as_dict()
        if mon is not None and self.settings.tcp_force_limit_N is not None:
            d["stop"] = mon.stop
            d["peak_tcp_force_N"] = mon.peak_tcp_force
        if rig is not None and self.scenario.gripper.grasp is not None:
            axial, pivot = rig.cell.grasp_dofs
            pc = rig.plant_context
            d["grasp_slip_axial_mm"] = (
                (draw.grasp_axial_mm or 0.0) * 1e-3 - axial.get_translation(pc)
            ) * 1e3
            d["grasp_slip_pivot_deg"] = math.degrees(pivot.get_angle(pc)) - (
                draw.grasp_tilt_deg or 0.0
            )
        return d

    def _recording_rig(self) -> Rig:
        if self._rec_rig is None:
            self._rec_rig = self._new_rig(True, self._crop)
        return self._rec_rig

    def _new_rig(self, record: bool, crop: bool) -> Rig:
        if not record:
            return Rig(self.scenario, self.settings, crop=crop)
        from pih_drake.cell.diagram import make_meshcat

        mc = make_meshcat()
        rig = Rig(self.scenario, self.settings, mc, crop)
        recording.place_camera(mc, self._X_WH)
        return rig

    def _whole_mesh_rig(self, record: bool) -> Rig:
        """A rig colliding through the whole bore mesh (built once, when first needed)."""
        if (record, False) not in self._more_rigs:
            self._more_rigs[record, False] = self._new_rig(record, False)
        return self._more_rigs[record, False]

    def _rules(self, path, straight: bool, end_s: float) -> OutcomeRules:
        """The outcome rules of an episode on ``path`` ending at ``end_s``.

        Success may stop the episode once only straight motion along the bore axis is left:
        from the start of movement 3, or at once for theta = 0 (no rotation at all) or a
        caller's own command.
        """
        from pih_drake.cell.models import crop_reach_m

        st, sc = self.settings, self.scenario
        early, deep = st.early_success_depth_m, st.deep_success_depth_m
        return OutcomeRules(
            success_depth_m=st.success_depth_m,
            early_depth_m=early + sc.fitting.chamfer_m if early is not None else None,
            bore_radius_m=sc.fitting.bore_radius_m,
            pipe_radius_m=sc.pipe.radius_m,
            jam_lag_m=st.jam_lag_m,
            jam_timeout_s=st.jam_timeout_s,
            force_limit_N=st.force_limit_N,
            straight_from_s=0.0 if straight or path.theta_rad == 0.0 else path.segment_times[2],
            end_s=end_s,
            stop_at_success=st.stop_at_success,
            early_max_force_N=st.early_success_force_share * st.force_limit_N,
            deep=None
            if deep is None
            else DeepRule(
                depth_m=deep + sc.fitting.chamfer_m,
                force_N=st.deep_success_force_N,
                steps=st.deep_success_steps,
                max_tilt_rad=path.theta_rad - math.radians(st.deep_success_rotated_deg),
                from_s=float(path.segment_times[1]),
            ),
            early_rules_stop=st.early_rules_stop,
            crop_reach_m=crop_reach_m(sc) if self._crop else None,
        )

    def _start_time(
        self, path, pert: GraspPerturbation, planned: bool, draw: ModelDraw = NOMINAL
    ) -> float:
        """Where a planned path's first contact becomes possible, on a plant step (0: all).

        A joint path given by the caller is simulated whole. The path's clearance is to the
        taught hole with the pipe at its nominal axial place and tilt: a drawn model widens
        it by the most those can move a pipe point (``_draw_reach_m``).
        """
        clearance = self.settings.start_clearance_m
        if clearance is None or not planned:
            return 0.0
        if not draw.is_nominal:
            clearance += _draw_reach_m(draw, self.scenario.pipe.length_m)
        dt = self.time_step_s
        return math.floor(path.first_contact_time(clearance, offset_m=pert.as_m()) / dt) * dt

    def _plan(
        self,
        params,
        seed,
        pert,
        path,
        times,
        q,
        *,
        t0,
        record,
        cmd=None,
        planned=False,
        draw: ModelDraw = NOMINAL,
    ) -> EpisodePlan:
        """The plan of an episode on joint path ``(times, q)``; raises on bad path data.

        Args:
            params, seed, pert: the episode's parameters, seed and grasp offsets.
            path: the ``InsertionPath`` of ``params`` (phase times, first contact).
            times, q: the joint path commanded, s and rad.
            t0: ``time.perf_counter()`` at the episode's start.
            record: replay path or None.
            cmd: ``(times, X_HP)`` commanded poses of the nominal pipe end (default the
                path's samples).
            planned: the joint path is the plan of ``path`` (its free approach may be
                skipped).
            draw: the episode's unknowns (its taught hole placed ``path``).
        """
        from pydrake.trajectories import PiecewisePolynomial

        T_end = float(times[-1])
        # Hold the final configuration for the settle time (zero-velocity end knots).
        tt = np.r_[times, T_end + self.settings.settle_s + 1.0]
        pp = PiecewisePolynomial.CubicShapePreserving(tt, np.vstack([q, q[-1]]).T, True)
        # Commanded position of the nominal pipe end in world, at the path's sample times.
        t_cmd, X_HP = cmd if cmd is not None else path.sample()
        X_WH = self._X_WH @ taught_hole_offset(draw) if draw.moves_hole else self._X_WH
        p_cmd = (X_WH[:3, :3] @ X_HP[:, :3, 3].T).T + X_WH[:3, 3]
        return EpisodePlan(
            params=params,
            seed=seed,
            segments=path.segments,
            joint_path=pp,
            q_start=q[0],
            cmd_times_s=t_cmd,
            cmd_world_m=p_cmd,
            rules=self._rules(path, cmd is not None, T_end),
            perturbation=pert,
            start_s=self._start_time(path, pert, planned, draw),
            wall_start_s=t0,
            record=record,
            draw=draw,
        )

    def _simulate(self, params, seed, pert, path, times, q, **plan_args) -> EpisodeResult:
        """Plan (``_plan``, same arguments), simulate and judge one episode."""
        try:
            plan = self._plan(params, seed, pert, path, times, q, **plan_args)
        except Exception as e:  # noqa: BLE001 - bad path data: not simulable
            return EpisodeResult(
                params,
                seed,
                False,
                "sim_error",
                perturbation=pert,
                wall_time_s=time.perf_counter() - plan_args["t0"],
                message=_one_line(e),
                diagnostics=self._diagnostics(plan_args.get("draw", NOMINAL)),
            )
        rig = self._recording_rig() if plan.record is not None else self._rig
        mon, plan = self._run_plan(rig, plan)
        if mon.reason == "full_mesh":  # near the cropped mesh's edge: again on the whole one
            if plan.record is not None:
                recording.stop_recording(rig.meshcat)
            rig = self._whole_mesh_rig(plan.record is not None)
            rules = dataclasses.replace(plan.rules, crop_reach_m=None)
            mon, plan = self._run_plan(rig, dataclasses.replace(plan, rules=rules))
        return self._finish(rig, plan, mon)

    def _run_plan(self, rig: Rig, plan: EpisodePlan) -> tuple[EpisodeMonitor, EpisodePlan]:
        """Simulate ``plan`` on ``rig``, from the path's start if it began in contact."""
        rig.source.UpdateTrajectory(plan.joint_path)
        mon = self._advance(rig, plan)
        if mon.reason == "restart":  # in contact at the start: simulate the whole approach
            plan = dataclasses.replace(plan, start_s=0.0)
            mon = self._advance(rig, plan)
        return mon, plan

    def _finish(self, rig: Rig, plan: EpisodePlan, mon: EpisodeMonitor) -> EpisodeResult:
        """Stop the recording, judge, write the replay."""
        if plan.record is not None:
            recording.stop_recording(rig.meshcat)
        result = self._result(rig, plan, mon)
        if plan.record is not None:
            recording.write_replay(
                rig.meshcat, rig.arrow_scales, plan.record, result, plan.segments, self.settings
            )
        return result

    def _result(self, rig: Rig, plan: EpisodePlan, mon: EpisodeMonitor) -> EpisodeResult:
        """The episode's result from its plan and the monitor it stopped with."""
        reason = final_reason(plan.rules, mon.reason, mon.depth, mon.lateral)
        message = mon.message
        if reason == "sim_error" and mon.reason != "sim_error":
            message = "non-finite state"
        return EpisodeResult(
            params=plan.params,
            seed=plan.seed,
            perturbation=plan.perturbation,
            success=reason == "inserted",
            reason=reason,
            depth_m=mon.depth,
            lateral_m=mon.lateral,
            peak_force_N=mon.peak_force,
            peak_travel_m=mon.peak_travel,
            max_penetration_m=mon.max_pen,
            insert_depth_m=mon.insert_depth if mon.insert_depth > -math.inf else float("nan"),
            start_time_s=plan.start_s,
            sim_time_s=float(rig.context.get_time()),
            contact_time_s=mon.contact_steps * self.time_step_s,
            first_contact_s=mon.first_contact,
            wall_time_s=time.perf_counter() - plan.wall_start_s,
            message=message,
            decided_by=mon.decided_by or ("path_end" if not mon.reason else ""),
            early_rule_s=mon.early_s,
            deep_rule_s=mon.deep_s,
            diagnostics=self._diagnostics(plan.draw, mon, rig),
        )

    def _advance(self, rig: Rig, plan: EpisodePlan) -> EpisodeMonitor:
        """Reset the context to the episode's state at ``plan.start_s``, simulate to the end."""
        from pih_drake.cell import diagram as C
        from pih_drake.cell import grasp as G

        st = self.settings
        ctx, pc, arm = rig.context, rig.plant_context, rig.cell.arm
        ctx.SetTimeStateAndParametersFrom(rig.default_context)
        t_start = plan.start_s
        if t_start > 0.0:
            # On the commanded path at full speed: the stiff PD has no error to correct.
            ctx.SetTime(t_start)
            rig.plant.SetPositions(pc, arm, plan.joint_path.value(t_start).ravel())
            rig.plant.SetVelocities(pc, arm, plan.joint_path.EvalDerivative(t_start, 1).ravel())
        else:
            C.set_arm_positions(rig.cell, pc, plan.q_start)
        dx, dy = plan.perturbation.as_m()
        G.set_grasp_offset(rig.cell, pc, dx, dy)
        apply_model(rig, plan.draw)
        mon = EpisodeMonitor(rig, st, plan)
        sim = rig.simulator
        sim.set_monitor(mon)
        if plan.record is not None:
            recording.start_recording(rig.meshcat, st.record_fps)
        try:
            sim.Initialize()
            sim.AdvanceTo(plan.rules.end_s + st.settle_s)
        except Exception as e:  # noqa: BLE001 - solver failures surface as RuntimeError
            mon.reason, mon.message = "sim_error", _one_line(e)
        finally:
            sim.clear_monitor()
        return mon


def _draw_reach_m(draw: ModelDraw, pipe_length_m: float) -> float:
    """The most a drawn axial offset, grasp tilt and hole error move a pipe point, m.

    A bound, not an estimate: each angle moves a point at most the pipe's length times the
    angle (the pivot and the hole's origin lie within that of every pipe point near the
    hole).
    """
    angles_deg = (draw.grasp_tilt_deg, draw.hole_tilt_x_deg, draw.hole_tilt_y_deg)
    turn = sum(abs(math.radians(a or 0.0)) for a in angles_deg) * pipe_length_m
    shift_mm = abs(draw.grasp_axial_mm or 0.0) + math.hypot(
        draw.hole_x_mm or 0.0, draw.hole_y_mm or 0.0
    )
    return turn + shift_mm * 1e-3


def _one_line(e: BaseException) -> str:
    s = str(e).strip()
    return f"{type(e).__name__}: {s.splitlines()[0] if s else ''}"
