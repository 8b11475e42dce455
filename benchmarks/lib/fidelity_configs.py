"""The simulator configurations of the fidelity benchmark, and how a log names them.

A configuration is ``{"sim": {SimSettings field: value}, "scenario": {dotted path: value}}``,
optionally with ``perturbation_max_mm`` (the per-axis bound of the grasp perturbation).
``CONVERGENCE`` names every configuration the convergence rows compare; each names its step,
margins, resolution hint and perturbation bound, so its outcomes do not move with the defaults.
A log names a configuration's episodes by a hash of its overrides and of the simulator's code
(``logged_name``): a code change starts a fresh log entry.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json

import yaml

from benchmarks.lib.fidelity_set import BENCHMARKS, SEED0


def parse_overrides(items: list[str]) -> dict:
    """``key=value`` strings as a dict (each value a YAML scalar, parsed safely)."""
    out = {}
    for it in items:
        if "=" not in it:
            raise SystemExit(f"override must be key=value, got {it!r}")
        k, v = it.split("=", 1)
        out[k.strip()] = yaml.safe_load(v)
    return out


def replace_path(obj, path: str, value):
    """A copy of dataclass ``obj`` with the field at dotted ``path`` set to ``value``."""
    head, _, rest = path.partition(".")
    if not dataclasses.is_dataclass(obj) or head not in {f.name for f in dataclasses.fields(obj)}:
        raise SystemExit(f"unknown scenario field {path!r}")
    if rest:
        value = replace_path(getattr(obj, head), rest, value)
    return dataclasses.replace(obj, **{head: value})


def resolve(conf: dict):
    """The (scenario, sim settings) of ``{"sim": {...}, "scenario": {dotted: value}}``, laid
    over the fixed model (the weld, nothing drawn): the model the fidelity set was made on.
    ``"model": "defaults"`` lays them over the defaults instead (the compliant grasp, every
    unknown drawn from the episode's seed)."""
    from pih_drake.cell.scenario import load_scenario
    from pih_drake.sim.runner import load_sim_settings
    from pih_drake.sim.settings import fixed_model

    sc, st = load_scenario(), load_sim_settings()
    if conf.get("model", "fixed") == "fixed":
        sc, st = fixed_model(sc, st)
    elif conf["model"] != "defaults":
        raise SystemExit(f"model must be fixed or defaults, got {conf['model']!r}")
    fields = {f.name for f in dataclasses.fields(st)}
    unknown = set(conf["sim"]) - fields
    if unknown:
        raise SystemExit(f"unknown SimSettings field {sorted(unknown)[0]!r}")
    st = dataclasses.replace(st, **conf["sim"])
    for path, v in conf["scenario"].items():
        sc = replace_path(sc, path, v)
    return sc, st


def build_runner(conf: dict):
    """An EpisodeRunner for ``{"sim": {...}, "scenario": {dotted: value}}`` overrides."""
    from pih_drake.sim.runner import EpisodeRunner

    return EpisodeRunner(*resolve(conf))


def is_the_default(conf: dict) -> bool:
    """Whether ``conf`` is the simulator's defaults: its scenario, its settings and its
    perturbation (the runner's own draw, checked on the set's first 200 seeds)."""
    from pih_drake.sim.perturbation import SIGMA_MM, sample_perturbation

    def effective(c: dict):
        sc, st = resolve(c)  # a step of None is the scenario's own
        return sc, dataclasses.replace(st, time_step_s=st.time_step_s or sc.sim.time_step_s)

    if effective(conf) != effective({"sim": {}, "scenario": {}}):
        return False
    bound = conf.get("perturbation_max_mm")
    seeds = range(SEED0, SEED0 + 200)
    return bound is None or all(
        sample_perturbation(k) == sample_perturbation(k, SIGMA_MM, bound) for k in seeds
    )


def conf_hash(conf: dict) -> str:
    """A short hash of a configuration (its JSON with sorted keys)."""
    return hashlib.sha256(json.dumps(conf, sort_keys=True).encode()).hexdigest()[:12]


def logged_name(name: str, code: str | None = None) -> str:
    """The converge log's name for the episodes of ``CONVERGENCE[name]`` run by this code
    (``code``: a ``code_hash()`` already computed)."""
    tag = code_hash() if code is None else code
    return f"{name}-{conf_hash(dict(CONVERGENCE[name], code=tag))}"


def code_hash() -> str:
    """Hash of the simulator's code and models: a results file is reused only by the same code."""
    root = BENCHMARKS.parent
    h = hashlib.sha256()
    code = [*(root / "pih_drake").glob("*.py")]
    for sub in SIMULATOR_PACKAGES:
        code += (root / "pih_drake" / sub).rglob("*.py")
    for f in sorted([*code, *(root / "models").rglob("*")]):
        if f.is_file():
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:12]


#: The subpackages an episode's outcome depends on (the study and learner layers do not).
SIMULATOR_PACKAGES = ("cell", "trajectory", "sim")


