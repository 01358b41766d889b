"""Files given by the user, before anything reads or writes them: limits, input checks, output folders, OS failures.

Inputs: a path must be a regular file (a FIFO would block, ``/dev/zero`` never ends, a folder is no recording)
no larger than :attr:`Limits.max_file_bytes`, and a text table no wider than :attr:`Limits.max_columns` — both
checked before the content is read. Outputs: an ``--out`` folder is checked before the work starts (a file in the
way, a read-only disk, no permission) and every OS failure of a write becomes one :class:`OutputError` message
naming the path, the cause and the fix (:func:`os_failure`).

The limits are environment variables, so large legitimate files can be read (see ``docs/methods.md``,
"Hostile inputs")::

    GAITMODELS_MAX_FILE_MB     largest input file, MB (default 512)
    GAITMODELS_MAX_COLUMNS     widest text table, columns (default 20000, ~6600 markers)
    GAITMODELS_C3D_MEMORY_MB   memory the C3D reader's child process may add, MB (default 1024)
    GAITMODELS_C3D_TIMEOUT_S   wall-clock limit of the C3D reader's child process, s (default 5 s + 0.5 s per MB)
"""

from __future__ import annotations

import errno
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from gaitmodels.errors import DataFormatError, InvalidParameterError, OutputError

__all__ = ["Limits", "limits", "check_input_file", "check_columns", "check_output_dir", "make_output_dir",
           "os_failure", "unwritable_reason"]


@dataclass(frozen=True)
class Limits:
    """Resource limits of the readers (see the module docstring for the environment variables)."""

    max_file_bytes: int = 512 * 2**20
    max_columns: int = 20_000
    c3d_memory_bytes: int = 1024 * 2**20
    c3d_timeout_s: float | None = None
    """None: 5 s + 0.5 s per MB of the file (ezc3d reads Gait.c3d, 0.4 MB, in 0.2 s)."""


_ENV = {  # field → (variable, unit factor, unit)
    "max_file_bytes": ("GAITMODELS_MAX_FILE_MB", 2**20, "MB"),
    "max_columns": ("GAITMODELS_MAX_COLUMNS", 1, "columns"),
    "c3d_memory_bytes": ("GAITMODELS_C3D_MEMORY_MB", 2**20, "MB"),
    "c3d_timeout_s": ("GAITMODELS_C3D_TIMEOUT_S", 1, "s"),
}


def limits() -> Limits:
    """The limits in force: the defaults, overridden by the environment variables (read at each call)."""
    given = {}
    for name, (var, factor, unit) in _ENV.items():
        text = os.environ.get(var)
        if text is None or not text.strip():
            continue
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not (value > 0 and value < 1e12):  # also refuses nan and inf
            raise InvalidParameterError(f"environment variable {var}={text!r} must be a positive number of {unit}")
        given[name] = float(value) if name == "c3d_timeout_s" else int(value * factor)
    return Limits(**given)


_KIND = ((stat.S_ISDIR, "a folder, not a file"), (stat.S_ISFIFO, "a FIFO (named pipe), not a regular file"),
         (stat.S_ISCHR, "a character device (like /dev/zero), not a regular file"),
         (stat.S_ISBLK, "a block device, not a regular file"), (stat.S_ISSOCK, "a socket, not a regular file"))


