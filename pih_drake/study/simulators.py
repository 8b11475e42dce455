"""Simulator backends as seen by a study: build once per worker, then run tasks.

A *task* is a small dict (picklable, JSON-able)::

    {"stage": "learn", "sample": 17, "index": 1234, "params": {"x_mm": ..., ...}, "seed": 99}

and its *result* a dict with ``success`` (bool), ``reason`` (str), ``wall_s``, ``worker``
(process id) and whatever diagnostics the backend gives (plain numbers, short lists).

Backends (``simulator.backend`` in the study config):

* ``drake``: ``pih_drake.sim.decisive.DecisiveRunner(scenario)`` (an ``EpisodeRunner`` whose
  decisive episodes run again at the reference's physics), built once per worker process
  (Drake diagrams do not pickle and a build costs seconds), episodes by ``run(params, seed)``.
  ``pih_drake.sim.runner`` is imported only here, inside the worker, so the study process itself
  never loads pydrake.
* ``surrogate``: ``pih_drake.sim.surrogate``, an analytic stand-in (microseconds per episode).

An exception inside an episode is a failure with reason ``sim_error``; it never escapes.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass
from typing import Any, Literal

from pih_drake.params import PARAM_NAMES, ActionParams
from pih_drake.sim.perturbation import DEFAULT_RULE, SIGMA_MM, truncation_mm


@dataclass(frozen=True)
class SimSpec:
    """Everything a worker needs to build its simulator (picklable).

    Attributes:
        backend: ``drake`` or ``surrogate`` (no default: the config's, ``BackendConfig``,
            is the one default).
        scenario: scenario YAML path (drake; ``None`` = default cell).
        sigma_mm: perturbation standard deviation.
        max_mm: per-axis perturbation bound, mm (of the study's rule:
            ``PerturbationConfig.limit_mm``; default: the default rule's, 0.35 mm).
        cost_s: busy CPU time added per episode (surrogate only; emulates a real simulator).
        force_limit_N: the protective stop's limit (drake; ``None``: the sim settings').
        uncertainty: the model's unknowns (drake; ``None``: the sim settings').
        grasp: ``scenario`` (the scenario's grasp) or ``weld`` (drake;
            ``BackendConfig.grasp``).
    """

    backend: Literal["drake", "surrogate"]
    scenario: str | None = None
    sigma_mm: float = SIGMA_MM
    max_mm: float = truncation_mm(DEFAULT_RULE, SIGMA_MM)
    cost_s: float = 0.0
    force_limit_N: float | None = None
    uncertainty: Any = None  # an UncertaintyConfig (pih_drake.sim.uncertainty)
    grasp: Literal["scenario", "weld"] = "scenario"

    @classmethod
    def from_config(cls, sim) -> SimSpec:
        return cls(
            backend=sim.backend,
            scenario=sim.scenario,
            sigma_mm=sim.perturbation.sigma_mm,
            max_mm=sim.perturbation.limit_mm,
            cost_s=sim.surrogate.cost_s,
            force_limit_N=sim.force_limit_N,
            uncertainty=sim.uncertainty,
            grasp=sim.grasp,
        )


def _plain(value: Any) -> Any:
    """Reduce a diagnostic value to JSON data (None for NaN); None if not representable."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if hasattr(value, "item") and getattr(value, "size", 1) == 1 and callable(value.item):
        return _plain(value.item())
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, (list, tuple)) and len(value) <= 16:
        return [_plain(v) for v in value]
    if isinstance(value, dict) and len(value) <= 16:
        return {str(k): _plain(v) for k, v in value.items()}
    return None


def _flat(d: dict, prefix: str = "") -> dict:
    """A nested mapping as one level, keys joined by dots."""
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, name + "."))
        else:
            out[name] = v
    return out


