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
import math
import os
import sys
from pathlib import Path
from typing import Any

import yaml

from pih_drake.config import ConfigError, load_yaml, short_repr
from pih_drake.files import atomic_write_bytes, atomic_write_text, fsync_folder
from pih_drake.learning.learner import learner_from_state, state_from_file, state_of, state_to_bytes
from pih_drake.params import PARAM_NAMES
from pih_drake.study.config import StudyConfig, check_writable_folder, config_from_data, dump


class RunDirError(RuntimeError):
    """A run directory is missing, foreign or inconsistent."""


class RunDirBusy(ConfigError):
    """Another process is writing the run directory (exit code 2: nothing was done)."""


#: File descriptors of the run-directory locks this process holds (path -> fd), kept open
#: for the life of the process: the kernel releases a ``flock`` when its holder dies, so a
#: SIGKILL never leaves a stale lock.
_LOCKS: dict[str, int] = {}


def _json_safe(value: Any) -> Any:
    """Plain JSON data; NaN and infinities become null (JSON has none)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return _json_safe(value.item())
    return value


#: Integer fields of a logged row and their least value (when present; ``sample``, ``seed``
#: always are).
_ROW_INTS = {
    "sample": 0,
    "seed": 0,
    "index": 0,
    "rep": 0,
    "iteration": 1,
    "batch": 0,
    "batch_n": 1,
    "candidates": 0,
}


def row_problem(row: Any) -> str | None:
    """What is wrong with one logged row (types and ranges), or ``None``.

    A log is the truth a resumed run replays, so a row another program (or an editor) wrote
    wrongly is named instead of being half-believed (``"success": "yes"`` is not true).
    """
    if not isinstance(row, dict):
        return f"must be a JSON object, got {short_repr(row, 30)}"
    for key in ("sample", "seed", "success"):
        if key not in row:
            return f"{key} is missing"
    for key, lo in _ROW_INTS.items():
        if key in row:
            v = row[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                return f"{key} must be an integer >= {lo}, got {short_repr(v, 30)}"
    if row["seed"] >= 2**63:
        return f"seed must be in [0, 2**63), got {row['seed']}"
    if not isinstance(row["success"], bool):
        return f"success must be true or false, got {short_repr(row['success'], 30)}"
    if not isinstance(row.get("reason", ""), str):
        return f"reason must be a string, got {short_repr(row['reason'], 30)}"
    for key in PARAM_NAMES:
        v = row.get(key, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return f"{key} must be a number, got {short_repr(v, 30)}"
    return None


#: Largest decompressed size of an archived (``.jsonl.gz``) log: a run directory is data.
MAX_ARCHIVED_LOG_BYTES = 1 << 30


class SampleLog:
    """An append-only JSONL log of simulations, one object per line.

    An archived run (committed or mailed) may hold the log gzip-compressed instead,
    ``<stage>.jsonl.gz``: it reads the same, and refuses to be written (gunzip it first).

    Args:
        path: the ``.jsonl`` file (created on the first append).
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.gz = self.path.with_name(self.path.name + ".gz")

    @property
    def archived(self) -> bool:
        """Only the compressed ``.jsonl.gz`` exists."""
        return not self.path.exists() and self.gz.is_file()

    @property
    def name(self) -> str:
        """File name of the log as it is on disk (for links in reports)."""
        return self.gz.name if self.archived else self.path.name

    def _writable(self) -> None:
        if self.archived:
            raise RunDirError(
                f"{self.gz}: the log is compressed (an archived run); gunzip it to continue the run"
            )

    def _bytes(self) -> bytes:
        if not self.archived:
            return self.path.read_bytes()
        import gzip

        with gzip.open(self.gz, "rb") as f:
            try:
                data = f.read(MAX_ARCHIVED_LOG_BYTES + 1)
            except (OSError, EOFError) as e:
                raise RunDirError(f"{self.gz}: not a readable gzip file ({e})") from None
        if len(data) > MAX_ARCHIVED_LOG_BYTES:
            raise RunDirError(
                f"{self.gz}: decompresses to more than {MAX_ARCHIVED_LOG_BYTES} bytes"
            )
        return data

    def read(self, repair: bool = False) -> list[dict]:
        """All complete rows. A torn last line is ignored (and cut off if ``repair``).

        Raises:
            RunDirError: a line other than the last does not parse (the file was edited), or
                a row has a wrong type or value (:func:`row_problem`); names the line.
        """
        if not self.path.exists() and not self.archived:
            return []
        data = self._bytes()
        rows: list[dict] = []
        good_end = 0
        pos = 0
        while pos < len(data):
            nl = data.find(b"\n", pos)
            if nl < 0:  # no newline: torn write
                break
            line = data[pos:nl]
            try:
                row = json.loads(line.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError):
                if data.find(b"\n", nl + 1) >= 0:
                    raise RunDirError(
                        f"{self.path}: line {len(rows) + 1} is not valid JSON (file edited?)"
                    ) from None
                break
            problem = row_problem(row)
            if problem is not None:
                raise RunDirError(f"{self.path}: line {len(rows) + 1}: {problem}")
            rows.append(row)
            pos = nl + 1
            good_end = pos
        if repair and good_end < len(data) and not self.archived:
            print(
                f"note: {self.path}: cut off a torn last line ({len(data) - good_end} bytes,"
                " a write the process was killed in)",
                file=sys.stderr,
            )
            self.truncate_bytes(good_end)
        return rows

    def truncate_bytes(self, size: int) -> None:
        self._writable()
        with open(self.path, "r+b") as f:
            f.truncate(size)
            f.flush()
            os.fsync(f.fileno())

    def rewrite(self, rows: list[dict]) -> None:
        """Replace the log by ``rows`` atomically (used to drop an incomplete batch)."""
        self._writable()
        text = "".join(json.dumps(_json_safe(r), separators=(",", ":")) + "\n" for r in rows)
        atomic_write_text(self.path, text)

    def append(self, rows: list[dict]) -> None:
        """Append ``rows`` in one write and fsync them before returning."""
        if not rows:
            return
        self._writable()
        text = "".join(json.dumps(_json_safe(r), separators=(",", ":")) + "\n" for r in rows)
        new = not self.path.exists()
        with open(self.path, "ab") as f:
            f.write(text.encode())
            f.flush()
            os.fsync(f.fileno())
        if new:
            fsync_folder(self.path.parent)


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


