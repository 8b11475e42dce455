"""Which code and which physics made a run: run.json's ``provenance``, and what report says of it.

Recorded when a run directory is created (``RunDir.create``):

- ``code``: the package version, the git commit of the source tree the package was imported
  from and whether tracked files differed from it (``dirty``; no ``git`` entry when the
  package is not a git checkout, e.g. installed from a wheel), the Drake version installed
  (``null`` without Drake) and the Python version. Every session of the run records its own
  ``code`` too, so a run resumed under other code says so.
- ``scenario`` and ``sim_settings``: the cell scenario as resolved for the study (the default
  cell with the study's scenario file laid over it, welded under ``simulator.grasp: weld``)
  and the simulator settings the Drake episodes use (with the study's
  ``simulator.uncertainty``), stored whole as plain data, each with the sha256 of its
  canonical JSON (``scenario_sha256``, ``sim_settings_sha256``) so two runs compare at a
  glance. With the surrogate backend they are the physics of the run's replays only.

A Drake run's episodes go on (``--resume``, ``resample``) only on the physics they ran with
(:func:`check_resumable`): a run whose recorded scenario or simulator settings differ from
what this installation resolves for it (a changed default cell among them), or that recorded
none, is refused in one line.

Runs created before provenance was recorded have none; ``report`` says so in one line. The
runs committed under docs/runs/ were given theirs afterwards from git history (the last
commit before each run's first session, its dirtiness unknown, the scenario and settings that
commit resolves); a ``recorded`` entry says so and ``report`` prints it.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import pih_drake
from pih_drake.config import ConfigError, first_difference, short_repr

#: The folder holding the ``pih_drake`` package: a git checkout when it has ``.git``.
SOURCE_ROOT = Path(pih_drake.__file__).resolve().parent.parent


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", "-C", str(SOURCE_ROOT), *args],
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout


def git_state() -> dict | None:
    """``{"commit", "dirty"}`` of the source tree, or ``None`` if it is no git checkout.

    Only a checkout whose top level is the package's own folder counts: a package installed
    into a virtual environment that happens to lie inside some repository has no commit.
    ``dirty``: tracked files differ from the commit (untracked files are not counted).
    """
    if not (SOURCE_ROOT / ".git").exists():
        return None
    top = _git("rev-parse", "--show-toplevel")
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    if top is None or commit is None or status is None:
        return None
    if Path(top.strip()).resolve() != SOURCE_ROOT:
        return None
    return {"commit": commit.strip(), "dirty": bool(status.strip())}


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def code_provenance() -> dict:
    """The package, git, Drake and Python versions of this process (Drake is not imported)."""
    code: dict = {"pih_drake": pih_drake.__version__}
    git = git_state()
    if git is not None:
        code["git"] = git
    code["drake"] = _version("drake")
    code["python"] = sys.version.split()[0]
    return code


def sha256_of(data) -> str:
    """sha256 of the canonical JSON (sorted keys, no spaces) of plain data."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def run_provenance(cfg) -> dict:
    """run.json's ``provenance`` of a new run of the study config ``cfg`` (plain JSON data)."""
    from pih_drake.cell.scenario import study_scenario
    from pih_drake.config import to_dict
    from pih_drake.sim import load_sim_settings

    sim = cfg.simulator
    scenario = json.loads(json.dumps(to_dict(study_scenario(sim.scenario, sim.grasp))))
    base = load_sim_settings()
    if sim.uncertainty is not None:  # the unknowns the episodes draw: the study's
        base = replace(base, uncertainty=sim.uncertainty)
    settings = json.loads(json.dumps(to_dict(base)))
    return {
        "code": code_provenance(),
        "scenario_file": cfg.simulator.scenario,
        "scenario": scenario,
        "scenario_sha256": sha256_of(scenario),
        "sim_settings": settings,
        "sim_settings_sha256": sha256_of(settings),
    }


def describe_code(code: dict) -> str:
    """``pih_drake 0.1.0, git 1a2b3c4d5e6f (dirty), Drake 1.51.1, Python 3.11.9``."""
    parts = [f"pih_drake {code.get('pih_drake', '?')}"]
    git = code.get("git")
    if git:
        state = {True: " (dirty)", None: " (dirty: not known)"}.get(git.get("dirty"), "")
        parts.append(f"git {git['commit'][:12]}{state}")
    else:
        parts.append("no git checkout")
    parts.append(f"Drake {code['drake']}" if code.get("drake") else "no Drake")
    parts.append(f"Python {code.get('python', '?')}")
    return ", ".join(parts)


