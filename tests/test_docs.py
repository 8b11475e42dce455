"""The documentation is self-contained: links resolve and no path of a particular machine."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [
    ROOT / "README.md",
    ROOT / "BENCHMARKS.md",
    ROOT / "investigations" / "README.md",
    *sorted((ROOT / "docs").rglob("*.md")),
]
#: [text](target) and ![alt](target); the target ends at whitespace or ")".
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _relative_links(md: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", md.read_text(), flags=re.S)  # code blocks are not links
    out = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # http:, mailto:, an anchor in the same page
        out.append(target.split("#")[0])
    return out


@pytest.mark.parametrize("md", DOCS, ids=[str(p.relative_to(ROOT)) for p in DOCS])
def test_every_relative_link_resolves(md):
    missing = [t for t in _relative_links(md) if not (md.parent / t).exists()]
    assert missing == [], f"{md.relative_to(ROOT)}: broken links {missing}"


def test_the_link_check_sees_links_and_skips_urls_and_code(tmp_path):
    md = tmp_path / "a.md"
    md.write_text("[x](b.md) ![p](img/c.png) [u](https://x.org) [s](#top)\n```\n[no](d.md)\n```\n")
    assert _relative_links(md) == ["b.md", "img/c.png"]


def test_no_committed_text_file_holds_a_path_of_this_machine():
    files = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    pattern = re.compile(r"(?<![\w.])/(?:work|root|home|tmp)/\w")
    found = []
    for name in files:
        p = ROOT / name
        if p.suffix in (".png", ".html", ".obj") or not p.is_file():
            continue
        if pattern.search(p.read_text(errors="replace")):
            found.append(name)
    assert found == []


# Commands the pages name: a module run with ``python -m``, a script run with ``python path``,
# a dotted ``pih_drake.x`` name, and the study and robot command lines, which must parse.
#: ``python -m`` modules from outside the repository that the pages name.
OUTSIDE_MODULES = {"pytest", "venv", "pip", "timeit"}


def _repository_modules() -> set[str]:
    files = subprocess.run(
        ["git", "ls-files", "*.py"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    mods = {f[:-3].replace("/", ".") for f in files}
    return mods | {m.removesuffix(".__init__") for m in mods}


def _commands(text: str) -> list[str]:
    """The command lines of a page: code blocks' lines and inline code spans."""
    blocks = re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S)
    lines = [ln for b in blocks for ln in b.replace("\\\n", " ").splitlines()]
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    return lines + re.findall(r"`([^`\n]+)`", prose.replace("\n", " "))


def _cli_lines(module: str) -> list[tuple[str, str]]:
    """(page, arguments) of every concrete ``python -m MODULE ...`` line (no placeholder such
    as RUN_DIR, N or ..., no shell substitution)."""
    out = []
    for md in DOCS:
        for line in _commands(md.read_text()):
            for m in re.finditer(rf"-m {re.escape(module)}(?![\w.])([^#|&;`]*)", line):
                args = m.group(1).strip()
                words = args.split()
                if "$" in args or any(re.fullmatch(r"[A-Z][A-Z_]*|\.\.\.?|\[.*", w) for w in words):
                    continue
                out.append((str(md.relative_to(ROOT)), args))
    return out


def test_every_python_m_names_a_module_of_the_repository():
    mods = _repository_modules()
    bad = []
    for md in DOCS:
        for line in _commands(md.read_text()):
            for m in re.findall(r"python3? -m ([A-Za-z_][\w.]*)", line):
                if m not in mods and m not in OUTSIDE_MODULES:
                    bad.append((str(md.relative_to(ROOT)), m))
    assert bad == []


def test_every_python_script_the_pages_run_is_committed():
    bad = []
    for md in DOCS:
        for line in _commands(md.read_text()):
            for p in re.findall(r"python3? ((?:[\w.-]+/)*[\w-]+\.py)\b", line):
                if not (ROOT / p).is_file():
                    bad.append((str(md.relative_to(ROOT)), p))
    assert bad == []


def test_every_dotted_pih_drake_name_starts_with_a_module():
    """``pih_drake.cell_models`` (a module before the layout moved) would fail here."""
    mods = _repository_modules()
    bad = []
    for md in DOCS:
        for name in set(re.findall(r"\bpih_drake(?:\.\w+)+", md.read_text())):
            if ".".join(name.split(".")[:2]) not in mods:
                bad.append((str(md.relative_to(ROOT)), name))
    assert bad == []


def _parses(parser, args: str) -> str | None:
    """None if ``args`` parse, else what argparse said."""
    import contextlib
    import io
    import shlex

    words = shlex.split(args)
    if len(words) == 1:  # a subcommand named in prose (``... robot run``): it must exist
        words.append("--help")
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            parser.parse_args(words)
    except SystemExit as e:
        return None if e.code == 0 else err.getvalue().strip().splitlines()[-1]
    return None


def test_the_documented_study_and_robot_command_lines_parse():
    import argparse

    from pih_drake.robot.__main__ import build_parser as robot_parser
    from pih_drake.robot.export import add_arguments
    from pih_drake.study.__main__ import build_parser as study_parser

    export = argparse.ArgumentParser()
    add_arguments(export)
    parsers = {
        "pih_drake.study": study_parser(),
        "pih_drake.robot": robot_parser(),
        "pih_drake.robot.export": export,
    }
    seen, bad = 0, []
    for module, parser in parsers.items():
        for page, args in _cli_lines(module):
            seen += 1
            if args and (why := _parses(parser, args)) is not None:
                bad.append((page, module, args, why))
    assert seen > 20 and bad == []
