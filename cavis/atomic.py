"""Write files atomically, and only where a file belongs.

:func:`atomic_path` writes to a temporary name in the same folder, then
renames it onto the destination: a reader never sees a half-written file,
and a crash or a bad input leaves no output behind. The rename would replace
whatever stands at the destination, so outputs go only to regular files or
new paths: :func:`check_output_file` and :func:`check_output_folder` refuse
a device, FIFO, socket, folder (or file, for folders), a symbolic link to
one and a parent that is not a folder, before any work; the rename checks
again. A symbolic link to a regular file is written through.

Temporary names carry the writing host and process id
(``.NAME.HOST-PID.RANDOM.partSUFFIX``), so the next write of the same file on
the same host removes those of a killed process (a writer on another host
sharing the folder is never judged by this host's pids). A replaced file
keeps its permission bits; a new one gets those of a plain ``open()``.
"""

from __future__ import annotations

import contextlib
import contextvars
import ctypes
import errno
import functools
import os
import re
import shutil
import socket
import stat
import sys
import tempfile
from pathlib import Path

from . import interrupt
from .errors import CavisError, CavisFailure
from .lock import LOCK_NAME, locked_folder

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
        except (FileNotFoundError, NotADirectoryError):  # absent, or a deeper component is a file: the loop reaches it
            continue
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


#: a temporary name of this module: ``.STEM.HOST-PID.RANDOM.part[SUFFIX]`` (a file or a folder)
_PART = re.compile(r"^\.(?P<stem>.+)\.(?P<host>[A-Za-z0-9]+)-(?P<pid>\d+)\.[^.]+\.part(\.[^.]*)?$")
#: an old folder that :func:`atomic_folder` renamed aside: ``.NAME.HOST-PID.RANDOM.old``
_OLD = re.compile(r"^\.(?P<stem>.+)\.(?P<host>[A-Za-z0-9]+)-(?P<pid>\d+)\.[^.]+\.old$")


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _dead(match):
    """Whether a temporary name (a match of ``_PART`` or ``_OLD``) is of a process of this host that is gone."""
    return match["host"] == _host() and not _alive(int(match["pid"]))


def _remove(entry):
    """Remove a file or a folder (not following a symbolic link); True when it is gone."""
    try:
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(entry.path)
        else:
            os.unlink(entry.path)
    except OSError:
        return False
    return True


def remove_stale_parts(folder, stem=None):
    """Remove temporary files and folders of this module in ``folder`` whose writing process is gone.

    Parameters
    ----------
    folder : str or os.PathLike
    stem : str, optional
        Only those of destinations named ``stem.*`` (or of the folder ``stem``).

    Returns
    -------
    int
        How many were removed.
    """
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        m = _PART.match(entry.name)
        if m and (stem is None or m["stem"] == stem) and _dead(m):
            removed += _remove(entry)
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
            if _no_room(tmp.parent):  # a writer (ffmpeg) that met a full disk and did not say so
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
            raise CavisError(f"writing {str(_shown(path))!r} produced no data; nothing was written")
        pending = _SET.get()
        if pending is not None:  # atomic_set puts it in place with the others
            if any(dest == path for _tmp, dest in pending):
                raise CavisError(f"{str(path)!r} is written twice in one set of outputs")
            pending.append((tmp, path))
            return
        mode = _final_mode(path)
        with interrupt.commit():  # an interrupted command (even one whose exception was swallowed) replaces nothing
            os.chmod(tmp, mode)
            os.replace(tmp, path)
    except BaseException as exc:
        full = _no_space(exc, tmp.parent)
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        _raise_no_space(exc, path, full)
        raise


#: the temporary folders of the atomic_folder blocks running (temporary folder -> the folder it will replace)
_FOLDERS = contextvars.ContextVar("cavis_atomic_folders", default=())


def _shown(path):
    """``path`` as messages name it: a file inside a temporary folder of :func:`atomic_folder` under its final name."""
    path = Path(path)
    for new, final in _FOLDERS.get():
        if path == new or new in path.parents:
            return final / path.relative_to(new)
    return path


def _raise_no_space(exc, path, full=None):
    """Raise a one-line :class:`CavisFailure` naming ``path`` if ``exc`` is a write that found no room.

    That is an :class:`OSError` of ``ENOSPC``, ``EDQUOT`` or ``EFBIG``, or one
    without an errno on a (nearly) full file system: NumPy's ``tofile`` says
    only ``360000 requested and 992 written``. ``full``: that errno, found
    before the partial file was removed (:func:`_no_space`).
    """
    code = _no_space(exc, Path(path).parent) if full is None else full
    if code is not None:
        raise CavisFailure(f"writing {str(_shown(path))!r}: {os.strerror(code)}; nothing was written") from exc


