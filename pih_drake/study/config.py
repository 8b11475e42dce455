"""The typed study configuration: a YAML file loaded strictly into frozen dataclasses.

A study config says everything a run depends on: the grid, the learner and its
representation, how many simulations, the seed, the simulator backend and perturbation,
how to execute (local processes or a Dask cluster) and where to write. A run is determined
by its resolved config (written into the run directory) and nothing else, so
``--resume RUN_DIR`` needs no other input.

Validation happens here, completely, before anything is written: every error is a
``ConfigError`` with one line naming the dotted field.
"""

from __future__ import annotations

import json
import re
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Literal

import numpy as np

from pih_drake.config import (
    ConfigError,
    apply_overrides,
    between,
    from_dict,
    integer,
    load_yaml,
    one_of,
    to_dict,
)
from pih_drake.learning import KERNEL_REPRESENTATIONS, PAPER_BANDWIDTH, REPRESENTATIONS
from pih_drake.learning.base import Z_95
from pih_drake.learning.history import ROLLING_WINDOW
from pih_drake.learning.racing import ENTRIES, RaceSettings
from pih_drake.learning.stopping import StopConfig
from pih_drake.params import PAPER_Y_MM, PARAM_NAMES, GridAxis, ParameterError, ParameterGrid
from pih_drake.resources import STUDIES_DIR
from pih_drake.sim.settings import load_sim_settings
from pih_drake.study.seeds import SEED_BOUND, SEED_RANGE_TEXT
from pih_drake.study.simulator_config import BackendConfig, PerturbationConfig, SurrogateConfig

PAPER_STUDY = STUDIES_DIR / "paper.yaml"
QUICK_STUDY = STUDIES_DIR / "quick.yaml"


def _require(cond: bool, message: str) -> None:
    if not cond:
        raise ConfigError(message)


#: One searched grid axis ``{name, lo, hi, steps}`` (``pih_drake.params.GridAxis``).
AxisConfig = GridAxis


@dataclass(frozen=True)
class GridConfig:
    """The discretised parameter space (default: the paper's 35 x 23 x 5 grid).

    A parameter that is an axis is searched; ``fixed`` holds the others (an axis replaces a
    fixed value of the same name).
    """

    axes: tuple[GridAxis, ...] = ParameterGrid.paper().axes
    fixed: dict[str, float] = field(default_factory=lambda: {"y_mm": PAPER_Y_MM})

    def build(self) -> ParameterGrid:
        return ParameterGrid(self.axes, self.fixed)


#: The representation names (``pih_drake.learning.REPRESENTATIONS``; ``naive`` is the sweep).
RepresentationName = Literal[tuple(REPRESENTATIONS)]


