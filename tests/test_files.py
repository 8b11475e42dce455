"""pih_drake.files: a replaced file is its old or its new version, never half of one."""

from pathlib import Path

import pytest

from pih_drake.files import atomic_write_bytes, atomic_write_files, atomic_write_text


def test_atomic_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "one")
    atomic_write_bytes(p, b"two")
    assert p.read_text() == "two"
    assert [f.name for f in tmp_path.iterdir()] == ["a.txt"]


def test_a_failing_writer_replaces_none_of_the_files(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.png"
    a.write_text("old a")
    b.write_text("old b")

    def broken(path: Path) -> None:
        path.write_text("half")
        raise RuntimeError("plot failed")

    with pytest.raises(RuntimeError, match="plot failed"):
        atomic_write_files({a: "new a", b: broken})
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert sorted(f.name for f in tmp_path.iterdir()) == ["a.txt", "b.png"]


def test_a_writer_function_gets_a_path_beside_the_target(tmp_path):
    seen = []

    def writer(path: Path) -> None:
        seen.append(path)
        path.write_bytes(b"\x89PNG")

    atomic_write_files({tmp_path / "plot.png": writer, tmp_path / "data.json": "{}"})
    assert seen[0].parent == tmp_path and seen[0].name.startswith(".plot.png.")
    assert (tmp_path / "plot.png").read_bytes() == b"\x89PNG"
    assert (tmp_path / "data.json").read_text() == "{}"
