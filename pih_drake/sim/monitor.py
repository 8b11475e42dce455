"""The per-step monitor: measures the episode after every plant step, stops it when certain.

``EpisodeMonitor`` is the Drake simulator's monitor: after each plant step it reads the pipe's
pose in the moving hole frame, the fitting's travel, the contact force on the pipe and the
TCP's lag behind its command, keeps the diagnostics of ``EpisodeResult``, and leaves the
judgement to the pure rules of ``pih_drake.sim.outcome``; it returns ``ReachedTermination``
once the outcome is certain.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from pih_drake.sim.outcome import (
    beyond_crop,
    deep_calm_update,
    early_success,
    finite_state,
    force_stop,
    judge_step,
    rim_depth,
    started_in_contact,
    straight_success,
)
from pih_drake.sim.plan import EpisodePlan
from pih_drake.sim.settings import SimSettings


class EpisodeMonitor:
    """Per-step outcome watcher of one episode on a rig (``pih_drake.sim.runner``)."""

    def __init__(self, rig, settings: SimSettings, plan: EpisodePlan):
        from pydrake.systems.framework import EventStatus

        self._done = lambda: EventStatus.ReachedTermination(rig.diagram, self.reason)
        # one status for every step that goes on (the simulator copies it): no new object
        # a step
        self._ok = EventStatus.Succeeded()
        self.rig, self.st, self.rules = rig, settings, plan.rules
        rules = plan.rules
        self.t0 = plan.wall_start_s
        self.P, self.H = rig.frames["pipe_end"], rig.frames["hole"]
        self.G = rig.frames["grasp_nominal"]
        self.stick = rig.stick
        self.slide = rig.cell.slide
        self.dt = dt = rig.time_step_s
        # The command at every plant step (the monitor runs once per step).
        end_s = plan.rules.end_s
        self.n0 = round(plan.start_s / dt)
        ts = np.minimum(np.arange(self.n0, int(math.ceil(end_s / dt)) + 2) * dt, end_s)
        t_cmd, p_cmd = plan.cmd_times_s, plan.cmd_world_m
        self.cmd = np.stack([np.interp(ts, t_cmd, p_cmd[:, j]) for j in range(3)], axis=1).tolist()
        n = max(1, int(round(settings.force_window_s / dt)))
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
        self.t_start = float(plan.start_s)
        self.decided_by = ""
        self.f_step = 0.0  # this step's contact force on the pipe
        self.calm_steps = 0  # the calm rule's count of steps in a row
        self.early_s = self.deep_s = math.nan  # when each early rule first held
        # the early rule is watched (not judged) only while it may not stop the episode
        self.watch_early = rules.early_depth_m is not None and not rules.early_rules_stop
        # The robot's own stop on its TCP force estimate (off: None); which stop fired.
        self.stop = ""
        self.tcp = None
        if settings.tcp_force_limit_N is not None:
            from pih_drake.sim.tcp_force import TcpForceEstimate

            self.tcp = TcpForceEstimate(rig, settings.tcp_force_filter_s)
            self.tcp_rules = dataclasses.replace(
                plan.rules, force_limit_N=settings.tcp_force_limit_N
            )

    @property
    def peak_tcp_force(self) -> float:
        """Largest filtered TCP force estimate, N (0 with that stop off)."""
        return self.tcp.peak_N if self.tcp is not None else 0.0

    def __call__(self, context):
        # Runs after every plant step: kept lean (locals, plain floats from .tolist());
        # about 65 us a step (docs/simulation.md).
        t = context.get_time()
        # Judge only right after plant steps: the replay's publish events make the simulator
        # stop (and call the monitor) between steps, and those calls must not count.
        n = round(t / self.dt)
        if n <= self.last_step or abs(t - n * self.dt) > 1e-9:
            return self._ok
        self.last_step = n
        pc = self.rig.plant_context
        if self.stick is not None:
            self.stick.update(pc)
        X_HP = self.P.CalcPose(pc, self.H).GetAsMatrix34().tolist()
        depth, lateral = -X_HP[2][3], math.hypot(X_HP[0][3], X_HP[1][3])
        self.depth, self.lateral = depth, lateral
        if not finite_state(depth, lateral):
            self.reason, self.message = "sim_error", f"non-finite state at t={t:.3f} s"
            return self._done()
        rules = self.rules
        if rules.crop_reach_m is not None and beyond_crop(rules, depth, lateral):
            self.reason = "full_mesh"  # the runner simulates the episode on the whole mesh
            return self._done()
        travel = self.slide.get_translation(pc)
        if travel > self.peak_travel:
            self.peak_travel = travel
        cr = self.rig.contact_port.Eval(pc)
        nh, npp = cr.num_hydroelastic_contacts(), cr.num_point_pair_contacts()
        if n == self.n0 + 1 and started_in_contact(self.t_start, nh + npp):
            self.reason = "restart"
            return self._done()
        f_avg = self._average_force(t, cr, nh, npp)
        if self.tcp is not None:
            self.reason = force_stop(self.tcp_rules, self.tcp.update(pc), depth)
            if self.reason:
                self.stop, self.decided_by = "tcp_force", "tcp_force_stop"
                return self._done()
        c = self.cmd[min(n - self.n0, len(self.cmd) - 1)]
        gx, gy, gz = self.G.CalcPoseInWorld(pc).translation().tolist()
        lag = math.sqrt((gx - c[0]) ** 2 + (gy - c[1]) ** 2 + (gz - c[2]) ** 2)
        lagging, started, cos_tilt = self.lag_since is not None, n > self.n0, X_HP[2][2]
        self.reason, self.insert_depth, self.lag_since = judge_step(
            rules,
            t,
            started,
            depth,
            lateral,
            cos_tilt,
            f_avg,
            lag,
            self.insert_depth,
            self.lag_since,
        )
        if self.reason:
            if f_avg > self.rules.force_limit_N:
                self.stop = "contact_force"
            self._decided(t, depth, f_avg)
            return self._done()
        inside = lateral < rules.bore_radius_m
        if self.watch_early and started and inside and self.early_s != self.early_s:
            if early_success(rules, rim_depth(rules, depth, cos_tilt), lagging, f_avg):
                self.early_s = t
        deep = rules.deep
        if deep is not None and started:
            certain, self.calm_steps = deep_calm_update(
                deep, t, depth, inside, cos_tilt, self.f_step, lagging, self.calm_steps
            )
            if certain and self.deep_s != self.deep_s:
                self.deep_s = t
            if certain and rules.early_rules_stop and rules.stop_at_success:
                self.reason, self.decided_by = "inserted", "deep_calm"
                return self._done()
        if time.perf_counter() - self.t0 > self.st.max_wall_s:
            self.reason = "sim_error"
            self.message = f"episode exceeded max_wall_s={self.st.max_wall_s:g} s at t={t:.3f} s"
            return self._done()
        return self._ok

    def _decided(self, t: float, depth: float, f_avg: float) -> None:
        """Name the rule behind the step's reason (``judge_step`` gives only the reason)."""
        if self.reason == "inserted":
            if straight_success(self.rules, t, depth):
                self.decided_by = "success_depth"
            else:
                self.decided_by, self.early_s = "early_rim", t
        elif self.reason == "excessive_force" or f_avg > self.rules.force_limit_N:
            self.decided_by = "force_stop"
        else:
            self.decided_by = "jam_lag"

    def _average_force(self, t: float, cr, nh: int, npp: int) -> float:
        """Add this step's contact force on the pipe to the window; its mean (0 until full).

        ``cr``: the step's contact results, with ``nh`` hydroelastic and ``npp`` point
        contacts (only the fitting touches anything).

        Also counts the contact steps, notes the first contact and, every
        ``penetration_every`` steps, the penetration estimate.
        """
        rig, f = self.rig, 0.0
        if nh:
            pen_now = rig.pipe_E and self.k % self.st.penetration_every == 0
            for i in range(nh):
                info = cr.hydroelastic_contact_info(i)
                f += math.hypot(*info.F_Ac_W().translational().tolist())
                if pen_now:
                    cs = info.contact_surface()
                    e = cs.tri_e_MN() if cs.is_triangle() else cs.poly_e_MN()
                    pmax = max(e.EvaluateAtVertex(v) for v in range(cs.num_vertices()))
                    self.max_pen = max(self.max_pen, pmax / rig.pipe_E * self.rules.pipe_radius_m)
        for i in range(npp):
            f += math.hypot(*cr.point_pair_contact_info(i).contact_force().tolist())
        self.f_step = f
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
        return f_avg