@dataclass(frozen=True)
class LearnerConfig:
    """The online learner (paper sections 3-4).

    Attributes:
        representation: ``kde`` (Nadaraya-Watson with CI, the paper's method), ``wilson``
            (Wilson score per point), ``naive`` (binomial mean, normal CI; the naive
            sweep), ``wilson_kde`` (kernel-weighted Wilson score interval, never
            zero-width) or ``adaptive`` (Wilson-KDE at ``adaptive_scales`` x the bandwidth,
            chosen per point by intersecting confidence intervals).
        bandwidth: KDE kernel standard deviations per grid axis, in the axis units
            (paper, equation 11: 0.20 mm, 0.93 deg, 8.18 deg); the start value when
            ``bandwidth_selection`` is ``online_cv``.
        bandwidth_selection: ``online_cv`` (leave-one-out CV on the learner's own
            outcomes after ``cv_first``, 2 ``cv_first``, 4 ``cv_first`` ... outcomes; kernel
            representations only) or ``fixed`` (the paper's method: ``bandwidth``
            throughout). ``null`` (default) takes what was measured best
            (docs/compare_learners.md): ``online_cv`` for ``kde`` with ``weighted``
            selection, ``fixed`` otherwise; the run's resolved config records the choice.
        cv_first: outcomes before the first online re-selection of the bandwidth.
        adaptive_scales: bandwidth multipliers of the ``adaptive`` representation,
            strictly increasing (default 0.5 and 1: it may only narrow the kernel).
        selection: ``weighted`` (the paper: a batch is a width-weighted draw without
            replacement) or ``batch_aware`` (each pick of a batch lowers the widths its
            outcome would lower before the next pick; for many parallel workers).
        z: confidence quantile of the intervals (``learning.base.Z_95``, 1.96 = 95 %).
        batch_size: outcomes per learner round (``ask(batch_size)``). ``null`` resolves to
            twice ``execution.workers`` when the run starts and is then frozen into the run's
            resolved config, so a resumed run asks exactly the same batches (whatever
            ``--workers`` it is resumed with). For a Dask cluster set ``execution.workers``
            to the cluster's total worker threads, or set the batch size.
        lookahead: 1 = keep the next batch queued while the current one runs (workers never
            idle between rounds; the learner chooses without the outcomes of the batch in
            flight), 0 = strictly ask, simulate, tell (the paper's loop for batch size 1).
        rolling_window: iterations of the rolling success rate (paper: 150,
            ``pih_drake.learning.history.ROLLING_WINDOW``).
        checkpoint_every: write the learner checkpoint every this many batches.
    """

    representation: RepresentationName = "kde"
    bandwidth: tuple[float, ...] = PAPER_BANDWIDTH
    bandwidth_selection: Literal["fixed", "online_cv"] | None = None
    cv_first: Annotated[int, between(10, 10**7)] = 500
    adaptive_scales: tuple[float, ...] = (0.5, 1.0)
    selection: Literal["weighted", "batch_aware"] = "weighted"
    z: Annotated[float, between(0, 10, lo_open=True)] = Z_95
    batch_size: Annotated[int | None, between(1, 10000, null=True)] = None
    lookahead: Annotated[int, one_of(0, 1)] = 1
    rolling_window: Annotated[int, between(1)] = ROLLING_WINDOW
    checkpoint_every: Annotated[int, between(1)] = 10

    def __post_init__(self) -> None:
        _require(
            all(b > 0 for b in self.bandwidth),
            f"learner.bandwidth values must be > 0, got {list(self.bandwidth)}",
        )
        sc = self.adaptive_scales
        _require(
            1 <= len(sc) <= 8
            and all(0 < v <= 100 for v in sc)
            and all(b > a for a, b in zip(sc, sc[1:])),
            "learner.adaptive_scales must be 1 to 8 strictly increasing values in (0, 100],"
            f" got {list(sc)}",
        )
        _require(
            self.selection == "weighted" or self.representation != "naive",
            "learner.selection batch_aware needs an elimination learner"
            " (learner.representation not naive)",
        )
        _require(
            self.selection == "weighted" or not self.online_cv,
            "learner.selection batch_aware works with learner.bandwidth_selection fixed only,"
            " got online_cv",
        )

    @property
    def resolved_bandwidth_selection(self) -> str:
        """``bandwidth_selection`` with ``null`` replaced by the measured best choice."""
        if self.bandwidth_selection is not None:
            return self.bandwidth_selection
        best = self.representation == "kde" and self.selection == "weighted"
        return "online_cv" if best else "fixed"

    @property
    def online_cv(self) -> bool:
        """Whether the bandwidth is re-selected online (kernel representations only)."""
        return (
            self.resolved_bandwidth_selection == "online_cv"
            and self.representation in KERNEL_REPRESENTATIONS
        )


#: ``learn.stop`` fields that are the race's settings, tied to ``resample`` (never set here).
STOP_TIED = {"target": "target", "candidates": "candidates"}