def result_to_dict(result: Any) -> dict:
    """An EpisodeResult-like object (dataclass, mapping or attributes) as plain data."""
    if hasattr(result, "to_dict") and callable(result.to_dict):
        raw = result.to_dict()
    elif isinstance(result, dict):
        raw = dict(result)
    elif dataclasses.is_dataclass(result):
        raw = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
    else:
        raw = {k: v for k, v in vars(result).items() if not k.startswith("_")}
    nested = raw.pop("diagnostics", None)
    if isinstance(nested, dict):  # a row's diag holds scalars: {"draw": {"mu": 1}} -> "draw.mu"
        raw.update(_flat(nested))
    out = {}
    for k, v in raw.items():
        if k in ("params", "wall_s", "worker", "seed", *PARAM_NAMES):
            continue  # the study records these itself
        p = _plain(v)
        if p is not None or v is None:
            out[k] = p
    success = raw.get("success")
    out["success"] = bool(success) if isinstance(success, (bool, int)) else False
    out["reason"] = str(raw.get("reason", "inserted" if out["success"] else "failed"))
    return out


def burn_cpu(seconds: float) -> None:
    """Busy-wait ``seconds`` of CPU time (not sleep: emulates a compute-bound simulator)."""
    if seconds <= 0:
        return
    end = time.process_time() + seconds
    x = 0.0
    while time.process_time() < end:
        for _ in range(2000):
            x = x * 0.5 + 1.0


class SurrogateBackend:
    """The analytic surrogate of ``pih_drake.sim.surrogate`` (success or not; no physics)."""

    def __init__(self, spec: SimSpec):
        from pih_drake.sim.surrogate import SurrogateSimulator as Model

        self.spec = spec
        self.model = Model(sigma_mm=spec.sigma_mm, max_mm=spec.max_mm)

    def run(self, params: ActionParams, seed: int, record: str | None = None) -> dict:
        import numpy as np

        burn_cpu(self.spec.cost_s)
        success = self.model.simulate(params, seed)
        # the perturbation the surrogate drew for this seed (same generator call)
        u, v = self.model.sample_perturbation(np.random.default_rng(seed), 1)[0]
        return {
            "success": bool(success),
            "reason": "inserted" if success else "missed",
            "perturbation_mm": [float(u), float(v)],
        }


class DrakeBackend:
    """``pih_drake.sim.runner.EpisodeRunner``, built once per process.

    The grasp perturbation is drawn here from the episode seed with the study's sigma and
    truncation (``pih_drake.sim.perturbation.sample_perturbation``; the runner's own draw is
    that of the default rule), so a study can change the perturbation without a new scenario.
    """

    def __init__(self, spec: SimSpec):
        from dataclasses import replace

        from pih_drake.cell.scenario import study_scenario
        from pih_drake.sim.decisive import DecisiveRunner  # lazily: only workers load pydrake
        from pih_drake.sim.settings import load_sim_settings

        self.spec = spec
        settings = load_sim_settings()
        if spec.force_limit_N is not None:
            settings = replace(settings, force_limit_N=spec.force_limit_N)
        if spec.uncertainty is not None:
            settings = replace(settings, uncertainty=spec.uncertainty)
        scenario = study_scenario(spec.scenario, spec.grasp)
        # decisive episodes run again at the reference's physics (settings.decisive)
        self.runner = DecisiveRunner(scenario, settings)

    def run(self, params: ActionParams, seed: int, record: str | None = None) -> dict:
        from pih_drake.sim.perturbation import GraspPerturbation, sample_perturbation

        if self.spec.sigma_mm > 0:
            pert = sample_perturbation(seed, self.spec.sigma_mm, self.spec.max_mm)
        else:
            pert = GraspPerturbation()
        return result_to_dict(self.runner.run(params, seed=seed, record=record, perturbation=pert))


def build_simulator(spec: SimSpec):
    """Build the backend of ``spec`` (once per worker process)."""
    if spec.backend == "drake":
        return DrakeBackend(spec)
    if spec.backend == "surrogate":
        return SurrogateBackend(spec)
    raise ValueError(f"simulator.backend must be drake or surrogate, got {spec.backend!r}")


def run_task(sim, task: dict) -> dict:
    """Run one task on a built simulator; never raises (errors are ``sim_error`` failures)."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        params = ActionParams(**task["params"])
        out = sim.run(params, int(task["seed"]), record=task.get("record"))
    except Exception as e:  # a broken episode must not stop the study
        msg = f"{type(e).__name__}: {e}".splitlines()[0][:300]
        out = {"success": False, "reason": "sim_error", "error": msg}
    out["wall_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.process_time() - c0  # < wall_s: the worker waited for a core
    out["worker"] = os.getpid()
    out["sample"] = task["sample"]
    return out