def _no_space(exc, folder):
    """The errno of ``exc`` if it is a write that found no room in ``folder``, else None (see :func:`_raise_no_space`).

    Called before the partial file is removed: removing it frees the room.
    """
    if not isinstance(exc, OSError):
        return None
    if exc.errno is None and _no_room(folder):
        return errno.ENOSPC
    return exc.errno if exc.errno in _NO_SPACE else None


#: free bytes below which a file system counts as full when a writer produced nothing there
_NEARLY_FULL = 64 * 1024


def _no_room(folder):
    """Whether the file system of ``folder`` is (nearly) full, for a normal user."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < _NEARLY_FULL


def _final_mode(path):
    """The permission bits a temporary file gets before replacing ``path`` (checked again: still a file or a new path).

    mkstemp makes the file private (0600): a replaced file keeps its mode, a
    new one gets the one ``open()`` would.
    """
    check_output_file(path)
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        return 0o666 & ~_umask()


#: the temporary files (and their destinations) of the atomic_set being written, if any
_SET = contextvars.ContextVar("cavis_atomic_set", default=None)


@contextlib.contextmanager
def atomic_set():
    """Put the files :func:`atomic_path` writes in the block in place together, or none of them.

    No destination is touched before the block ends; then every one is
    checked again and the temporary files are renamed onto them inside one
    :func:`cavis.interrupt.commit`, so a stop signal lands before the first
    rename or after the last. If the block fails (a full disk at the third
    file), every temporary file is removed and every destination left as it
    was. A set inside a set joins the outer one. The set is this thread's (a
    ``contextvars`` variable): a file another thread writes goes in place alone.

    Raises
    ------
    CavisError
        One destination is written twice, or is no longer a regular file or
        a new path at the end.

    Examples
    --------
    >>> with atomic_set():                               # doctest: +SKIP
    ...     save_state("out.npz", state)
    ...     save_packed_series("out.series.npz", shape, steps, packed)
    """
    if _SET.get() is not None:
        yield
        return
    pending = []
    token = _SET.set(pending)
    try:
        yield
        modes = [_final_mode(path) for _tmp, path in pending]
        with interrupt.commit():
            for (tmp, path), mode in zip(pending, modes):
                os.chmod(tmp, mode)
                os.replace(tmp, path)
    except BaseException:
        for tmp, _path in pending:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        raise
    finally:
        _SET.reset(token)


# --------------------------------------------------------------------------
# a folder of outputs replaced as a whole
# --------------------------------------------------------------------------
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


@functools.lru_cache(maxsize=1)
def _renameat2():
    """glibc's ``renameat2``, or None (another system, an older C library)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        function = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    function.restype = ctypes.c_int
    return function


def _exchange(a, b):
    """Swap the paths ``a`` and ``b`` in one step; False where the system cannot (then nothing moved)."""
    function = _renameat2()
    if function is None:
        return False
    if function(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOENT, errno.EPERM):  # no exchange here, or no old folder
        return False
    raise OSError(code, os.strerror(code), os.fspath(b))


def _swap_in(new, path):
    """Put the folder ``new`` at ``path``; returns where the old folder now is (to remove), or None."""
    with interrupt.commit():
        if _exchange(new, path):
            return new
        if not os.path.lexists(path):
            os.rename(new, path)
            return None
        aside = new.with_name(new.name.removesuffix(".part") + ".old")
        os.rename(path, aside)
        os.rename(new, path)
        return aside


def _recover_folder(path):
    """Undo what a killed :func:`atomic_folder` of ``path`` left: put back an old folder left aside, remove the rest."""
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return
    for entry in entries:
        m = _OLD.match(entry.name)
        if not (m and m["stem"] == path.name and _dead(m)):
            continue
        if not os.path.lexists(path):
            with contextlib.suppress(OSError):  # another run restored it first
                os.rename(entry.path, path)
                continue
        _remove(entry)
    remove_stale_parts(path.parent, path.name)


