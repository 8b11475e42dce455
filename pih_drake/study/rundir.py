"""The run directory: everything a study writes, crash-safe.

Layout of ``runs/<name>-<UTC time>/``::

    config.yaml         the resolved config (all defaults filled in, batch size frozen)
    run.json            what was run: command lines, sessions with wall times, stage status,
                        provenance (code versions, resolved scenario and simulator settings)
    learn.jsonl         append-only sample log, one JSON object per simulation
    learn.ckpt          learner checkpoint (the learner's .npz + JSON state), replaced atomically
    resample.jsonl      ... naive.jsonl, bandwidth.jsonl: the other stages' sample logs
    samples.csv         learn.jsonl flattened for spreadsheets (written at the end)
    candidates.csv, resample.csv, progress.png, slices.png, report.md, replays/*.html

Crash safety: the sample logs are only ever appended to, one batch per ``write`` followed
by ``fsync``; a torn last line (the process was killed mid-write) is detected on reading
(it does not parse or has no newline) and cut off before appending again. Every other file
is written to a temporary file in the same folder, fsynced and renamed over the old one,
so it is either the old or the new version, never half of one.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

import yaml

from pih_drake.config import ConfigError, first_difference, load_yaml, short_repr
from pih_drake.files import (
    UnsafeFile,
    atomic_write_bytes,
    atomic_write_text,
    check_regular,
    inside,
    naming,
    open_lock,
    remove_dead_temporaries,
)
from pih_drake.learning.learner import learner_from_state, state_from_file, state_of, state_to_bytes
from pih_drake.study.config import (
    StudyConfig,
    check_writable_folder,
    config_from_data,
    dump,
    unknowns_over_defaults,
)
from pih_drake.study.rows import RowRules
from pih_drake.study.run_meta import TIME_FORMAT, log_stages, logs_of_other_kinds, read_meta
from pih_drake.study.samplelog import RunDirError, SampleLog, _json_safe


class RunDirBusy(ConfigError):
    """Another process is writing the run directory (exit code 2: nothing was done)."""


#: File descriptors of the run-directory locks this process holds (path -> fd), kept open
#: for the life of the process: the kernel releases a ``flock`` when its holder dies, so a
#: SIGKILL never leaves a stale lock.
_LOCKS: dict[str, int] = {}


#: Config fields a run may change during its life: how it executes, how far it goes
#: (``--iterations`` extends a finished run; ``learn.stop``, the rule that may end learning
#: earlier, never changes what is simulated, only where learning ends), how its candidates
#: are re-sampled (the ``resample`` command's options) and where it was written. Everything
#: else is the run's identity, remembered in run.json as ``config_sha256``.
MUTABLE_FIELDS = ("execution", "iterations", "learn", "resample", "output")


def config_identity(cfg: StudyConfig) -> dict:
    """The part of ``cfg`` a run may never change (plain JSON data)."""
    data = {k: v for k, v in dump(cfg).items() if k not in MUTABLE_FIELDS}
    return json.loads(json.dumps(_json_safe(data)))


def recorded_grasp(meta: dict | None) -> str:
    """``scenario`` when a run's provenance recorded a compliant grasp (a mapping), else
    ``weld`` (a welded cell, or a run from before provenance: the weld then)."""
    prov = (meta or {}).get("provenance")
    scenario = prov.get("scenario") if isinstance(prov, dict) else None
    gripper = scenario.get("gripper") if isinstance(scenario, dict) else None
    grasp = gripper.get("grasp") if isinstance(gripper, dict) else None
    return "scenario" if isinstance(grasp, dict) else "weld"


def model_phrases(sim, meta: dict | None = None) -> tuple[str | None, str | None]:
    """How a run's pipe is held and which unknowns it draws, one phrase each (None: not for
    this backend), from its ``simulator`` config; ``meta``, its run.json, names a scenario
    file's grasp."""
    recorded = recorded_grasp(meta) if meta is not None else None
    return sim.describe_grasp(recorded), sim.describe_unknowns()