#: What ``report`` says of a run that has no provenance.
NOT_RECORDED = "provenance: not recorded (the run was made before pih_drake recorded it)"


def describe(meta: dict) -> list[str]:
    """Lines on a run's provenance (run.json ``meta``): the code, the physics, and sessions
    that ran other code; ``[NOT_RECORDED]`` for a run from before it was recorded."""
    prov = meta.get("provenance")
    if not isinstance(prov, dict) or not isinstance(prov.get("code"), dict):
        return [NOT_RECORDED]
    scenario = prov.get("scenario_file")
    lines = [
        describe_code(prov["code"]),
        "scenario "
        + (Path(scenario).name if scenario else "the default cell")
        + f" (resolved, sha256 {prov.get('scenario_sha256', '?')[:12]}), simulator settings"
        + f" sha256 {prov.get('sim_settings_sha256', '?')[:12]} (both whole in run.json)",
    ]
    if isinstance(prov.get("recorded"), str):  # provenance written after the run, not by it
        lines.append(f"recorded {prov['recorded']}")
    first = describe_code(prov["code"])
    for i, s in enumerate(meta.get("sessions", [])):
        code = s.get("code")
        if isinstance(code, dict) and describe_code(code) != first:
            lines.append(f"session {i + 1} ran other code: {describe_code(code)}")
    return lines


def physics_changes(meta: dict, cfg) -> list[str]:
    """What differs between a run's recorded scenario and simulator settings and those this
    process would use for it (a resumed run then mixes two physics), each with its first
    differing field when the run recorded them whole; empty if nothing does or nothing was
    recorded."""
    prov = meta.get("provenance")
    if not isinstance(prov, dict):
        return []
    now = run_provenance(cfg)
    changes = []
    for what, key in (
        ("resolved scenario differs", "scenario"),
        ("simulator settings differ", "sim_settings"),
    ):
        sha = f"{key}_sha256"
        if prov.get(sha) == now[sha]:
            continue
        diff = (
            first_difference(prov.get(key), now[key]) if isinstance(prov.get(key), dict) else None
        )
        first = (
            f"; first {diff[0]}: {short_repr(diff[1])} then, now {short_repr(diff[2])}"
            if diff
            else ""
        )
        changes.append(
            f"the {what} from the run's (sha256 {str(prov.get(sha, '?'))[:12]} when it"
            f" started, now {now[sha][:12]}{first})"
        )
    return changes


def resume_refusal(meta: dict, cfg) -> str | None:
    """Why a Drake run's episodes cannot go on here on the physics they ran with, or None.

    A run keeps its physics as it keeps its config: continuing it with another scenario or
    other simulator settings (a changed default cell among them: ``simulator.scenario: null``
    is the default cell of the run's day) would mix two physics in one answer. With the
    surrogate backend the scenario is the replays' only, and nothing is refused.
    """
    if cfg.simulator.backend != "drake":
        return None
    prov = meta.get("provenance")
    if not isinstance(prov, dict) or "scenario_sha256" not in prov:
        return (
            "the run recorded no scenario and simulator settings (it predates provenance), so"
            " its physics cannot be checked"
        )
    changes = physics_changes(meta, cfg)
    return changes[0] if changes else None


def check_resumable(meta: dict, cfg, where: str) -> None:
    """Refuse to add episodes to a Drake run whose physics this installation does not repeat.

    Raises:
        ConfigError: one line, the reason (:func:`resume_refusal`).
    """
    why = resume_refusal(meta, cfg)
    if why is not None:
        raise ConfigError(
            f"{where}: {why}; a run keeps its physics (continue it with the pih_drake that"
            " started it, or start a new run)"
        )


__all__ = [
    "NOT_RECORDED",
    "code_provenance",
    "describe",
    "describe_code",
    "git_state",
    "check_resumable",
    "physics_changes",
    "resume_refusal",
    "run_provenance",
    "sha256_of",
]