@dataclass(frozen=True)
class LearnConfig:
    """The learning stage beyond the learner: when it ends.

    Attributes:
        stop: the stopping rule (``pih_drake.learning.stopping``): ``stable`` (default)
            ends learning once the candidates the race would start with are settled,
            ``iterations`` learns the study's full ``iterations`` (the paper's fixed
            budget, bit for bit the runs before the rule). ``iterations`` caps both. Its
            ``target`` and ``candidates`` are ``resample.target`` and
            ``resample.candidates`` (the race the rule prepares), set there.
    """

    stop: StopConfig = field(default_factory=StopConfig)


_SCHEDULER_RE = re.compile(r"^(tcp|tls|inproc|ws|wss|ucx)://\S+$")


@dataclass(frozen=True)
class ExecutionConfig:
    """Where the episodes run.

    Attributes:
        executor: ``local`` (worker processes on this machine, each builds its simulator
            once), ``dask`` (an existing Dask distributed scheduler) or ``inline`` (in this
            process; debugging).
        workers: local worker processes (ignored by dask and inline).
        scheduler: Dask scheduler address, e.g. ``tcp://10.0.0.5:8786`` (executor dask).
        batch_per_worker, min_batch: the resample and bandwidth stages' episodes per executor
            call (:meth:`independent_batch`); a killed run loses at most one call's episodes.
            They never change a result: those episodes are keyed, not ordered.
    """

    executor: Literal["local", "dask", "inline"] = "local"
    workers: Annotated[int, between(1, 256)] = 1
    scheduler: str | None = None
    batch_per_worker: Annotated[int, between(1, 1000)] = 4
    min_batch: Annotated[int, between(1, 100000)] = 8

    def independent_batch(self, workers: int) -> int:
        """Episodes per executor call of the resample and bandwidth stages (each call's rows
        are logged before the next starts): ``batch_per_worker`` per worker, at least
        ``min_batch``."""
        return max(self.min_batch, self.batch_per_worker * int(workers))

    def __post_init__(self) -> None:
        if self.executor == "dask":
            _require(
                self.scheduler is not None,
                "execution.scheduler is required with executor dask (e.g. tcp://HOST:8786)",
            )
        if self.scheduler is not None:
            _require(
                bool(_SCHEDULER_RE.match(self.scheduler)),
                f"execution.scheduler must look like tcp://HOST:PORT, got {self.scheduler!r}",
            )


@dataclass(frozen=True)
class NaiveConfig:
    """Naive sampling baseline: every grid point (or ``points``) ``repeats`` times.

    ``slices`` keeps only the points whose value on a grid axis is one of those listed, e.g.
    ``{phi_deg: [0.0, 11.25]}`` for the paper's Figure 5 slices (with ``points``: both apply).

    Attributes:
        stop_after_failures: close a point at its K-th failure (no more episodes there). The
            sweep stays repetition-major (round r runs repetition r of every point still
            open) with the full map's seeds, so each episode is the full map's episode of
            that (point, repetition). A point's membership of a contour that allows fewer
            than K failures in ``repeats`` is then exact (K = 2 with 20 repeats: the 99 %
            contour, 20 of 20, and the 95 % contour, 19 of 20); a closed point's rate is a
            coarse estimate from its fewer episodes. null: every point ``repeats`` times.
    """

    repeats: Annotated[int, between(1, 100000)] = 100
    points: tuple[int, ...] | None = None
    slices: dict[str, tuple[float, ...]] | None = None
    batch_size: Annotated[int, between(1, 100000)] = 64
    stop_after_failures: Annotated[int | None, integer(1, null=True)] = None