def legacy_defaults(data: dict, meta: dict | None = None) -> dict:
    """A run's stored config (or identity) with what a field's absence meant when it ran.

    A run resolved before an option existed, or before its default changed, stored no value
    (or null) for it: it learned with the paper's fixed bandwidth, re-sampled the paper's
    fixed way (or, if sequential, raced every candidate from the first round in rounds of
    20), learned its whole ``iterations`` and drew its perturbation with rule
    ``per_axis_mm``; it drew nothing (``uncertainty: {mode: nominal}``) and simulated the
    welded grasp (``simulator.grasp: weld``) unless its run.json ``meta`` recorded a compliant
    one. Filling these in keeps an old run what it was, whatever today's defaults are.
    Changes ``data`` in place and returns it.
    """
    if isinstance(data.get("learner"), dict):
        data["learner"].setdefault("bandwidth_selection", "fixed")
    if isinstance(data.get("resample"), dict):
        data["resample"].setdefault("mode", "fixed")
        # every candidate raced from the first round, in rounds (and chunks) of 20
        data["resample"].setdefault("entry", "all")
        data["resample"].setdefault("batch", 20)
        data["resample"].setdefault("confirm_batch", None)
    data.setdefault("learn", {"stop": {"kind": "iterations"}})
    sim = data.get("simulator")
    pert = sim.get("perturbation") if isinstance(sim, dict) else None
    if isinstance(pert, dict) and pert.get("rule") is None:
        pert["rule"] = "per_axis_mm"  # the only rule before the field (then null) existed
    if isinstance(sim, dict):
        # before the real-cell defaults the default cell was welded and nothing was drawn
        # (null: the sim settings', nominal then); a scenario file's grasp then is the one
        # its run recorded (run.json's provenance), since its nulls meant the weld
        sim.setdefault("grasp", recorded_grasp(meta))
        if sim.get("uncertainty") is None:
            sim["uncertainty"] = {"mode": "nominal"}
    return data


def _as_read(identity: dict, meta: dict | None = None) -> dict:
    """A stored identity as the run's config is read now (:func:`legacy_defaults`)."""
    data = unknowns_over_defaults(legacy_defaults(json.loads(json.dumps(identity)), meta))
    return {k: v for k, v in data.items() if k not in MUTABLE_FIELDS}


