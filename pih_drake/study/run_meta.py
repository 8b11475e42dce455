"""run.json, typed by the schema layer (:mod:`pih_drake.config`) like every config.

run.json is read on every command that opens a run, and a run directory is data from
anyone, so it is validated as strictly as a config: ``kind`` one of the run kinds, sessions
and stages of the right types and ranges, ``config_sha256`` 64 hex digits, a replay file a
relative path (checked inside the run directory by :func:`pih_drake.files.inside`).
Top-level and session keys this version does not know (a newer version's provenance) are
kept in the file and not interpreted; everything it does interpret is checked.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pih_drake.config import ConfigError, between, from_dict

#: What a run directory holds, by kind: the stages it may record and the logs it may have.
KIND_STAGES = {
    "learn": ("learn", "resample", "replays", "report"),
    "naive": ("naive", "report"),
    "bandwidth": ("bandwidth", "report"),
}
#: Most sessions a run.json may list (a session is one command on the run).
MAX_SESSIONS = 10000

_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_COUNT = Annotated[int, between(0, 10**9)]
_SECONDS = Annotated[float, between(0, 1e12)]


@dataclass(frozen=True)
class Session:
    """One command that wrote the run."""

    argv: tuple[str, ...] = ()
    started: str = ""
    started_t: _SECONDS | None = None
    executor: str = ""
    wall_s: _SECONDS = 0.0
    pid: Annotated[int, between(0, 2**63, hi_open=True)] | None = None
    ended: str | None = None
    status: str | None = None


@dataclass(frozen=True)
class StageInfo:
    """A stage's status in run.json (``stages.<name>``)."""

    status: Literal["running", "partial", "done", "skipped"] = "running"
    samples: _COUNT | None = None
    total: _COUNT | None = None
    batches: _COUNT | None = None
    written: str | None = None
    why: str | None = None
    files: tuple[str, ...] = ()
    what: tuple[str, ...] = ()
    # learn: where and why learning stopped (``learn.stop``), and a user's ``--stop-now``
    stopped_at: _COUNT | None = None
    stop_reason: str | None = None
    user_stop: _COUNT | None = None
    # naive with ``naive.stop_after_failures``: the points closed before all repetitions
    closed: _COUNT | None = None


@dataclass(frozen=True)
class RunMeta:
    """The fields of run.json this version interprets."""

    kind: Literal["learn", "naive", "bandwidth"]
    sessions: tuple[Session, ...]
    stages: dict[Literal["learn", "naive", "resample", "bandwidth", "replays", "report"], StageInfo]
    created: str = ""
    python: str = ""
    config_sha256: str | None = None
    config_identity: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if len(self.sessions) > MAX_SESSIONS:
            raise ConfigError(
                f"sessions has {len(self.sessions)} entries, more than {MAX_SESSIONS}"
            )
        if self.config_sha256 is not None and not _HEX64.match(self.config_sha256):
            raise ConfigError(
                f"config_sha256 must be 64 hex digits, got {self.config_sha256[:70]!r}"
            )
        wrong = [s for s in self.stages if s not in KIND_STAGES[self.kind]]
        if wrong:
            raise ConfigError(
                f"stages.{wrong[0]} is not a stage of a {self.kind} run"
                f" (a {self.kind} run has {', '.join(KIND_STAGES[self.kind])})"
            )


_TOP = {f.name for f in dataclasses.fields(RunMeta)}
_SESSION = {f.name for f in dataclasses.fields(Session)}


def check_meta(meta: Any, where: Path) -> RunMeta:
    """run.json's data ``meta``, typed (unknown top-level and session keys are skipped).

    Raises:
        ConfigError: one line naming run.json and the field.
    """
    if not isinstance(meta, dict):
        raise ConfigError(f"{where}: not a pih_drake run.json (a JSON object)")
    known = {k: v for k, v in meta.items() if k in _TOP}
    if isinstance(known.get("sessions"), list):
        known["sessions"] = [
            {k: v for k, v in s.items() if k in _SESSION} if isinstance(s, dict) else s
            for s in known["sessions"]
        ]
    try:
        return from_dict(RunMeta, known)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None


def log_stages(kind: str) -> tuple[str, ...]:
    """The stages of a ``kind`` run that keep a sample log (``<stage>.jsonl``)."""
    return tuple(s for s in KIND_STAGES[kind] if s not in ("replays", "report"))


def logs_of_other_kinds(kind: str, names: list[str]) -> list[str]:
    """The log files among ``names`` (file names in the run) that a ``kind`` run cannot have."""
    stages = {s for k in KIND_STAGES for s in log_stages(k)} - set(log_stages(kind))
    return [
        name
        for name in names
        if name.endswith((".jsonl", ".jsonl.gz")) and name.split(".")[0] in stages
    ]


__all__ = [
    "KIND_STAGES",
    "RunMeta",
    "Session",
    "StageInfo",
    "check_meta",
    "log_stages",
    "logs_of_other_kinds",
]
