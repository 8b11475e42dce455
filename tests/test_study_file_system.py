"""A broken disk is one line naming the path and the cause, never a traceback or half a file.

The read-only and full file systems are real: a read-only bind mount and a small tmpfs,
made where the test may mount (root with CAP_SYS_ADMIN), skipped with the reason otherwise.
"""

import os
import shutil
import subprocess

import pytest
import test_study_reliability
from test_study_resume import INLINE
from test_study_untrusted import _err

from pih_drake.study.__main__ import main
from pih_drake.study.rundir import RunDir

finished_run = test_study_reliability.finished_run  # the small finished learn run (a fixture)


def _mount(*args) -> str | None:
    """Run ``mount args``; the reason it failed, or None."""
    if shutil.which("mount") is None:
        return "no mount command"
    done = subprocess.run(["mount", *map(str, args)], capture_output=True, text=True)
    return None if done.returncode == 0 else (done.stderr.strip() or "mount failed")


@pytest.fixture
def mounts():
    made = []

    def mount(*args, target):
        why = _mount(*args, target)
        if why is not None:
            pytest.skip(f"cannot mount here ({why}); needs root with CAP_SYS_ADMIN")
        made.append(target)
        return target

    yield mount
    for target in reversed(made):
        subprocess.run(["umount", "-l", str(target)], check=False)


def _the_error(err):
    """The one error line (other lines may be the run directory and notes)."""
    assert not any("Traceback" in line for line in err), err
    errors = [line for line in err if line.startswith("error:")]
    assert len(errors) == 1, err
    return errors[0]


def test_a_read_only_run_directory_is_one_line_naming_the_path(
    finished_run, tmp_path, mounts, capsys
):
    src = tmp_path / "src"
    shutil.copytree(finished_run, src)
    ro = tmp_path / "ro"
    ro.mkdir()
    mounts("--bind", src, target=ro)
    why = _mount("-o", "remount,bind,ro", ro)
    if why is not None:
        pytest.skip(f"cannot remount read-only ({why})")
    before = {p.name: p.read_bytes() for p in src.iterdir() if p.is_file()}
    for argv in (
        ["report", str(ro)],
        ["learn", "--resume", str(ro), "--iterations", "40", *INLINE],
    ):
        code, err = _err(capsys, argv)
        line = _the_error(err)
        assert code == 2 and f"{ro}/" in line and "Read-only file system (EROFS)" in line, err
    assert {p.name: p.read_bytes() for p in src.iterdir() if p.is_file()} == before


@pytest.mark.slow
def test_a_full_disk_during_learning_is_exit_1_and_the_run_resumes(
    finished_run, tmp_path, mounts, capsys
):
    disk = tmp_path / "disk"
    disk.mkdir()
    mounts("-t", "tmpfs", "-o", "size=8m", "tmpfs", target=disk)
    run = disk / "run"
    shutil.copytree(finished_run, run)
    with open(disk / "filler", "wb", buffering=0) as f:  # leave 24 kB: run.json, a few rows
        try:
            while True:
                f.write(b"\0" * 4096)

        except OSError:
            pass
    os.truncate(disk / "filler", max(0, (disk / "filler").stat().st_size - 24576))
    code, err = _err(capsys, ["learn", "--resume", str(run), "--iterations", "400", *INLINE])
    line = _the_error(err)
    assert code == 1 and "No space left on device (ENOSPC)" in line and str(disk) in line, err
    assert not [p.name for p in run.iterdir() if ".tmp" in p.name]  # no temporary left
    (disk / "filler").unlink()
    assert main(["learn", "--resume", str(run), "--iterations", "400", *INLINE]) == 0
    rows = RunDir(run).log("learn").read()
    assert [r["sample"] for r in rows] == list(range(400))  # nothing lost, nothing twice


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (
            ["export", "--params", "-0.3", "22", "0", "--export-dir", "/proc/pih_export"],
            "/proc/pih_export",
        ),
        (
            [
                "calibrate",
                "--hole-pose",
                "p[0.65,0,0.2,0,-1.5708,0]",
                "--scenario-out",
                "/proc/pih.yaml",
            ],
            "/proc/",
        ),
    ],
    ids=["export-proc", "calibrate-proc"],
)
@pytest.mark.slow
def test_a_target_in_the_proc_file_system_is_one_line(capsys, argv, needle):
    code, err = _err(capsys, argv)
    line = _the_error(err)
    assert code == 2 and needle in line, err


def test_a_file_below_a_file_is_one_line(tmp_path, capsys):
    (tmp_path / "plain").write_text("x")
    code, err = _err(
        capsys,
        ["export", "--params", "-0.3", "22", "0", "--export-dir", str(tmp_path / "plain" / "x")],
    )
    line = _the_error(err)
    assert code == 2 and "plain" in line, err
