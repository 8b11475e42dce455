"""Atomic file writes: a file is either its old or its new version, never half of one.

Every file the package replaces (run directories, robot exports and logs, calibrated
scenarios, generated part models) is written here: to a temporary file in the same folder,
fsynced, renamed over the old one (``os.replace`` is atomic within a file system), and the
folder fsynced so that the rename itself survives a power cut. Temporary names start with a
dot and end in ``.tmp``; they carry the process id and a counter, so processes and threads
writing the same file at once never share one.
"""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Callable, Mapping
from pathlib import Path

#: What a file gets: its bytes, its text (UTF-8), or a function writing it to a given path.
Content = bytes | str | Callable[[Path], None]

_counter = itertools.count()
_counter_lock = threading.Lock()


def _temporary(path: Path) -> Path:
    with _counter_lock:
        n = next(_counter)
    return path.with_name(f".{path.name}.{os.getpid()}.{n}.tmp")


def _fsync_path(path: Path) -> None:
    """fsync a file or a folder by name (a folder that cannot be opened is skipped)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_temporary(tmp: Path, content: Content) -> None:
    if callable(content):
        content(tmp)
        _fsync_path(tmp)
        return
    data = content.encode() if isinstance(content, str) else content
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_files(files: Mapping[Path, Content]) -> None:
    """Write several files, each atomically; none is replaced until all are complete.

    A failure while writing any of them (a full disk, an exception in a writer function)
    leaves every one of them as it was, and no temporary file behind.

    Args:
        files: path -> its new content (bytes, text, or a function that writes the file at
            the path it is given: a temporary path beside the target).
    """
    tmps = {Path(p): _temporary(Path(p)) for p in files}
    try:
        for path, content in files.items():
            _write_temporary(tmps[Path(path)], content)
        for path, tmp in tmps.items():
            os.replace(tmp, path)
    finally:
        for tmp in tmps.values():
            tmp.unlink(missing_ok=True)
    for folder in {p.parent for p in tmps}:
        _fsync_path(folder)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: temporary file, fsync, rename, fsync folder."""
    atomic_write_files({Path(path): data})


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write_bytes`)."""
    atomic_write_files({Path(path): text})


def fsync_folder(path: Path) -> None:
    """fsync a folder (after creating a file in it), so the new entry survives a crash."""
    _fsync_path(Path(path))
