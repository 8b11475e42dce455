"""The outcome of an episode: its rules as pure functions, and ``EpisodeResult``.

The per-step monitor (``pih_drake.sim.monitor``) measures; the rules here judge, from plain
numbers only (no pydrake), so each rule and the priorities between them are tested on
hand-made inputs (tests/test_sim_outcome.py). Reasons (``REASONS``), in the order a step
checks them:

* ``sim_error``: the state is not finite.
* ``excessive_force``: the contact force on the pipe, averaged over ``force_window_s``,
  exceeds ``force_limit_N`` (a protective stop) with the end face inside the bore; the same
  stop with the pipe still in front of the bore is ``jammed``.
* ``inserted``: the end-face centre is inside the bore, at least ``success_depth_m`` past the
  entry face, once only straight motion along the bore axis is left; or, in any movement,
  the whole end face (its shallowest rim point) is ``early_success_depth_m`` past the entry
  face and the chamfer, inside the bore, while the arm keeps up with its command and the
  contact force is under ``early_force_share`` of the force limit (the early rule); or, from
  movement 2 on, the centre deep in the bore, rotated towards the bore axis, with little
  contact force for some steps (the calm rule, ``DeepRule``; null depth: off).
* ``jammed``: the TCP lags its command by more than ``jam_lag_m`` for ``jam_timeout_s``.

At the end of the path (plus ``settle_s``) an episode without a certain outcome is
``inserted`` if the centre is deep enough inside the bore, else ``missed``. ``unreachable``
(planning failed) and ``sim_error`` from the solver or the wall-time limit come from the
runner.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from pih_drake.params import ActionParams
from pih_drake.sim.perturbation import GraspPerturbation

#: Every value ``EpisodeResult.reason`` can take.
REASONS = ("inserted", "jammed", "missed", "excessive_force", "sim_error", "unreachable")
#: Every value ``EpisodeResult.decided_by`` can take: the rule that ended the episode.
#: ``success_depth``: the centre at the success depth in straight motion; ``early_rim``: the
#: early rule; ``deep_calm``: the calm rule; ``force_stop``: the protective stop;
#: ``jam_lag``: the arm stalled; ``path_end``: judged at the end of the path; ``""``: not
#: simulated to an outcome (unreachable, bad path data, a solver error, a start in contact).
DECIDERS = (
    "success_depth",
    "early_rim",
    "deep_calm",
    "force_stop",
    "tcp_force_stop",
    "jam_lag",
    "path_end",
    "",
)


@dataclass(frozen=True)
class DeepRule:
    """The calm rule: success is certain once, in movement 2 or later, the pipe is deep in the
    bore, rotated towards its axis and barely pushed (m, N, rad, s).

    Attributes:
        depth_m: depth of the end-face centre past the entry face and the chamfer.
        force_N: the per-step contact force on the pipe stays at or below this ...
        steps: ... for this many steps in a row (with the other conditions holding).
        max_tilt_rad: the pipe's tilt from the bore axis is at most this (the action's tilt
            less the rotation asked for).
        from_s: path time from which the rule applies (the start of movement 2).
    """

    depth_m: float
    force_N: float
    steps: int
    max_tilt_rad: float
    from_s: float


@dataclass(frozen=True)
class OutcomeRules:
    """The numbers one episode is judged by (m, s, N; hole frame H of the moving fitting).

    Attributes:
        success_depth_m: depth of the end-face centre that is success.
        early_depth_m: depth of the whole end face that is success in any movement (the
            early rule: ``SimSettings.early_success_depth_m`` plus the chamfer, since on a
            chamfer the whole end face can be past the entry plane without being in the
            bore); None: no early rule.
        bore_radius_m: the centre must be closer than this to the bore axis.
        pipe_radius_m: radius of the end face (for its shallowest rim point).
        jam_lag_m, jam_timeout_s: a lag of the TCP behind its command longer than this is a
            jam.
        force_limit_N: the protective stop's limit on the window-averaged force.
        straight_from_s: path time from which only straight motion along the bore axis is
            left (the start of movement 3; 0 for theta = 0).
        end_s: path time of the path's end.
        stop_at_success: stop once success is certain (else only at ``end_s``).
        early_max_force_N: the early rule holds only while the window-averaged contact
            force is at most this (None: any force).
        deep: the calm rule (None: off).
        early_rules_stop: the early and the calm rule stop the episode; False: they are only
            watched (the monitor notes when each would have fired) and success comes from
            the success depth in straight motion or the end of the path (for validating them).
        crop_reach_m: the fitting collides through a mesh that holds only while no part of
            the pipe gets this far from the bore axis (``pih_drake.cell.models.crop_reach_m``);
            None: the whole mesh.
    """

    success_depth_m: float
    early_depth_m: float | None
    bore_radius_m: float
    pipe_radius_m: float
    jam_lag_m: float
    jam_timeout_s: float
    force_limit_N: float
    straight_from_s: float
    end_s: float
    stop_at_success: bool
    early_max_force_N: float | None = None
    deep: DeepRule | None = None
    early_rules_stop: bool = True
    crop_reach_m: float | None = None


def finite_state(depth_m: float, lateral_m: float) -> bool:
    """The end face's position is a number (a NaN command or a diverged solve is not)."""
    return math.isfinite(depth_m) and math.isfinite(lateral_m)


