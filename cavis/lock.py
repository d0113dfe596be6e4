"""One run at a time in an output folder: an ``fcntl`` lock held for the run.

:func:`locked_folder` creates the folder if needed and takes an exclusive,
non-blocking ``flock`` on ``FOLDER/.cavis-lock`` (holding the owner's process
id, for the message): a second run into the folder is refused in one line at
once, and a killed run never leaves it locked (the lock goes with the
process). If the run fails (on a full disk, writing the process id included),
a folder made for it that holds nothing else is removed again, and so is a
lock file made for it. ``cavis render`` holds its folder this way, and ``cavis
stats`` through :func:`cavis.atomic.atomic_folder`.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
from pathlib import Path

from .errors import CavisError, CavisFailure

LOCK_NAME = ".cavis-lock"


def _lock(path, lock, tries=10):
    """Open and ``flock`` the lock file; returns (whether this call made it, descriptor).

    A failed run removes a lock file it made, so a file opened just before
    that is no longer the folder's: after locking, the descriptor must still
    be the file at ``lock`` (same device and inode), or it is tried again.
    """
    for _ in range(tries):
        made = not lock.exists()
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = os.pread(fd, 32, 0).decode(errors="replace").strip()
            os.close(fd)
            raise CavisError(f"{str(path)!r} is in use by another cavis run"
                             + (f" (process {owner})" if owner.isdigit() else "")
                             + "; wait for it to finish or use another folder") from None
        held = os.fstat(fd)
        try:
            now = os.stat(lock)
        except FileNotFoundError:
            now = None
        if now is not None and (now.st_dev, now.st_ino) == (held.st_dev, held.st_ino):
            return made, fd
        os.close(fd)  # locked a file that was removed meanwhile: take the folder's current one
    raise CavisError(f"{str(path)!r}: its lock file keeps changing; is another program removing it?")


@contextlib.contextmanager
def locked_folder(path):
    """Hold the output folder ``path`` for the time of the block.

    Parameters
    ----------
    path : str or os.PathLike
        A folder or a new path, checked by the caller with
        :func:`cavis.atomic.check_output_folder` before anything else (its
        callers, :func:`cavis.atomic.atomic_folder` and
        :func:`cavis.pipeline.render_animation`, do; this module stays below
        :mod:`cavis.atomic`, which builds on it).

    Yields
    ------
    pathlib.Path
        The folder.

    Raises
    ------
    CavisError
        Another run holds the folder.
    CavisFailure
        The lock file takes no data (a full disk).
    """
    path = Path(path)
    created = not path.exists()
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_NAME
    try:
        new_lock, fd = _lock(path, lock)
    except BaseException:
        _clean(path, created, False)
        raise
    try:
        os.ftruncate(fd, 0)
        try:
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError as exc:  # a full disk
            raise CavisFailure(f"{str(path)!r}: cannot write its lock file ({exc.strerror}); nothing was written") from exc
        yield path
    except BaseException:
        _clean(path, created, new_lock)
        raise
    finally:
        os.close(fd)


def _clean(path, created, new_lock):
    """After a failed run: remove the folder if it was made for the run and holds nothing else, else a lock file made for it."""
    try:
        names = {p.name for p in path.iterdir()}
    except OSError:
        return
    if created and names <= {LOCK_NAME}:
        shutil.rmtree(path, ignore_errors=True)
    elif new_lock:  # still ours: nobody waits on it (the lock is never awaited)
        with contextlib.suppress(OSError):
            (path / LOCK_NAME).unlink()