def foreign_entries(path, owned):
    """The names in the folder ``path`` that are not a command's own outputs (empty for a new folder).

    An entry is the command's when it is a regular file named in ``owned``,
    the lock file of :mod:`cavis.lock`, or a temporary file of this module;
    or a folder that ``owned`` names as ``"FOLDER/PATTERN"`` whose entries
    are all regular files matching one of its patterns (``fnmatch.fnmatch``)
    or temporary files.

    Parameters
    ----------
    path : str or os.PathLike
    owned : collection of str
        The names the command writes there, and ``"FOLDER/PATTERN"`` for the
        files it writes in a folder of its own (``"frames/frame_*.png"``).

    Returns
    -------
    list of str
        Sorted; an entry inside such a folder as ``"FOLDER/NAME"``.
    """
    patterns = {}
    for item in owned:
        folder, sep, pattern = item.partition("/")
        if sep:
            patterns.setdefault(folder, []).append(pattern)
    try:
        entries = list(os.scandir(path))
    except FileNotFoundError:
        return []
    except OSError as exc:
        raise CavisError(f"{str(path)!r}: {exc.strerror}") from None
    foreign = []
    for entry in entries:
        name = entry.name
        if _PART.match(name) and not entry.is_dir(follow_symlinks=False):
            continue
        if (name in owned or name == LOCK_NAME) and entry.is_file(follow_symlinks=False):
            continue
        if name in patterns and entry.is_dir(follow_symlinks=False):
            foreign += [f"{name}/{inner}" for inner in _foreign_inside(entry.path, patterns[name])]
            continue
        foreign.append(name)
    return sorted(foreign)


def _foreign_inside(folder, patterns):
    """The names in ``folder`` that are neither regular files matching one of ``patterns`` nor temporary files."""
    import fnmatch

    try:
        entries = list(os.scandir(folder))
    except OSError as exc:
        raise CavisError(f"{str(folder)!r}: {exc.strerror}") from None
    return [e.name for e in entries
            if not (e.is_file(follow_symlinks=False)
                    and (_PART.match(e.name) or any(fnmatch.fnmatch(e.name, p) for p in patterns)))]


def check_replaceable_folder(path, owned, *, what="output folder"):
    """Refuse, in one line, an output folder that may not be replaced as a whole.

    Parameters
    ----------
    path : str or os.PathLike
    owned : collection of str
        The names the command writes there (:func:`foreign_entries`).
    what : str
        How the message names the folder (``"--out"``).

    Raises
    ------
    CavisError
        The path is not a folder or a new path (:func:`check_output_folder`),
        or the folder holds something the command did not write.
    """
    check_output_folder(path, what=what)
    foreign = foreign_entries(path, owned)
    if foreign:
        shown = ", ".join(repr(name) for name in foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
        raise CavisError(f"{what} {str(path)!r} holds {shown}, not written by cavis; its outputs replace the "
                         "folder as a whole: move them away or give another folder")


@contextlib.contextmanager
def atomic_folder(path, owned, *, what="output folder"):
    """Yield a temporary folder beside ``path``; on success it replaces ``path`` in one step.

    ``path`` is held locked for the block (:func:`cavis.lock.locked_folder`):
    a second run into it is refused at once. When the block ends, the
    temporary folder takes its place (``renameat2(RENAME_EXCHANGE)``, else two
    renames, inside :func:`cavis.interrupt.commit`) and the old one is
    removed. If the block fails, the temporary folder is removed and ``path``
    is as it was (a folder made for the run is removed again). A symbolic
    link to a folder is kept: its target is replaced.

    Parameters
    ----------
    path : str or os.PathLike
        A new path, or a folder holding only what the command writes.
    owned : collection of str
        The names the command writes in the folder; any other entry there
        makes the folder refused (:func:`check_replaceable_folder`), before
        the block and again before the swap, so nothing of a user's is ever
        deleted.
    what : str
        How messages name the folder (``"--out"``).

    Yields
    ------
    pathlib.Path
        The folder to write the whole new set into.

    Raises
    ------
    CavisError
        The folder may not be replaced (:func:`check_replaceable_folder`), or
        another run holds it.
    CavisFailure
        The block failed for want of room: nothing changed.
    """
    path = Path(path)
    check_replaceable_folder(path, owned, what=what)
    if os.path.islink(path):
        path = Path(os.path.realpath(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    _recover_folder(path)
    with locked_folder(path):
        new = Path(tempfile.mkdtemp(prefix=f".{path.name}.{_host()}-{os.getpid()}.", suffix=".part",
                                    dir=path.parent))
        token = _FOLDERS.set(_FOLDERS.get() + ((new, path),))
        try:
            yield new
            check_replaceable_folder(path, owned, what=what)  # nothing added meanwhile is lost
            os.chmod(new, stat.S_IMODE(os.stat(path).st_mode))
            old = _swap_in(new, path)
        except BaseException as exc:
            shutil.rmtree(new, ignore_errors=True)
            _raise_no_space(exc, exc.filename if isinstance(exc, OSError) and isinstance(exc.filename, str) else path)
            raise
        finally:
            _FOLDERS.reset(token)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