@dataclass(frozen=True)
class ResampleConfig:
    """Re-sampling of the best separated candidates.

    ``mode: sequential`` (the default, ``pih_drake.learning.racing``): rounds of ``batch``
    episodes drop candidates that are decisively behind the best, and the leader is certified
    on fresh episodes once its success rate's lower bound can reach ``target``; at most
    ``max_per_candidate`` episodes each. ``mode: fixed``: the paper's ``candidates x
    repeats`` (10 x 500).

    ``entry: lazy`` (the default) screens one candidate at a time with ``batch`` episodes
    and confirms it in chunks of ``confirm_batch``; ``all`` races every candidate from the
    first round (the runs before lazy entry; ``confirm_batch`` unused). The defaults,
    lazy with screens of 10 and chunks of 8, are the cheapest measured on the committed
    paper study's log (``python -m benchmarks.bench_race``: 484 episodes, 868 as run).
    """

    candidates: Annotated[int, between(1, 1000)] = 10
    mode: Literal["sequential", "fixed"] = "sequential"
    repeats: Annotated[int, between(0, 100000)] = 500
    target: Annotated[float, between(0.5, 0.9999)] = RaceSettings.target
    confidence: Annotated[float, between(0.5, 0.9999)] = RaceSettings.confidence
    max_per_candidate: Annotated[int, between(1, 100000)] = RaceSettings.max_per_candidate
    batch: Annotated[int, between(1, 10000)] = 10
    attempts: Annotated[int, between(1, 100)] = RaceSettings.attempts
    entry: Literal[ENTRIES] = "lazy"
    confirm_batch: Annotated[int | None, between(1, 10000, null=True)] = 8

    def race(self) -> RaceSettings:
        """The sequential procedure's settings."""
        return RaceSettings(
            self.target,
            self.confidence,
            self.max_per_candidate,
            self.batch,
            self.attempts,
            self.entry,
            self.confirm_batch,
        )


@dataclass(frozen=True)
class BandwidthConfig:
    """Cross-validated bandwidth from uniformly drawn samples (paper: 5 x 5000)."""

    repetitions: Annotated[int, between(1, 100)] = 5
    samples: Annotated[int, between(10, 1000000)] = 5000


@dataclass(frozen=True)
class ReportConfig:
    """What the end of a run produces besides the tables."""

    replays: bool = True
    bad_points: Annotated[int, between(0, 20)] = 3


@dataclass(frozen=True)
class OutputConfig:
    """Where runs go: ``root/<name>-<UTC timestamp>`` unless ``run_dir`` is given."""

    root: str = "runs"
    run_dir: str | None = None


