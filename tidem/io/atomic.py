"""Atomic file output: write to a temporary file in the same folder, then rename, so
a reader (or a crash) never sees a half-written file.

A temporary is named ``.<name>.<pid>.<random><suffix>`` after the file it becomes and
the process writing it. A process killed while writing (SIGKILL, power cut) leaves its
temporary behind; :func:`remove_orphaned_temporaries` removes those whose writer is gone,
and never one a live process (another sweep on the same folder) is still writing."""
from __future__ import annotations

import contextlib
import errno
import os
import re
import tempfile
from pathlib import Path

TEMPORARY = re.compile(r"^\..+\.(\d+)\.[^.]+\.tmp(\.\w+)?$")


class OutputError(OSError):
    """An output that cannot be written (read-only folder, disk full), naming its path."""


def _writing_error(path: Path, err: OSError) -> OutputError:
    reason = {errno.ENOSPC: "no space left on the device", errno.EACCES: "permission denied",
              errno.EROFS: "read-only file system", errno.EDQUOT: "disk quota exceeded"}.get(
        err.errno, err.strerror or str(err))
    return OutputError(err.errno, f"cannot write {path}: {reason}; nothing of it was written")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp"):
    """Yield a temporary path beside `path`; on success it replaces `path` (mode 644),
    on an exception it is removed. suffix: the temporary name's ending (numpy's savez
    needs ".npz"). A failed write (disk full, no permission) raises OutputError naming
    `path`, and leaves `path` as it was."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=suffix)
    except OSError as err:
        raise _writing_error(path, err) from err
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(err, OSError) and not isinstance(err, OutputError) and err.errno is not None:
            raise _writing_error(path, err) from err
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write text to path atomically."""
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        fh.write(text)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_orphaned_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Remove the temporaries under `folder` (any depth) whose writing process is no longer
    alive; returns the paths removed."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for path in folder.rglob(".*.tmp*"):
        match = TEMPORARY.match(path.name)
        if match and path.is_file() and not _alive(int(match.group(1))):
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
                removed.append(path)
    return removed


def check_writable(folder: str | os.PathLike) -> None:
    """Raise OutputError naming `folder` (or the nearest existing folder above it) when
    outputs cannot be created there: before any computation, not at its first write."""
    folder = Path(folder)
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(errno.ENOTDIR, f"cannot write in {folder}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(errno.EACCES, f"cannot write in {folder}: {existing} is read-only for this user")
    try:
        fd, probe = tempfile.mkstemp(dir=existing, prefix=f".write-probe.{os.getpid()}.", suffix=".tmp")
    except OSError as err:
        raise OutputError(err.errno, f"cannot write in {folder}: {err.strerror}") from err
    os.close(fd)
    os.unlink(probe)
