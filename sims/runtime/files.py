"""Files of a study directory: content digests, regular files only, outputs published atomically.

- :func:`sha256_file` hashes a file's *content* (a policy, a spec, a result), refusing anything that
  is not a regular file without opening it for long: a FIFO or a device where a file should be
  would otherwise block the read forever.
- :func:`check_regular` is the same refusal for a path about to be read or replaced.
- :func:`staged_outputs` gives a private folder inside the study directory; the figures, reports
  and recordings written there are moved over their targets one by one with :func:`os.replace`
  when the block ends without an error. A process killed at any point therefore leaves each output
  either as it was or complete, never half written (a 0-byte figure, a recording without footer).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Final

from sims.errors import SimsError

__all__ = ["NotRegularFileError", "check_regular", "pid_alive", "sha256_file", "sha256_json", "staged_outputs"]


class NotRegularFileError(SimsError):
    """A directory, FIFO, socket or device stands where a regular file should be."""


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISLNK, "a symlink"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def check_regular(path: str | os.PathLike[str], *, what: str = "file") -> bool:
    """Whether ``path`` exists; refuse it when it is there but not a regular file (symlinks followed).

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for the message (``"result"``, ``"input"``).

    Raises
    ------
    NotRegularFileError
        Naming the path and what stands there.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    if not stat.S_ISREG(st.st_mode):
        raise NotRegularFileError(
            f"{path}: is {_kind(st.st_mode)}, not a regular {what} file; remove it or move it away"
        )
    return True


def sha256_file(path: str | os.PathLike[str], *, what: str = "file") -> str:
    """Hex SHA-256 of a regular file's content.

    The file is opened without blocking (``O_NONBLOCK``) and checked to be regular before a byte is
    read, so a FIFO in its place is refused at once instead of hanging.

    Raises
    ------
    NotRegularFileError
        If ``path`` is a directory, FIFO, socket or device.
    OSError
        If it cannot be read.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except IsADirectoryError:
        raise NotRegularFileError(f"{path}: is a directory, not a regular {what} file") from None
    mode = os.fstat(fd).st_mode  # before fdopen, which refuses a directory with a bare IsADirectoryError
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise NotRegularFileError(f"{path}: is {_kind(mode)}, not a regular {what} file; remove it or move it away")
    with os.fdopen(fd, "rb") as fh:
        h = hashlib.sha256()
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def sha256_json(obj: Any) -> str:
    """Hex SHA-256 of an object's canonical JSON (sorted keys, no spaces)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _publish(stage: Path, target: Path) -> None:
    """Move every file under ``stage`` to the same place under ``target`` (each with one ``os.replace``)."""
    for src in sorted(p for p in stage.rglob("*") if not p.is_dir()):
        dst = target / src.relative_to(stage)
        dst.parent.mkdir(parents=True, exist_ok=True)
        if dst.is_symlink() or (dst.exists() and not dst.is_file()):
            kind = "a symlink" if dst.is_symlink() else _kind(os.stat(dst).st_mode)
            raise NotRegularFileError(f"{dst}: is {kind}, not a regular file; remove it or move it away")
        os.replace(src, dst)
    for folder in {target, *(target / p.relative_to(stage) for p in stage.rglob("*") if p.is_dir())}:
        _fsync_dir(folder)


#: Name prefix of the staging folders.
_STAGE: Final = ".staging-"


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (ours or another user's)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_stages(target: Path) -> None:
    """Remove staging folders in ``target`` whose process is gone (killed before it could clean up)."""
    for folder in target.glob(f"{_STAGE}*"):
        pid = folder.name[len(_STAGE) :].split("-", 1)[0]
        if folder.is_dir() and not folder.is_symlink() and pid.isdigit() and not pid_alive(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)


@contextlib.contextmanager
def staged_outputs(target: str | os.PathLike[str]) -> Iterator[Path]:
    """A private folder in ``target`` whose files replace their namesakes in ``target`` atomically.

    Write the outputs (figures, reports, recordings) into the yielded folder; when the block ends
    without an exception each file is moved to the same relative place in ``target`` with
    :func:`os.replace` (atomic on one file system), and the folder is removed. On an exception
    (or a signal) nothing in ``target`` changes and the folder is removed.

    A folder left by a process that was killed (its pid is in the folder's name) is removed first.

    Yields
    ------
    Path
        ``target/.staging-<pid>-XXXX`` (hidden, unique per call).

    Raises
    ------
    NotRegularFileError
        If a directory or FIFO stands where an output goes (nothing of that output is moved).
    """
    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    _remove_stale_stages(target)
    stage = Path(tempfile.mkdtemp(dir=target, prefix=f"{_STAGE}{os.getpid()}-"))
    try:
        yield stage
        _publish(stage, target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