@dataclass(frozen=True)
class StudyConfig:
    """A whole study. See ``studies/paper.yaml`` for an annotated example."""

    name: str = "study"
    seed: Annotated[int, between(0, SEED_BOUND, hi_open=True, text=SEED_RANGE_TEXT)] = 0
    iterations: Annotated[int, between(1, 10**8)] = 3000
    grid: GridConfig = field(default_factory=GridConfig)
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    learn: LearnConfig = field(default_factory=LearnConfig)
    simulator: BackendConfig = field(default_factory=BackendConfig)
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    naive: NaiveConfig = field(default_factory=NaiveConfig)
    resample: ResampleConfig = field(default_factory=ResampleConfig)
    bandwidth: BandwidthConfig = field(default_factory=BandwidthConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    output: OutputConfig = field(default_factory=OutputConfig)

    def __post_init__(self) -> None:
        _require(
            bool(re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", self.name)),
            f"name must be 1-64 characters of A-Z a-z 0-9 _ . -, got {self.name!r}",
        )


def _check_grid(cfg: StudyConfig) -> ParameterGrid:
    try:
        grid = cfg.grid.build()
    except ParameterError as e:
        raise ConfigError(f"grid: {e}") from None
    dims = len(grid.axes)
    if len(cfg.learner.bandwidth) != dims:
        raise ConfigError(
            f"learner.bandwidth must have {dims} values (one per grid axis {', '.join(grid.names)}),"
            f" got {len(cfg.learner.bandwidth)}"
        )
    if cfg.learner.batch_size is not None and cfg.learner.batch_size > len(grid):
        raise ConfigError(
            f"learner.batch_size must be at most the {len(grid)} grid points, got"
            f" {cfg.learner.batch_size}"
        )
    if cfg.naive.points is not None:
        for i, p in enumerate(cfg.naive.points):
            _require(
                0 <= p < len(grid), f"naive.points[{i}] must be in [0, {len(grid) - 1}], got {p}"
            )
    for name, values in (cfg.naive.slices or {}).items():
        _require(
            name in grid.names,
            f"naive.slices: {name!r} must be a grid axis ({', '.join(grid.names)})",
        )
        axis = grid.axes[grid.names.index(name)]
        on_axis = _matches(axis, values, axis.values).any(axis=0)
        for v, ok in zip(values, on_axis):
            _require(
                bool(ok),
                f"naive.slices.{name} must hold grid values of {name} ({axis.lo:g} to {axis.hi:g}"
                f" in {axis.steps} steps), got {v:g}",
            )
    if not len(naive_points(grid, cfg.naive)):
        raise ConfigError("naive: points and slices leave no grid point to sample")
    return grid


def _matches(axis: GridAxis, values, col: np.ndarray) -> np.ndarray:
    """(len(col), len(values)) bool: which of ``col`` equal which slice value on ``axis``."""
    tol = max(1e-6 * axis.step, 1e-9)
    return np.isclose(col[:, None], np.asarray(values, float)[None, :], rtol=0.0, atol=tol)


def naive_points(grid: ParameterGrid, naive: NaiveConfig) -> np.ndarray:
    """Grid indices a naive sweep samples: ``naive.points`` (default all) within ``slices``."""
    idx = np.arange(len(grid)) if naive.points is None else np.asarray(naive.points, int)
    for name, values in (naive.slices or {}).items():
        axis = grid.axes[grid.names.index(name)]
        idx = idx[_matches(axis, values, grid.points[idx, grid.names.index(name)]).any(axis=1)]
    return idx


def _check_scenario(cfg: StudyConfig) -> None:
    if cfg.simulator.scenario is None:
        return
    from pih_drake.cell.scenario import load_scenario

    path = Path(cfg.simulator.scenario)
    if not path.is_file():
        raise ConfigError(f"simulator.scenario: file not found: {path}")
    try:
        load_scenario(path)
    except ConfigError as e:
        raise ConfigError(f"simulator.scenario: {e}") from None


def check_writable_folder(path: Path, field_name: str) -> None:
    """Check that ``path`` is (or can be created as) a writable folder, writing nothing.

    Probes with a temporary file in the nearest existing ancestor (``os.access`` is no
    use when running as root).
    """
    p = path.absolute()
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"{field_name}: {probe} is not a folder, cannot write {p}")
    try:
        with tempfile.NamedTemporaryFile(dir=probe, prefix=".pih_probe_"):
            pass
    except OSError as e:
        raise ConfigError(f"{field_name}: folder {probe} is not writable ({e.strerror})") from None


def validate(cfg: StudyConfig) -> ParameterGrid:
    """Cross-field checks of a loaded config; returns the built grid.

    Raises:
        ConfigError: one line naming the field.
    """
    grid = _check_grid(cfg)
    _check_scenario(cfg)
    return grid


def study_path(name_or_path: str | Path | None) -> Path:
    """The study file: a path, or the name of a study shipped in ``studies/`` (``quick``).

    ``None`` is the paper's study. A name that is neither an existing file nor a shipped
    study is returned as a path (loading it then fails with "config file not found").
    """
    if name_or_path is None:
        return PAPER_STUDY
    p = Path(name_or_path)
    shipped = STUDIES_DIR / f"{p.name}.yaml"
    if not p.is_file() and p.name == str(name_or_path) and not p.suffix and shipped.is_file():
        return shipped
    return p


def load_study(path: str | Path | None = None, overrides: dict | None = None) -> StudyConfig:
    """Load a study YAML (default ``studies/paper.yaml``) with dotted-path overrides.

    Args:
        path: the YAML file, or the name of a shipped study (``study_path``).
        overrides: ``{"execution.workers": 2, ...}`` applied to the raw data before typing,
            so an override is checked exactly like a value in the file.

    Raises:
        ConfigError: one line naming the file (if relevant) and the field.
    """
    p = study_path(path)
    data = load_yaml(p)
    if data is None:  # an empty file is a mistake, not "all defaults" (the paper's 3000 runs)
        raise ConfigError(
            f"{p}: the config file is empty (state what differs from the defaults, e.g."
            " 'name: mine'; without --config, learn runs the paper's study)"
        )
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: a study config must be a mapping, got {type(data).__name__}")
    data = apply_overrides(data, overrides or {})
    cfg = config_from_data(data, where=p.name)
    try:
        _untied_stop(data, cfg)
    except ConfigError as e:
        raise ConfigError(f"{p.name}: {e}") from None
    return cfg


def resolve(cfg: StudyConfig) -> StudyConfig:
    """Freeze the choices made at start: bandwidth selection, batch size, absolute paths,
    the perturbation's bound."""
    learner = replace(cfg.learner, bandwidth_selection=cfg.learner.resolved_bandwidth_selection)
    if learner.batch_size is None:
        size = len(cfg.grid.build())
        learner = replace(learner, batch_size=min(2 * cfg.execution.workers, size))
    sim = replace(cfg.simulator, perturbation=cfg.simulator.perturbation.resolved())
    if sim.scenario is not None:
        sim = replace(sim, scenario=str(Path(sim.scenario).resolve()))
    return replace(cfg, learner=learner, simulator=sim)


def config_from_data(data: dict, where: str = "config") -> StudyConfig:
    """Type and validate an already-parsed config (the resolved config of a run dir)."""
    try:
        cfg = tie_stop(from_dict(StudyConfig, unknowns_over_defaults(data)))
        validate(cfg)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    return cfg


def unknowns_over_defaults(data: dict) -> dict:
    """``data`` with a ``simulator.uncertainty`` mapping laid over the sim settings' (a study
    states what differs, ``{mode: nominal}``; null or absent: the sim settings' own). The
    resolved config holds every range."""
    sim = data.get("simulator") if isinstance(data, dict) else None
    if sim is None and isinstance(data, dict):
        sim = {}
    if not isinstance(sim, dict):
        return data
    unc = sim.get("uncertainty")
    if unc is None:
        unc = {}  # null: the sim settings' own, stored whole
    if not isinstance(unc, dict):
        return data
    base = json.loads(json.dumps(to_dict(load_sim_settings().uncertainty)))
    return {**data, "simulator": {**sim, "uncertainty": {**base, **unc}}}


def tie_stop(cfg: StudyConfig) -> StudyConfig:
    """``cfg`` with ``learn.stop``'s race settings taken from ``resample`` (``STOP_TIED``)."""
    tied = {k: getattr(cfg.resample, v) for k, v in STOP_TIED.items()}
    return replace(cfg, learn=replace(cfg.learn, stop=replace(cfg.learn.stop, **tied)))


def _untied_stop(data: dict, cfg: StudyConfig) -> None:
    """Refuse a study file whose tied ``learn.stop`` field differs from ``resample``'s (a
    resolved config, which holds both, loads)."""
    stop = (data.get("learn") or {}).get("stop") if isinstance(data.get("learn"), dict) else None
    for key, src in STOP_TIED.items():
        if isinstance(stop, dict) and key in stop and stop[key] != getattr(cfg.resample, src):
            raise ConfigError(
                f"learn.stop.{key} is resample.{src} (the race the rule prepares): set it there"
            )


def dump(cfg: StudyConfig) -> dict:
    return to_dict(cfg)


__all__ = [
    "PARAM_NAMES",
    "AxisConfig",
    "BandwidthConfig",
    "ConfigError",
    "ExecutionConfig",
    "GridConfig",
    "LearnConfig",
    "LearnerConfig",
    "NaiveConfig",
    "OutputConfig",
    "PerturbationConfig",
    "ReportConfig",
    "ResampleConfig",
    "BackendConfig",
    "StopConfig",
    "StudyConfig",
    "SurrogateConfig",
    "apply_overrides",
    "check_writable_folder",
    "config_from_data",
    "unknowns_over_defaults",
    "load_study",
    "resolve",
    "validate",
]