def started_in_contact(start_s: float, n_contacts: int) -> bool:
    """A skipped approach that was not free (asked on the first step of the simulation).

    The contact results of the first step are those of the starting configuration (the
    sampled results before it are the reset context's): any contact there after a late
    start means the episode is simulated again from the path's start.
    """
    return start_s > 0.0 and n_contacts > 0


def force_stop(rules: OutcomeRules, force_avg_N: float, depth_m: float) -> str:
    """The protective stop's reason, or "" when the force is within the limit.

    Stuck in front of the bore (the end face not inside it) it is a jam; wedged inside the
    bore, the force itself is the failure.
    """
    if force_avg_N > rules.force_limit_N:
        return "excessive_force" if depth_m > rules.jam_lag_m else "jammed"
    return ""


def rim_may_change(
    rules: OutcomeRules, t_s: float, depth_m: float, lateral_m: float, insert_depth_m: float
) -> bool:
    """Whether this step can change the deepest rim depth or make success certain.

    The rim is never deeper than the centre, so with the centre outside the bore, or no
    deeper than the deepest rim so far and short of both success depths, nothing can.
    """
    early = rules.early_depth_m
    return lateral_m < rules.bore_radius_m and (
        depth_m > insert_depth_m
        or (early is not None and depth_m >= early)
        or (t_s >= rules.straight_from_s and depth_m >= rules.success_depth_m)
    )


def rim_depth(rules: OutcomeRules, depth_m: float, cos_tilt: float) -> float:
    """Depth of the shallowest point of the end-face rim: the centre's less r sin(tilt).

    ``cos_tilt``: cosine of the angle between the pipe axis z_P and the bore axis z_H.
    """
    return depth_m - rules.pipe_radius_m * math.sqrt(max(0.0, 1.0 - cos_tilt * cos_tilt))


def straight_success(rules: OutcomeRules, t_s: float, depth_m: float) -> bool:
    """The centre at the success depth once only straight motion is left (the centre inside
    the bore is the caller's condition)."""
    return t_s >= rules.straight_from_s and depth_m >= rules.success_depth_m


def early_success(rules: OutcomeRules, rim_m: float, lagging: bool, force_avg_N: float) -> bool:
    """The early rule: the whole end face past the early depth while the arm keeps up with
    its command (not stalled by the fitting) and the contact force is at most
    ``early_max_force_N`` (a pipe wedged at the entry is pressed hard); the centre inside the
    bore is the caller's condition."""
    early, cap = rules.early_depth_m, rules.early_max_force_N
    return (
        early is not None and rim_m >= early and not lagging and (cap is None or force_avg_N <= cap)
    )


def insertion_certain(
    rules: OutcomeRules,
    t_s: float,
    depth_m: float,
    rim_m: float,
    lagging: bool,
    force_avg_N: float = 0.0,
) -> bool:
    """Success is certain (the centre inside the bore is the caller's condition).

    Deep enough once only straight motion is left, or the early rule when it may stop the
    episode (``early_rules_stop``).
    """
    return straight_success(rules, t_s, depth_m) or (
        rules.early_rules_stop and early_success(rules, rim_m, lagging, force_avg_N)
    )


def deep_calm_update(
    rule: DeepRule,
    t_s: float,
    depth_m: float,
    inside: bool,
    cos_tilt: float,
    force_N: float,
    lagging: bool,
    calm_steps: int,
) -> tuple[bool, int]:
    """``(certain, calm_steps)`` of the calm rule after one plant step.

    ``calm_steps``: the steps in a row so far with every condition holding (the centre
    ``inside`` the bore, deep enough, rotated, the arm keeping up, the per-step contact
    force ``force_N`` at most ``rule.force_N``, from ``rule.from_s`` on); any step that breaks
    one starts the count again. ``cos_tilt``: the cosine between the pipe and bore axes, of
    either sign (z_P points into the bore, z_H out of it).
    """
    calm = (
        t_s >= rule.from_s
        and inside
        and depth_m >= rule.depth_m
        and force_N <= rule.force_N
        and not lagging
        and abs(cos_tilt) >= math.cos(rule.max_tilt_rad)
    )
    calm_steps = calm_steps + 1 if calm else 0
    return calm_steps >= rule.steps, calm_steps


#: How close (m) the pipe's rim may come to the cropped mesh's reach before the episode moves
#: to the whole mesh: a guess covering the tilted pipe's section beyond its end face
#: (r / cos 30 deg - r = 0.93 mm at the paper's largest tilt) and a step's travel.
CROP_MARGIN_M = 0.002


