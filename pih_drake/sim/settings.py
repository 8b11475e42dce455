"""The simulator's own numbers: ``SimSettings``, loaded from models/default_sim.yaml.

The YAML file is the one source of every default (the dataclass states none): a settings
file names only what differs from it, and ``load_sim_settings()`` lays it over the defaults.
docs/simulation.md explains each number and the evidence behind it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

from pih_drake.config import between, load_over_defaults
from pih_drake.resources import MODELS_DIR
from pih_drake.sim.uncertainty import UncertaintyConfig

DEFAULT_SIM = MODELS_DIR / "default_sim.yaml"

#: Force limit of the protective stop, N (the robot's force guard keeps the same range).
ForceLimitN = Annotated[float, between(1e-3, 1e6)]
#: Averaging window of that force, s.
ForceWindowS = Annotated[float, between(0.0, 1.0)]


@dataclass(frozen=True)
class DecisiveRule:
    """When an episode is simulated again, and at which physics (models/default_sim.yaml;
    ``pih_drake.sim.decisive``).

    Attributes:
        band_share: a success is decisive when its peak force is at least
            ``(1 - band_share) * force_limit_N``; null: no episode runs again.
        time_step_s: the reference's plant step.
        resolution_hint_m: the reference's mesh hint for the pipe.
    """

    band_share: Annotated[float | None, between(0.0, 1.0, null=True)]
    time_step_s: Annotated[float, between(1e-6, 0.01)]
    resolution_hint_m: Annotated[float, between(0, 0.1, lo_open=True)]


@dataclass(frozen=True)
class SimSettings:
    """The simulator's own numbers (every value in models/default_sim.yaml; units SI).

    Attributes:
        start_clearance_m: start the simulation (in movement 1 or 2) where the pipe, at its
            actual grasp offset, could first come this close (>= both hydroelastic margins)
            to the ideal fitting, by a 3D distance bound (``pih_drake.trajectory.clearance``);
            the free approach before it is skipped. null: simulate the whole path.
        early_success_depth_m: the insertion is certain, in any movement, once the whole end
            face (its shallowest rim point) is this far past the entry face, inside the bore,
            while the arm keeps up with its command. null: only at ``success_depth_m`` once
            only straight motion is left.
        early_success_force_share: the early rule holds only while the window-averaged
            contact force is at most this share of ``force_limit_N`` (a pipe wedged at the
            entry in movement 1 gets its whole end face 0.48 mm in, pressed at 130-155 N).
        penetration_every: estimate the penetration (a diagnostic, a Python loop) every n-th
            step.
        early_rules_stop: the early rule and the calm rule stop the episode; false: they
            are only watched (``EpisodeResult.early_rule_s``, ``deep_rule_s``), for their
            validation (``bench_fidelity early-check``).
        deep_success_depth_m: the calm rule (``pih_drake.sim.outcome.DeepRule``): the insertion
            is certain, from movement 2 on, once the end-face centre is this far past the
            entry face and the chamfer, inside the bore, rotated by ``deep_success_rotated_deg``
            towards the bore axis, with at most ``deep_success_force_N`` of contact force for
            ``deep_success_steps`` steps in a row while the arm keeps up. null: no calm rule.
        collision_crop: the fitting collides through its mesh cropped to what the pipe can
            reach (``pih_drake.cell.models.bore_collision_mesh``; an episode whose pipe comes
            near the crop's edge is simulated again on the whole mesh); false: the whole mesh.
        tcp_force_limit_N: a second protective stop, on the TCP force the robot estimates
            from its joint torques (``J^T`` of the TCP, the contact's share of the arm's
            joint torques), low-pass filtered; null: only the contact-force stop.
        tcp_force_filter_s: time constant of that estimate's first-order low-pass filter.
        uncertainty: the model's unknowns drawn per episode (``pih_drake.sim.uncertainty``).
        decisive: the episodes simulated again at the reference's physics, whose outcome
            counts (``pih_drake.sim.decisive``).
    """

    success_depth_m: Annotated[float, between(1e-4, 0.5)]
    stop_at_success: bool
    jam_lag_m: Annotated[float, between(1e-6, 0.1)]
    jam_timeout_s: Annotated[float, between(0.0, 10.0)]
    force_limit_N: ForceLimitN
    force_window_s: ForceWindowS
    settle_s: Annotated[float, between(0.0, 10.0)]
    max_wall_s: Annotated[float, between(1e-3, 1e5)]
    #: the scenario's bound (cell/scenario.py): a step below 1 us never ends an episode
    time_step_s: Annotated[float | None, between(1e-6, 0.01, null=True)]
    motion: str | None
    record_fps: Annotated[float, between(1.0, 1000.0)]
    start_clearance_m: Annotated[float | None, between(0.0, 0.01, null=True)]
    early_success_depth_m: Annotated[float | None, between(1e-4, 0.5, null=True)]
    early_success_force_share: Annotated[float, between(0.0, 1.0)]
    penetration_every: Annotated[int, between(1, 1000)]
    early_rules_stop: bool
    deep_success_depth_m: Annotated[float | None, between(1e-4, 0.5, null=True)]
    deep_success_force_N: Annotated[float, between(0.0, 1e4)]
    deep_success_steps: Annotated[int, between(1, 100000)]
    deep_success_rotated_deg: Annotated[float, between(0.0, 90.0)]
    collision_crop: bool
    tcp_force_limit_N: Annotated[float | None, between(1e-3, 1e6, null=True)]
    tcp_force_filter_s: ForceWindowS
    uncertainty: UncertaintyConfig
    decisive: DecisiveRule


def load_sim_settings(path: str | Path | None = None) -> SimSettings:
    """Simulator settings: YAML file ``path`` over models/default_sim.yaml, strictly.

    Raises:
        ConfigError: one line naming the file and the offending field.
    """
    return load_over_defaults(SimSettings, DEFAULT_SIM, path)


def fixed_model(scenario, settings: SimSettings):
    """The fixed model of every run before the real-cell defaults: the pipe welded to the
    gripper and nothing drawn (``gripper.grasp: weld``, ``uncertainty.mode: nominal``).

    Args:
        scenario: a ``pih_drake.cell.scenario.Scenario``.
        settings: the sim settings to keep but for their unknowns.

    Returns:
        ``(scenario, settings)`` with the weld and ``mode: nominal``.
    """
    from dataclasses import replace

    from pih_drake.cell.scenario import welded

    return welded(scenario), replace(
        settings, uncertainty=replace(settings.uncertainty, mode="nominal")
    )