def config_hash(identity: dict) -> str:
    """sha256 of the canonical JSON of a :func:`config_identity`."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _utcnow() -> str:
    return _dt.datetime.now(_dt.UTC).strftime(TIME_FORMAT)


def _check_entries(path: Path) -> None:
    """Refuse a run directory holding a link, or anything but regular files and folders.

    Checked when a run is opened, so that a planted link or FIFO stops the command before
    it does any work (the opens check again: :mod:`pih_drake.files`).
    """
    with os.scandir(path) as entries:
        for entry in entries:
            if entry.is_symlink():
                raise UnsafeFile(
                    f"{Path(entry.path)}: is a symbolic link; a run directory's files must be"
                    " regular files"
                )
            if not (entry.is_file(follow_symlinks=False) or entry.is_dir(follow_symlinks=False)):
                check_regular(Path(entry.path))  # says what it is


class RunDir:
    """A run directory (see the module docstring for its files)."""

    CONFIG = "config.yaml"
    META = "run.json"
    LOCK = ".lock"

    def __init__(self, path: Path, cfg: StudyConfig | None = None):
        self.path = Path(path)
        #: The run's config: with it every log row is checked against the run
        #: (:class:`pih_drake.study.rows.RowRules`); :meth:`open` and :meth:`create` set it.
        self.cfg = cfg
        #: Index of the session this process runs on the directory (``start_session``).
        self.current_session: int | None = None

    # --- creation and opening ----------------------------------------------------------
    @staticmethod
    def plan(cfg: StudyConfig, kind: str) -> Path:
        """The folder a new run of ``cfg`` would get, checked writable; nothing is created.

        Raises:
            ConfigError: the output folder exists already (for an explicit ``run_dir``) or
                cannot be written.
        """
        if cfg.output.run_dir is not None:
            path = Path(cfg.output.run_dir)
            if path.exists() and (not path.is_dir() or any(path.iterdir())):
                raise ConfigError(
                    f"output.run_dir: {path} exists and is not empty (use --resume to continue it)"
                )
            check_writable_folder(path, "output.run_dir")
            return path
        root = Path(cfg.output.root)
        check_writable_folder(root, "output.root")
        stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
        path = root / f"{cfg.name}-{kind}-{stamp}"
        k = 1
        while path.exists():
            k += 1
            path = root / f"{cfg.name}-{kind}-{stamp}-{k}"
        return path

    @classmethod
    def create(cls, path: Path, cfg: StudyConfig, kind: str, argv: list[str]) -> RunDir:
        """Create the folder and write the resolved config and run.json (atomically)."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        run = cls(path, cfg)
        run.lock()
        header = f"# Resolved config of a pih_drake {kind} run (python -m pih_drake.study).\n"
        atomic_write_text(path / cls.CONFIG, header + yaml.safe_dump(dump(cfg), sort_keys=False))
        from pih_drake.study.provenance import run_provenance

        meta = {
            "kind": kind,
            "created": _utcnow(),
            "python": sys.version.split()[0],
            "provenance": run_provenance(cfg),
            "sessions": [],
            "stages": {},
            "config_sha256": config_hash(config_identity(cfg)),
            "config_identity": config_identity(cfg),
        }
        run.write_meta(meta)
        return run

    @classmethod
    def open(cls, path: str | Path, accept_unverified: bool = False) -> tuple[RunDir, StudyConfig]:
        """Open an existing run directory, checking it as data from anyone.

        run.json is typed (:func:`pih_drake.study.run_meta.check_meta`, ``kind`` against the
        logs present), config.yaml against run.json's ``config_sha256`` (a run without it is
        refused unless ``accept_unverified``), and every row of the plain logs against the
        run (:class:`pih_drake.study.rows.RowRules`): a bad run is refused here, before a
        command writes anything.

        Raises:
            ConfigError: no such run directory, an invalid config.yaml or run.json, a link
                or non-regular file, an unverifiable config; RunDirError: a bad log row.
        """
        p = Path(path)
        if (
            not p.is_dir()
            or not os.path.lexists(p / cls.CONFIG)
            or not os.path.lexists(p / cls.META)
        ):
            raise ConfigError(
                f"{p} is not a pih_drake run directory (no {cls.CONFIG} and {cls.META})"
            )
        run = cls(p)
        _check_entries(p)
        meta = run.read_meta()
        data = load_yaml(p / cls.CONFIG)
        if not isinstance(data, dict):
            raise ConfigError(
                f"{p / cls.CONFIG}: the run's resolved config is empty or not a mapping"
            )
        cfg = config_from_data(legacy_defaults(data, meta), where=str(p / cls.CONFIG))
        if meta.get("config_sha256") is None and not accept_unverified:
            raise ConfigError(
                f"{p / cls.META}: no config_sha256, so {cls.CONFIG} cannot be checked against the"
                " config the run started with; --accept-unverified reads it anyway (a run"
                " written before the hash existed)"
            )
        run.check_config(cfg)
        foreign = logs_of_other_kinds(meta["kind"], sorted(os.listdir(p)))
        if foreign:
            raise ConfigError(
                f"{p / cls.META}: kind is {meta['kind']}, but the run holds {foreign[0]}"
                f" (a log a {meta['kind']} run does not write)"
            )
        run.cfg = cfg
        for stage in log_stages(meta["kind"]):  # a bad row stops here, before anything is written
            log = run.log(stage)
            if not log.exists:
                continue
            claimed = (meta["stages"].get(stage) or {}).get("samples") or 0
            if not log.read() and claimed:
                raise RunDirError(
                    f"{p / log.name}: holds no rows, but run.json's stages.{stage}.samples"
                    f" is {claimed}"
                )
        return run, cfg

    def check_config(self, cfg: StudyConfig) -> None:
        """Refuse a config.yaml edited since the run started (run.json's ``config_sha256``).

        A run written before the hash existed is not checked (:meth:`open` reads it only
        with ``accept_unverified``). A field that a later version
        added, absent from the run's stored identity and null in the config now (an option that
        is off), is no change, and neither is one that :func:`legacy_defaults` fills in with
        what its absence meant: runs keep working across upgrades.

        Raises:
            ConfigError: one line naming the first differing field.
        """
        meta = self.read_meta()
        stored = meta.get("config_sha256")
        identity = config_identity(cfg)
        if stored is None or config_hash(identity) == stored:
            return
        old = meta.get("config_identity")
        intact = isinstance(old, dict) and config_hash(old) == stored
        diff = first_difference(_as_read(old, meta), identity) if intact else None
        if intact and diff is None:
            return  # only fields added since, all null
        if diff is None or not intact:
            what = "its config"
        else:
            what = (
                f"{diff[0]} ({short_repr(diff[1])} when the run started, now {short_repr(diff[2])})"
            )
        raise ConfigError(
            f"{self.path / self.CONFIG}: {what} changed since the run started; a run keeps its"
            " config (start a new run to change it)"
        )

    # --- exclusive writer ----------------------------------------------------------------
    def lock(self) -> None:
        """Become the run directory's only writer (until this process exits).

        An exclusive ``fcntl.flock`` on ``.lock`` in the folder; the holder's pid is written
        into the file after locking, so a refused writer can name it.

        Raises:
            RunDirBusy: another process holds the lock.
        """
        key = str(self.path.resolve())
        if key in _LOCKS:
            return
        fd = open_lock(self.path / self.LOCK)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise RunDirBusy(
                f"{self.path} is being written by another process (pid {holder});"
                " wait for it to end, or stop it first"
            ) from None
        with naming(self.path / self.LOCK):
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _LOCKS[key] = fd
        self._remove_dead_temporaries()

    def _remove_dead_temporaries(self) -> None:
        """Remove the temporaries (``.NAME.PID.N.tmp``) a killed writer left behind.

        Called with the lock held: no other writer is at work here, and a temporary (a
        file, or an export's folder) is removed only when the process that named it is gone.
        """
        for folder in (self.path, self.path / "replays"):
            remove_dead_temporaries(folder)

    def unlock(self) -> None:
        """Release :meth:`lock` (a no-op if this process does not hold it)."""
        fd = _LOCKS.pop(str(self.path.resolve()), None)
        if fd is not None:
            os.close(fd)  # closing the last descriptor releases the flock

    # --- metadata ----------------------------------------------------------------------
    def read_meta(self) -> dict:
        """run.json, checked to be a JSON object with the fields every run has.

        Raises:
            ConfigError: run.json is unreadable, truncated or not a run's metadata.
        """
        p = self.path / self.META
        meta, _ = read_meta(p)
        replays = meta["stages"].get("replays", {})
        for k, name in enumerate(replays.get("files", ())):
            inside(self.path, name, f"{p}: stages.replays.files[{k}]")
        return meta

    def write_meta(self, meta: dict) -> None:
        atomic_write_text(self.path / self.META, json.dumps(_json_safe(meta), indent=2) + "\n")

    @property
    def kind(self) -> str:
        return self.read_meta()["kind"]

    def start_session(self, argv: list[str], workers: str) -> int:
        """Record a new session (the command now writing the run); returns its index.

        ``started_t`` is the Unix time: a session killed before :meth:`end_session` ends, for
        the wall-time accounting, at its last log row (``t``). ``code`` is the session's
        package, git, Drake and Python versions (``study.provenance``).
        """
        from pih_drake.study.provenance import code_provenance

        meta = self.read_meta()
        now = _dt.datetime.now(_dt.UTC)
        meta["sessions"].append(
            {
                "argv": list(argv),
                "started": now.strftime(TIME_FORMAT),
                "started_t": round(now.timestamp(), 3),
                "executor": workers,
                "wall_s": 0.0,
                "pid": os.getpid(),
                "code": code_provenance(),
            }
        )
        self.write_meta(meta)
        self.current_session = len(meta["sessions"]) - 1
        return self.current_session

    def end_session(self, index: int, wall_s: float, status: str) -> None:
        meta = self.read_meta()
        meta["sessions"][index].update({"ended": _utcnow(), "wall_s": wall_s, "status": status})
        self.write_meta(meta)

    def set_stage(self, stage: str, **info: Any) -> None:
        meta = self.read_meta()
        meta["stages"].setdefault(stage, {}).update(info)
        self.write_meta(meta)

    def stage(self, stage: str) -> dict:
        return self.read_meta()["stages"].get(stage, {})

    # --- files ---------------------------------------------------------------------------
    def log(self, stage: str) -> SampleLog:
        """A stage's sample log; its rows checked against the run when :attr:`cfg` is known."""
        rules = None
        if self.cfg is not None:
            rules = RowRules(stage, self.cfg, self.read_meta().get("config_sha256"))
        return SampleLog(self.path / f"{stage}.jsonl", rules)

    def checkpoint_path(self, stage: str) -> Path:
        return self.path / f"{stage}.ckpt"

    def write_checkpoint(self, stage: str, state: dict) -> None:
        """Save ``{"learner": ..., <JSON-able progress fields>}`` in the learner's own format
        (``pih_drake.learning.save_learner``: npz arrays + JSON, never a pickle)."""
        progress = {k: v for k, v in state.items() if k != "learner"}
        data = state_to_bytes(state_of(state["learner"]), extra=progress)
        atomic_write_bytes(self.checkpoint_path(stage), data)

    def read_checkpoint(self, stage: str) -> dict | None:
        """The checkpoint written by :meth:`write_checkpoint`, or ``None``.

        A file that is not such a checkpoint (truncated, empty, random bytes, a pickle of an
        earlier version: it is never unpickled) is ``None`` as well, said in one line on
        stderr: the run then replays its sample log from the start, which gives the same
        learner (the log is the truth, the checkpoint a shortcut).
        """
        p = self.checkpoint_path(stage)
        if not check_regular(p):
            return None
        try:
            state = state_from_file(p)
            progress = dict(state["meta"]["extra"])
            learner = learner_from_state(state)
            if not isinstance(progress.get("batches"), int) or not isinstance(
                progress.get("samples"), int
            ):
                raise ValueError("no progress fields")
        except Exception as e:  # noqa: BLE001 - any unreadable checkpoint means: replay the log
            print(
                f"note: {p} is not a readable checkpoint ({type(e).__name__});"
                f" replaying {stage}.jsonl instead",
                file=sys.stderr,
            )
            return None
        return {**progress, "learner": learner}

    def file(self, name: str) -> Path:
        """The path of run file ``name``, checked inside the run directory and not a link.

        Raises:
            UnsafeFile: ``name`` leads outside, or the file is a symbolic link (a write
                through it would land elsewhere).
        """
        return inside(self.path, name)


__all__ = ["RunDir", "RunDirBusy", "RunDirError", "SampleLog", "config_hash", "config_identity"]