#: The paper's perturbation (each axis truncated at one sigma): the bound every convergence
#: config names, so that the rows do not move when the default perturbation does.
PAPER_BOUND_MM = 0.35


def contact_config(
    step_s: float, hint_m: float, margin_m: float = 0.0, compensation: str = "none"
) -> dict:
    """A configuration naming its step, both margins, the pipe's resolution hint and radius
    compensation, and the paper's perturbation bound: its outcomes do not move with the
    defaults."""
    return {
        "sim": {"time_step_s": step_s},
        "scenario": {
            "contact.pipe.margin_m": margin_m,
            "contact.fitting.margin_m": margin_m,
            "contact.pipe.radius_compensation": compensation,
            "contact.pipe.resolution_hint_m": hint_m,
        },
        "perturbation_max_mm": PAPER_BOUND_MM,
    }


#: The convergence configurations (the speed rules of the sim settings kept: the start
#: clearance, 0.5 mm, stays >= every margin here).
CONVERGENCE = {
    # the default: margin 0, 1 ms, the 0.5 mm hint
    "m0_1ms_res05": contact_config(0.001, 0.0005),
    # is the 0.5 mm mesh converged? the same at half its hint
    "m0_1ms_res025": contact_config(0.001, 0.00025),
    # and the 0.25 mm one? at half its hint again
    "m0_1ms_res0125": contact_config(0.001, 0.000125),
    # the step at the 0.25 mm mesh (0.5 ms: the reference)
    "m0_05ms_res025": contact_config(0.0005, 0.00025),
    # and the mesh at that step: half its hint again
    "m0_05ms_res0125": contact_config(0.0005, 0.000125),
    "m0_025ms_res025": contact_config(0.00025, 0.00025),
    # is the 1 ms step converged? the default at half its step
    "m0_05ms_res05": contact_config(0.0005, 0.0005),
    # the 1 mm hint (the default before the 0.5 mm one), and its step row
    "m0_1ms": contact_config(0.001, 0.001),
    "m0_05ms": contact_config(0.0005, 0.001),
    # a cheaper candidate: the 1 mm hint with the cylinder's radius compensated for its
    # tessellation (the 38-gon's mean width made the pipe's diameter)
    "m0_1ms_mw": contact_config(0.001, 0.001, compensation="mean_width"),
    # the contact of the first releases (0.1 mm margins, 2 ms, the 1 mm hint)
    "m01_2ms": contact_config(0.002, 0.001, margin_m=1e-4),
    # why the step is 1 ms at margin 0: the same at 2 ms, at both hints
    "m0_2ms_res05": contact_config(0.002, 0.0005),
    "m0_2ms": contact_config(0.002, 0.001),
    # a cheaper candidate: a margin of one step of travel at 2 ms (0.02 mm)
    "m002_2ms_res05": contact_config(0.002, 0.0005, margin_m=2e-5),
}
#: The reference: margin 0 at 0.5 ms with the 0.25 mm resolution hint, the coarsest step and
#: mesh whose halving no longer changes the answers on today's set (0.5 ms against 0.25 ms at 0.25 mm, 0.25 mm against
#: 0.125 mm at 1 ms and at 0.5 ms): docs/simulation.md, "At margin 0: convergence in the step
#: and the mesh". 2.9x the default's CPU per episode (``compare --timing-only``).
CONVERGED_REFERENCE = "m0_05ms_res025"
#: The simulator's default (margin 0 at 1 ms, the 0.5 mm hint), judged against the reference
#: by issue 23's thresholds (bench_fidelity's ``DEFAULT_THRESHOLDS``).
DEFAULT_CONFIG = "m0_1ms_res05"
#: The configuration the costs are measured against (the first releases' default).
COST_BASE = "m01_2ms"
#: The reference of ``reference`` and ``compare``: margin 0 at 0.5 ms, the 0.25 mm resolution
#: hint, the paper's perturbation (converged).
REFERENCE = CONVERGENCE[CONVERGED_REFERENCE]
#: The simulator's defaults, named (``compare`` times a candidate against it too).
DEFAULT = CONVERGENCE[DEFAULT_CONFIG]
#: The first releases' contact (0.1 mm margins, 2 ms) with the paper's perturbation:
#: "baseline" in the timings of ``compare``.
BASELINE = CONVERGENCE[COST_BASE]


def run_model(run) -> str:
    """``defaults`` for a committed run made on the defaults' model (its stored config draws
    the unknowns), else ``fixed`` (a run before them: the weld, nothing drawn)."""
    import yaml

    if not (run / "config.yaml").is_file():
        return "fixed"  # band-arms: a benchmark's log, made on the weld
    sim = (yaml.safe_load((run / "config.yaml").read_text()) or {}).get("simulator") or {}
    mode = (sim.get("uncertainty") or {}).get("mode", "nominal")
    return "defaults" if mode == "drawn" and sim.get("grasp") == "scenario" else "fixed"