def check_input_file(path: str | Path, *, what: str = "recording") -> int:
    """Size in bytes of ``path`` after checking, without opening it, that it exists, is a regular file and is no
    larger than :attr:`Limits.max_file_bytes`; DataFormatError naming the file, what it is and the fix."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise DataFormatError(f"{path}: no such file; check the path") from None
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot look at the file ({exc.strerror or exc}); check the path") from exc
    for test, kind in _KIND:
        if test(st.st_mode):
            raise DataFormatError(f"{path}: is {kind}; give the {what} file itself")
    if not stat.S_ISREG(st.st_mode):
        raise DataFormatError(f"{path}: not a regular file; give the {what} file itself")
    cap = limits().max_file_bytes
    if st.st_size > cap:
        raise DataFormatError(
            f"{path}: {st.st_size / 2**20:,.0f} MB, larger than the {cap / 2**20:,.0f} MB limit for a {what} file "
            "(nothing was read); if the file is right, raise the limit with GAITMODELS_MAX_FILE_MB")
    return int(st.st_size)


def check_columns(n: int, *, path: Path, where: str) -> None:
    """DataFormatError when a text table has more than :attr:`Limits.max_columns` columns (checked on the header
    or the first row, before the table is parsed)."""
    cap = limits().max_columns
    if n > cap:
        raise DataFormatError(
            f"{path}: {n:,} columns in {where}, more than the {cap:,}-column limit (not parsed); a "
            "recording this wide is corrupt or not a recording — if it is right, raise GAITMODELS_MAX_COLUMNS")


_CAUSE = {
    errno.ENOSPC: "the disk is full; free space or choose another place",
    errno.EDQUOT: "the disk quota is exhausted; free space or choose another place",
    errno.EROFS: "the file system is read-only; choose a writable place",
    errno.EACCES: "permission denied; choose a place you may write to (or fix its permissions)",
    errno.EPERM: "operation not permitted here; choose a place you may write to",
    errno.ENOTDIR: "a part of the path is a file, not a folder; choose another path",
    errno.EEXIST: "a file is in the way (a folder is needed); remove it or choose another path",
    errno.EISDIR: "a folder is in the way (a file is needed); choose another path",
    errno.ENOENT: "a folder of the path does not exist and cannot be made here; choose another path",
    errno.EFBIG: "the file grew beyond the file-size limit of this system or file system; choose another place",
    errno.ENAMETOOLONG: "the name is too long for the file system; choose a shorter path",
}


def os_failure(exc: OSError, *, path: str | Path | None = None, action: str = "write",
               option: str | None = None) -> OutputError:
    """The one message of an OS failure on a user-given path: ``{option} {path}: cannot {action} ({cause}; fix)``."""
    where = path if path is not None else (exc.filename or "(unknown path)")
    cause = _CAUSE.get(exc.errno or -1, f"{exc.strerror or exc}; check the path and the disk")
    head = f"{option} {where}" if option else f"{where}"
    detail = f" ({exc.filename})" if exc.filename and path is not None and str(exc.filename) != str(path) else ""
    return OutputError(f"{head}: cannot {action}{detail}: {cause}")


def unwritable_reason(folder: Path) -> int | None:
    """errno (EROFS, ENOSPC, EACCES) telling why nothing can be created in the existing folder ``folder``, or
    None (less than 64 KiB free counts as a full disk)."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return None
    if st.f_flag & os.ST_RDONLY:
        return errno.EROFS
    if st.f_bavail * st.f_frsize < 64 * 1024:
        return errno.ENOSPC
    return None if os.access(folder, os.W_OK | os.X_OK) else errno.EACCES


def check_output_dir(path: str | Path, *, option: str = "--out") -> Path:
    """Check, creating nothing, that ``path`` is an existing writable folder or can be made as one (the nearest
    existing ancestor is a writable folder on a writable file system); OutputError otherwise."""
    path = Path(path)
    probe = path
    while not (probe.exists() or probe.is_symlink()) and probe != probe.parent:
        probe = probe.parent
    code = None
    if probe == path and path.exists() and not path.is_dir():
        code = errno.EEXIST
    elif probe.exists() and not probe.is_dir():
        code = errno.ENOTDIR
    elif probe.exists():
        code = unwritable_reason(probe)
    if code is not None:
        failing = path if probe == path else probe
        raise os_failure(OSError(code, os.strerror(code), str(failing)), path=path, action="write the output folder",
                         option=option)
    return path


def make_output_dir(path: str | Path, *, option: str = "--out") -> Path:
    """:func:`check_output_dir`, then create the folder (and its parents); any OS failure → OutputError."""
    path = check_output_dir(path, option=option)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise os_failure(exc, path=path, action="create the output folder", option=option) from exc
    return path
