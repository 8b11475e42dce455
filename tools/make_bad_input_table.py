"""Run every bad input of the table in docs/study.md and write what the commands answer.

    PYTHONPATH=. python tools/make_bad_input_table.py          # rewrite the table
    PYTHONPATH=. python tools/make_bad_input_table.py --check  # exit 1 if it is out of date

Each case runs ``python -m pih_drake.study``'s ``main`` in a scratch folder (a small
surrogate learn run is made once and copied for the cases that damage a run directory); the
table shows the input, the exit code and the line the command printed. The scratch folder,
pids and byte counts that vary are replaced by fixed words, so the table is reproducible.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "study.md"
BEGIN, END = "<!-- bad-input-table: begin -->", "<!-- bad-input-table: end -->"
FAST = ["--executor", "inline", "--no-progress"]

STUDY = {
    "name": "t",
    "seed": 3,
    "iterations": 24,
    "grid": {
        "axes": [
            {"name": "x_mm", "lo": -5, "hi": 5, "steps": 18},
            {"name": "theta_deg", "lo": 0, "hi": 30, "steps": 12},
            {"name": "phi_deg", "lo": 0, "hi": 45, "steps": 3},
        ]
    },
    "learner": {"bandwidth": [0.39, 1.82, 15.0], "batch_size": 4},
    "simulator": {"backend": "surrogate"},
    "execution": {"executor": "inline"},
    "resample": {"candidates": 3, "repeats": 5, "mode": "fixed"},
    "report": {"replays": False},
}

BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    + "iterations: *i\n"
)


def _edit_yaml(path: Path, change) -> None:
    data = yaml.safe_load(path.read_text())
    change(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def _success_yes(run: Path) -> None:
    lines = (run / "learn.jsonl").read_text().splitlines()
    lines[3] = re.sub(r'"success":(true|false)', '"success":"yes"', lines[3])
    (run / "learn.jsonl").write_text("\n".join(lines) + "\n")


def _append(path: Path, data: bytes) -> None:
    with open(path, "ab") as f:
        f.write(data)


#: (input as the table shows it, argv, damage done to a copy of the run or "lock" or None).
CASES = [
    ("`--config` a binary file", ["learn", "--config", "bin.yaml"], None),
    ("`--config` 20 000 nested `[`", ["learn", "--config", "deep.yaml"], None),
    ("`--config` a YAML alias bomb", ["learn", "--config", "bomb.yaml"], None),
    ("`--config` with a key twice", ["learn", "--config", "dup.yaml"], None),
    ("`--config` in Latin-1, not UTF-8", ["learn", "--config", "latin1.yaml"], None),
    ("`--config` of 2 MiB", ["learn", "--config", "big.yaml"], None),
    ("`naive --points ,`", ["naive", "--config", "study.yaml", "--points", ","], None),
    ("`replay --seed -1`", ["replay", "--params", "0", "0", "0", "--seed", "-1"], None),
    ("`replay --seed 2**63`", ["replay", "--params", "0", "0", "0", "--seed", str(2**63)], None),
    (
        "`replay --out` an existing folder",
        ["replay", "--params", "0", "0", "0", "--out", "folder"],
        None,
    ),
    (
        "`export --scenario` a binary file",
        ["export", "--params", "0", "0", "0", "--scenario", "bin.yaml", "--out", "exp"],
        None,
    ),
    ("`report` of a folder that is no run", ["report", "folder"], None),
    ("`learn --resume` while another process writes the run", ["learn", "--resume", "run"], "lock"),
    (
        "`learn --resume` after `seed` was edited in the run's config.yaml",
        ["learn", "--resume", "run", *FAST],
        lambda r: _edit_yaml(r / "config.yaml", lambda d: d.update(seed=4)),
    ),
    (
        "`report` after `learner.bandwidth` was edited in the run's config.yaml",
        ["report", "run"],
        lambda r: _edit_yaml(
            r / "config.yaml", lambda d: d["learner"].update(bandwidth=[0.5, 1.82, 15.0])
        ),
    ),
    (
        "`learn --resume` with run.json truncated",
        ["learn", "--resume", "run", *FAST],
        lambda r: (r / "run.json").write_bytes((r / "run.json").read_bytes()[:50]),
    ),
    (
        "`learn --resume` with the run's config.yaml empty",
        ["learn", "--resume", "run", *FAST],
        lambda r: (r / "config.yaml").write_text(""),
    ),
    (
        '`learn --resume` with `"success": "yes"` in line 4 of learn.jsonl',
        ["learn", "--resume", "run", *FAST],
        _success_yes,
    ),
    (
        "`learn --resume` with non-UTF-8 bytes after the last newline of learn.jsonl",
        ["learn", "--resume", "run", *FAST],
        lambda r: _append(r / "learn.jsonl", b'\xff\xfe{"sample":'),
    ),
    (
        "`learn --resume` with learn.ckpt arbitrary bytes (or truncated, empty, a pickle)",
        ["learn", "--resume", "run", *FAST],
        lambda r: (r / "learn.ckpt").write_bytes(bytes(range(256)) * 8),
    ),
]


def _scratch(tmp: Path) -> None:
    (tmp / "study.yaml").write_text(yaml.safe_dump(STUDY))
    (tmp / "bin.yaml").write_bytes(bytes(range(256)) * 4)
    (tmp / "deep.yaml").write_text("[" * 20000)
    (tmp / "bomb.yaml").write_text(BOMB)
    (tmp / "dup.yaml").write_text("seed: 1\niterations: 5\nseed: 2\n")
    (tmp / "latin1.yaml").write_bytes("name: café\n".encode("latin-1"))
    (tmp / "big.yaml").write_text("name: " + "x" * (2 << 20) + "\n")
    (tmp / "folder").mkdir()


def _run_main(argv: list[str]) -> tuple[int, list[str]]:
    from pih_drake.study.__main__ import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue().splitlines()


def _said(lines: list[str]) -> str:
    """The line that matters: the error, else the note, else the last line."""
    for prefix in ("error:", "note:"):
        for line in lines:
            if line.startswith(prefix):
                return line
    return lines[-1] if lines else ""


def _normal(text: str, tmp: Path) -> str:
    text = text.replace(str(tmp.resolve()) + "/", "").replace(str(tmp) + "/", "")
    text = re.sub(r"pid \d+", "pid PID", text)
    return text.replace("|", "\\|")


def rows() -> list[tuple[str, int, str]]:
    """Run every case; ``(input, exit code, message)`` each."""
    out = []
    with tempfile.TemporaryDirectory(prefix="pih_bad_") as t:
        tmp = Path(t)
        _scratch(tmp)
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            code, lines = _run_main(["learn", "--config", "study.yaml", "--out", "base", *FAST])
            assert code == 0, lines
            for what, argv, setup in CASES:
                holder = None
                if setup is not None:
                    shutil.rmtree(tmp / "run", ignore_errors=True)
                    shutil.copytree(tmp / "base", tmp / "run")
                    if setup == "lock":
                        holder = _hold_lock(tmp / "run")
                    else:
                        setup(tmp / "run")
                try:
                    code, lines = _run_main(argv)
                finally:
                    if holder is not None:
                        holder.stdin.close()
                        holder.wait()
                out.append((what, code, _normal(_said(lines), tmp)))
        finally:
            os.chdir(cwd)
    return out


def _hold_lock(run: Path) -> subprocess.Popen:
    """A process holding the run's writer lock until its stdin closes."""
    code = (
        "import sys; from pih_drake.study.rundir import RunDir;"
        f" RunDir({str(run)!r}).lock(); print('locked', flush=True); sys.stdin.read()"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    assert p.stdout.readline().strip() == b"locked"
    return p


def table(found: list[tuple[str, int, str]]) -> str:
    lines = ["| Input | Exit code | What the command says |", "|---|---|---|"]
    lines += [f"| {what} | {code} | `{msg}` |" for what, code, msg in found]
    return "\n".join(lines)


def main() -> int:
    text = DOC.read_text()
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    new = f"{head}{BEGIN}\n{table(rows())}\n{END}{tail}"
    if "--check" in sys.argv[1:]:
        if new != text:
            print(f"{DOC.name}: the bad-input table is out of date (run {Path(__file__).name})")
            return 1
        return 0
    DOC.write_text(new)
    print(f"wrote the bad-input table of {DOC.name} ({len(CASES)} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