def config_hash(identity: dict) -> str:
    """sha256 of the canonical JSON of a :func:`config_identity`."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def first_difference(old: Any, new: Any, where: str = "") -> tuple[str, Any, Any] | None:
    """The first dotted field (in ``old``'s order) where two config trees differ.

    Lists are compared whole (``learner.bandwidth``, not ``learner.bandwidth[0]``).
    """
    if isinstance(old, dict) and isinstance(new, dict):
        for k in [*old, *(k for k in new if k not in old)]:
            d = first_difference(old.get(k), new.get(k), f"{where}.{k}" if where else k)
            if d is not None:
                return d
        return None
    return None if old == new else (where, old, new)


def _utcnow() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


class RunDir:
    """A run directory (see the module docstring for its files)."""

    CONFIG = "config.yaml"
    META = "run.json"
    LOCK = ".lock"

    def __init__(self, path: Path):
        self.path = Path(path)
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
        run = cls(path)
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
    def open(cls, path: str | Path) -> tuple[RunDir, StudyConfig]:
        """Open an existing run directory and type-check its resolved config.

        Raises:
            ConfigError: no such run directory, or its config.yaml is invalid.
        """
        p = Path(path)
        if not (p / cls.CONFIG).is_file() or not (p / cls.META).is_file():
            raise ConfigError(
                f"{p} is not a pih_drake run directory (no {cls.CONFIG} and {cls.META})"
            )
        data = load_yaml(p / cls.CONFIG)
        if not isinstance(data, dict):
            raise ConfigError(
                f"{p / cls.CONFIG}: the run's resolved config is empty or not a mapping"
            )
        if isinstance(data, dict) and isinstance(data.get("learner"), dict):
            # runs resolved before the option existed learned with the paper's fixed bandwidth
            data["learner"].setdefault("bandwidth_selection", "fixed")
        if isinstance(data, dict) and isinstance(data.get("resample"), dict):
            # and re-sampled the paper's fixed way
            data["resample"].setdefault("mode", "fixed")
        # and learned their whole ``iterations`` (no stopping rule)
        data.setdefault("learn", {"stop": {"kind": "iterations"}})
        cfg = config_from_data(data, where=str(p / cls.CONFIG))
        run = cls(p)
        run.check_config(cfg)
        for log in sorted(p.glob("*.jsonl")):  # a bad row stops here, before anything is written
            SampleLog(log).read()
        return run, cfg

    def check_config(self, cfg: StudyConfig) -> None:
        """Refuse a config.yaml edited since the run started (run.json's ``config_sha256``).

        Runs written before the hash existed are not checked. A field that a later version
        added, absent from the run's stored identity and null in the config now (an option that
        is off), is no change: runs keep working across upgrades.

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
        diff = first_difference(old, identity) if isinstance(old, dict) else None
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
        fd = os.open(self.path / self.LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise RunDirBusy(
                f"{self.path} is being written by another process (pid {holder});"
                " wait for it to end, or stop it first"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _LOCKS[key] = fd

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
        try:
            meta = json.loads(p.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            reason = e.strerror if isinstance(e, OSError) else "not valid JSON (truncated?)"
            raise ConfigError(f"{p}: {reason}") from None
        ok = (
            isinstance(meta, dict)
            and isinstance(meta.get("kind"), str)
            and isinstance(meta.get("sessions"), list)
            and isinstance(meta.get("stages"), dict)
        )
        if not ok:
            raise ConfigError(f"{p}: not a pih_drake run.json (kind, sessions, stages missing)")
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
                "started": now.strftime("%Y-%m-%dT%H:%M:%SZ"),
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
        return SampleLog(self.path / f"{stage}.jsonl")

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
        if not p.exists():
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
        return self.path / name