def beyond_crop(rules: OutcomeRules, depth_m: float, lateral_m: float) -> bool:
    """Whether the pipe may reach past the cropped collision mesh (the episode is then
    simulated again on the whole mesh).

    True when the end face is near or past the entry plane (its centre less than a pipe
    radius and ``CROP_MARGIN_M`` in front of it) and its rim comes within ``CROP_MARGIN_M``
    of ``crop_reach_m``.
    """
    reach = rules.crop_reach_m
    r = rules.pipe_radius_m
    return (
        reach is not None
        and depth_m > -(r + CROP_MARGIN_M)
        and lateral_m + r + CROP_MARGIN_M >= reach
    )


def jam_update(
    rules: OutcomeRules, t_s: float, lag_m: float, lag_since_s: float | None
) -> tuple[bool, float | None]:
    """``(jammed, lag_since_s)`` after this step's lag of the TCP behind its command.

    ``lag_since_s``: when the current uninterrupted lag beyond ``jam_lag_m`` began (None:
    no lag).
    """
    if not lag_m > rules.jam_lag_m:  # a NaN lag counts as no lag
        return False, None
    if lag_since_s is None:
        return False, t_s
    return t_s - lag_since_s >= rules.jam_timeout_s, lag_since_s


def judge_step(
    rules: OutcomeRules,
    t_s: float,
    started: bool,
    depth_m: float,
    lateral_m: float,
    cos_tilt: float,
    force_avg_N: float,
    lag_m: float,
    insert_depth_m: float,
    lag_since_s: float | None,
) -> tuple[str, float, float | None]:
    """One plant step's judgement: ``(reason or "", insert_depth_m, lag_since_s)``.

    Args:
        rules: the episode's numbers.
        t_s: path time of the step.
        started: not the first step of the simulation (success is never judged there:
            the check for a start in contact comes first).
        depth_m, lateral_m: the end-face centre's depth past the entry face and distance
            from the bore axis.
        cos_tilt: cosine of the angle between pipe and bore axes.
        force_avg_N: the window-averaged contact force on the pipe.
        lag_m: distance of the TCP from its command.
        insert_depth_m: deepest rim depth so far inside the bore (-inf: none).
        lag_since_s: start of the current lag (None: none).

    The force stop comes first, then success, then the jam; the state is returned as it
    stood when the episode stopped.
    """
    reason = force_stop(rules, force_avg_N, depth_m)
    if reason:
        return reason, insert_depth_m, lag_since_s
    if rim_may_change(rules, t_s, depth_m, lateral_m, insert_depth_m):
        rim = rim_depth(rules, depth_m, cos_tilt)
        if rim > insert_depth_m:
            insert_depth_m = rim
        if (
            started
            and insertion_certain(rules, t_s, depth_m, rim, lag_since_s is not None, force_avg_N)
            and (rules.stop_at_success or t_s >= rules.end_s)
        ):
            return "inserted", insert_depth_m, lag_since_s
    jammed, lag_since_s = jam_update(rules, t_s, lag_m, lag_since_s)
    return ("jammed" if jammed else ""), insert_depth_m, lag_since_s


def final_reason(rules: OutcomeRules, reason: str, depth_m: float, lateral_m: float) -> str:
    """The episode's reason once the simulation stopped (``reason``: the step's, or "").

    Without a certain outcome by the end of the path the centre's final position decides;
    a state that is not finite is a ``sim_error`` whatever was judged before.
    """
    if not reason:
        inside = depth_m >= rules.success_depth_m and lateral_m < rules.bore_radius_m
        reason = "inserted" if inside else "missed"
    if not finite_state(depth_m, lateral_m) and reason != "sim_error":
        return "sim_error"
    return reason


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
        decided_by: the rule that ended the episode (``DECIDERS``).
        early_rule_s: path time of the first step at which the early rule held (NaN:
            never, or not watched: it is watched while it cannot stop the episode, and
            noted when it stops it).
        deep_rule_s: the same for the calm rule.
        diagnostics: what the fixed model does not have: ``draw`` (the episode's unknowns,
            ``pih_drake.sim.uncertainty``), ``stop`` (which protective stop fired, with the
            TCP-force stop on) and ``peak_tcp_force_N``; empty for today's model.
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
    decided_by: str = ""
    early_rule_s: float = float("nan")
    deep_rule_s: float = float("nan")
    diagnostics: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Plain dict (parameters and perturbation flattened) for tables and JSON.

        Empty diagnostics are left out, so today's model writes today's records.
        """
        d = dataclasses.asdict(self)
        d.update(d.pop("params"))
        p = d.pop("perturbation")
        d["perturbation_dx_mm"], d["perturbation_dy_mm"] = p["dx_mm"], p["dy_mm"]
        if not d["diagnostics"]:
            d.pop("diagnostics")
        return d

    def outcome_key(self) -> tuple:
        """Everything except the wall time (equal for identical episodes)."""
        d = self.to_dict()
        d.pop("wall_time_s")
        # NaN != NaN: a diagnostic that never got a value compares as None
        if self.diagnostics:  # hashable and comparable
            d["diagnostics"] = repr(sorted(self.diagnostics.items()))
        return tuple((k, None if isinstance(v, float) and v != v else v) for k, v in d.items())
