"""Write files atomically, and only where a file belongs.

:func:`atomic_path` writes to a temporary name in the same folder, then
renames it onto the destination: a reader never sees a half-written file,
and a crash or a bad input leaves no output behind. The rename would replace
whatever stands at the destination, so outputs go only to regular files or
new paths: :func:`check_output_file` and :func:`check_output_folder` refuse
a device, FIFO, socket, folder (or file, for folders) or a symbolic link to
one, and a parent path that is not a folder, before any work; the rename
checks again. A symbolic link to a regular file is written through (the
link's target is replaced).

Temporary names carry the writing host and process id
(``.NAME.HOST-PID.RANDOM.partSUFFIX``), so the next write of the same file
on the same host removes those left by a process that was killed (a writer
on another host sharing the folder is never judged by this host's pids). A
replaced file keeps its permission bits; a new one gets those of a plain
``open()``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import socket
import stat
import tempfile
from pathlib import Path

from . import interrupt
from .errors import CavisError, CavisFailure

#: errno values of a write that found no room: a full disk, a quota, a file size limit
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)

_KINDS = (
    (stat.S_ISREG, "a file"),
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode):
    for test, name in _KINDS:
        if test(mode):
            return name
    return "a special file"


def _umask():
    """The process's file-creation mask, read from /proc (setting and resetting it races with other threads)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o022


def _host():
    """This host's name as it goes into temporary names (no dots or dashes)."""
    return re.sub(r"[^A-Za-z0-9]", "", socket.gethostname()) or "host"


def _check_parents(path, what):
    """Refuse a path whose nearest existing ancestor is not a folder."""
    for parent in path.parents:
        try:
            mode = os.stat(parent).st_mode
        except FileNotFoundError:
            continue
        except NotADirectoryError:
            continue  # a deeper component is a file: the loop reaches it
        except OSError as exc:
            raise CavisError(f"{what} {str(path)!r}: cannot reach {str(parent)!r}: {exc.strerror}") from None
        if not stat.S_ISDIR(mode):
            raise CavisError(f"{what} {str(path)!r}: {str(parent)!r} is {_kind(mode)}, not a folder")
        return


def _existing_mode(path, what):
    """The mode of what ``path`` names (links followed), or None for a new path; refuses what cannot be an output.

    Raises
    ------
    CavisError
        A parent is not a folder, the path is a symbolic link to nothing,
        or ``stat`` fails.
    """
    _check_parents(path, what)
    try:
        return os.stat(path).st_mode
    except FileNotFoundError:
        if os.path.islink(path):
            raise CavisError(f"{what} {str(path)!r} is a symbolic link to nothing; refusing to replace it") from None
        return None
    except OSError as exc:
        raise CavisError(f"{what} {str(path)!r}: {exc.strerror}") from None


def _check_writable(folder, what, path):
    """Refuse a destination whose folder (or, for a new one, the nearest existing parent) takes no new file."""
    folder = Path(os.path.abspath(folder))
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise CavisError(f"{what} {str(path)!r}: cannot write in {str(folder)!r} ({exc.strerror})") from None


def check_output_file(path, *, suffixes=None, what="output"):
    """Refuse, in one line, an output file path that must not be written.

    Parameters
    ----------
    path : str or os.PathLike
    suffixes : tuple of str, optional
        Allowed file name suffixes (e.g. ``(".png",)``), checked case-insensitively.
    what : str
        How the message names the path (``"--out"``).

    Raises
    ------
    CavisError
        The path (or what a symbolic link there points to) exists and is not
        a regular file, a symbolic link there points nowhere, a parent is not
        a folder, the suffix is not one of ``suffixes``, or the folder (the
        nearest existing one, for a new path) takes no new file.
    """
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise CavisError(f"{what} {str(path)!r}: the file name must end in {' or '.join(suffixes)}")
    mode = _existing_mode(path, what)
    if mode is not None and not stat.S_ISREG(mode):
        link = " (through a symbolic link)" if os.path.islink(path) else ""
        raise CavisError(f"{what} {str(path)!r} is {_kind(mode)}{link}; outputs are written only to regular files")
    _check_writable(path.parent, what, path)


def check_output_folder(path, *, what="output folder"):
    """Refuse, in one line, an output folder path that is something else.

    Raises
    ------
    CavisError
        The path exists and is not a folder (a symbolic link to a folder is
        fine), a parent is not a folder, or the folder (the nearest existing
        one, for a new path) takes no new file.
    """
    path = Path(path)
    mode = _existing_mode(path, what)
    if mode is not None and not stat.S_ISDIR(mode):
        raise CavisError(f"{what} {str(path)!r} is {_kind(mode)}, not a folder")
    _check_writable(path, what, path)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_parts(folder, stem=None):
    """Remove temporary files of :func:`atomic_path` in ``folder`` whose writing process is gone.

    Parameters
    ----------
    folder : str or os.PathLike
    stem : str, optional
        Only those of destinations named ``stem.*``.

    Returns
    -------
    int
        How many were removed.
    """
    pattern = re.compile(r"^\.(?P<stem>.+)\.(?P<host>[A-Za-z0-9]+)-(?P<pid>\d+)\.[^.]+\.part(\.[^.]*)?$")
    host = _host()
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        m = pattern.match(entry.name)
        if not m or m["host"] != host or (stem is not None and m["stem"] != stem) or _alive(int(m["pid"])):
            continue
        with contextlib.suppress(OSError):
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed += 1
    return removed


@contextlib.contextmanager
def atomic_path(path, suffix=None):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    Parameters
    ----------
    path : str or os.PathLike
        Final destination: a new path or a regular file (a symbolic link to
        one is written through).
    suffix : str, optional
        Suffix of the temporary name (defaults to that of ``path``, so writers
        that pick a format from the extension still work).

    Yields
    ------
    pathlib.Path
        Where to write. Removed if the block raises.

    Raises
    ------
    CavisError
        The destination is not a regular file or a new path
        (:func:`check_output_file`), before the block runs or at the rename;
        or the block left the temporary file empty (a writer that failed
        without saying so).
    CavisFailure
        The block failed for want of room (a full disk, a quota, a file size
        limit): nothing was written, an old file is untouched.

    Examples
    --------
    >>> import numpy as np
    >>> with atomic_path("/tmp/x.npy") as tmp:           # doctest: +SKIP
    ...     np.save(tmp, np.zeros(3))
    """
    path = Path(path)
    check_output_file(path)
    if os.path.islink(path):
        path = Path(os.path.realpath(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_parts(path.parent, path.stem)
    suffix = path.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.{_host()}-{os.getpid()}.", suffix=".part" + suffix,
                               dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise CavisError(f"writing {str(path)!r} produced no data; nothing was written")
        check_output_file(path)
        # mkstemp makes the file private (0600): keep the replaced file's mode, or give the one open() would
        try:
            mode = stat.S_IMODE(os.stat(path).st_mode)
        except FileNotFoundError:
            mode = 0o666 & ~_umask()
        os.chmod(tmp, mode)
        with interrupt.commit():  # an interrupted command (even one whose exception was swallowed) replaces nothing
            os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        if isinstance(exc, OSError) and exc.errno in _NO_SPACE:
            raise CavisFailure(f"writing {str(path)!r}: {os.strerror(exc.errno)}; nothing was written") from exc
        raise
