"""The ``simulator:`` section of a study config: the backend, its perturbation and options.

Part of the typed study configuration (:mod:`pih_drake.study.config`, which re-exports
these classes); frozen dataclasses validated by the schema layer, like every config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Literal

from pih_drake.config import ConfigError, between
from pih_drake.sim.perturbation import BOUND_SIGMA, DEFAULT_RULE, MAX_MM, SIGMA_MM, truncation_mm
from pih_drake.sim.settings import ForceLimitN, load_sim_settings
from pih_drake.sim.uncertainty import UncertaintyConfig


def _require(cond: bool, message: str) -> None:
    if not cond:
        raise ConfigError(message)


@dataclass(frozen=True)
class PerturbationConfig:
    """Grasp offset of the pipe per episode (``pih_drake.sim.perturbation``, which quotes the
    paper's sentence): each of the two offsets perpendicular to the pipe axis ~ N(0,
    sigma_mm), redrawn while its magnitude exceeds the rule's per-axis bound.

    Attributes:
        sigma_mm: standard deviation of each offset, mm (0: no perturbation).
        rule: ``per_axis_sigma`` (the default, the paper's reading: bound ``bound_sigma`` x
            ``sigma_mm``, radial offsets up to sqrt(2) x 0.35 = 0.495 mm) or ``per_axis_mm``
            (bound ``max_mm``: radial offsets up to sqrt(2) x 0.49 = 0.69 mm; the rule of every
            run made before the default changed). A run's stored config that names no rule
            ran with ``per_axis_mm`` and is read so (``pih_drake.study.rundir.legacy_defaults``).
        max_mm: the per-axis bound of ``per_axis_mm``, mm.
        bound_sigma: the bound of ``per_axis_sigma`` in standard deviations (null: 1, the
            paper's "one standard deviation"; a run's resolved config names it).
    """

    sigma_mm: Annotated[float, between(0, 5)] = SIGMA_MM
    rule: Literal["per_axis_mm", "per_axis_sigma"] = DEFAULT_RULE
    max_mm: Annotated[float, between(0, 5, lo_open=True)] = MAX_MM
    bound_sigma: Annotated[float | None, between(0, 10, lo_open=True, null=True)] = None

    def __post_init__(self) -> None:
        sigma_rule = self.rule == "per_axis_sigma"
        _require(
            sigma_rule or self.bound_sigma is None,
            "simulator.perturbation.bound_sigma applies to rule per_axis_sigma only "
            f"(rule is {self.rule})",
        )
        _require(
            not sigma_rule or self.max_mm == MAX_MM,
            "simulator.perturbation.max_mm applies to rule per_axis_mm only (rule is "
            "per_axis_sigma, the default: its bound is bound_sigma x sigma_mm; set rule:"
            " per_axis_mm for a bound in mm)",
        )

    @property
    def limit_mm(self) -> float:
        """The per-axis bound of the rule, mm (``pih_drake.sim.perturbation.truncation_mm``)."""
        k = BOUND_SIGMA if self.bound_sigma is None else self.bound_sigma
        return truncation_mm(self.rule, self.sigma_mm, self.max_mm, k)

    def resolved(self) -> PerturbationConfig:
        """This block with its bound named (``bound_sigma`` of rule ``per_axis_sigma``)."""
        if self.rule == "per_axis_sigma" and self.bound_sigma is None:
            return replace(self, bound_sigma=BOUND_SIGMA)
        return self

    def describe(self) -> str:
        """One phrase for reports: the distribution, the rule and its bound."""
        if self.sigma_mm == 0:
            return "none"
        bound = (
            f"{self.max_mm:g} mm"
            if self.rule == "per_axis_mm"
            else f"{self.limit_mm / self.sigma_mm:g} sigma = {self.limit_mm:g} mm"
        )
        return (
            f"N(0, {self.sigma_mm:g} mm) per axis, redrawn beyond {bound} "
            f"(rule {self.rule}; radial offsets up to {math.sqrt(2) * self.limit_mm:.3f} mm)"
        )


@dataclass(frozen=True)
class SurrogateConfig:
    """Options of the analytic surrogate backend.

    Attributes:
        cost_s: CPU time burnt per episode (busy loop) to emulate an expensive simulator;
            used by the worker benchmark and the crash tests. 0 = as fast as possible.
    """

    cost_s: Annotated[float, between(0, 60)] = 0.0


@dataclass(frozen=True)
class BackendConfig:
    """The ``simulator:`` section: which simulator backend runs an episode, and with what.

    (Not pydrake's ``SimulatorConfig``, the integrator's settings: hence the name.)

    Attributes:
        backend: ``drake`` (``pih_drake.sim.runner.EpisodeRunner``, the physics) or ``surrogate``
            (``pih_drake.sim.surrogate``, analytic and cheap: tests, first contact, method work).
        scenario: cell scenario YAML for the drake backend (default: the default cell).
        perturbation: per-episode grasp perturbation.
        surrogate: options of the surrogate backend.
        force_limit_N: the protective stop's limit on the contact force on the pipe (averaged
            over the sim settings' ``force_window_s``), N (the drake backend; ``export`` still
            arms the robot's guard from the sim settings, so keep them equal). null: models/default_sim.yaml's ``force_limit_N``, 150 N (the UR's default safety
            force), which every run before this field used. ``report --force-limit`` gives a
            run's answer for any lower limit from its log.
        max_retries: times an episode is retried after its worker process died.
        episode_timeout_s: an episode running longer is killed and recorded as a failure
            with reason ``timeout`` (local executor). ``null``: no limit.
        uncertainty: the model's unknowns drawn per episode (drake;
            ``pih_drake.sim.uncertainty``): a mapping laid over models/default_sim.yaml's
            ``uncertainty``, e.g. ``{mode: drawn}``; the run stores the whole of it. null: the
            sim settings' (``drawn``, every range of models/default_sim.yaml); a run's stored
            config holds the whole mapping. ``{mode: nominal}``: the fixed model, nothing
            drawn. A run's stored config without it ran nominal and is read so
            (``pih_drake.study.rundir.legacy_defaults``).
        grasp: ``scenario`` (the scenario's ``gripper.grasp``; the default cell's is the
            compliant grasp, docs/cell.md) or ``weld`` (the pipe welded to the gripper,
            whatever the scenario says). ``grasp: weld`` with ``uncertainty: {mode:
            nominal}`` is the fixed model of every run before the real-cell defaults; a run's
            stored config without the field ran welded and is read so.
    """

    backend: Literal["drake", "surrogate"] = "drake"
    scenario: str | None = None
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    surrogate: SurrogateConfig = field(default_factory=SurrogateConfig)
    force_limit_N: ForceLimitN | None = None
    max_retries: Annotated[int, between(0, 10)] = 2
    episode_timeout_s: Annotated[float | None, between(0, lo_open=True, null=True)] = None
    uncertainty: UncertaintyConfig | None = None
    grasp: Literal["scenario", "weld"] = "scenario"

    def describe_grasp(self, recorded: str | None = None) -> str | None:
        """One phrase for reports: how the pipe is held (None: the surrogate backend).

        Args:
            recorded: ``scenario`` or ``weld``, the grasp the run's provenance recorded
                (``pih_drake.study.rundir.recorded_grasp``), which a scenario file's grasp
                needs: the file is not read here.
        """
        if self.backend != "drake":
            return None
        if self.grasp == "weld":
            return "welded to the gripper (simulator.grasp: weld)"
        if self.scenario is None:
            return "compliant, by friction in the pads (the default cell's gripper.grasp)"
        name = Path(self.scenario).name
        if recorded is None:
            return f"the gripper.grasp of {name}"
        held = "compliant, by friction in the pads" if recorded == "scenario" else "welded"
        return f"{held} (the gripper.grasp of {name})"

    def describe_unknowns(self) -> str | None:
        """One phrase for reports: the unknowns' ranges when drawn; None when not set or the
        surrogate backend (which has no such model)."""
        if self.uncertainty is None or self.backend != "drake":
            return None
        ranges = self.uncertainty.ranges()
        if not ranges:
            return "nominal (the fixed model)"
        return "drawn per episode, uniform: " + ", ".join(
            f"{k} {lo:g} to {hi:g}" for k, (lo, hi) in ranges.items()
        )

    @property
    def resolved_force_limit_N(self) -> float:
        """The protective stop's limit, N (null: the simulator default's)."""
        if self.force_limit_N is not None:
            return float(self.force_limit_N)
        return float(load_sim_settings().force_limit_N)


__all__ = ["BackendConfig", "PerturbationConfig", "SurrogateConfig"]
