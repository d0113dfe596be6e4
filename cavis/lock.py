"""One run at a time in an output folder: an ``fcntl`` lock held for the run.

:func:`locked_folder` creates the folder if needed and takes an exclusive,
non-blocking ``flock`` on ``FOLDER/.cavis-lock`` (which holds the owner's
process id, for the message). A second run into the same folder is refused
in one line at once, whatever its options; the lock goes with the process,
so a killed run never leaves the folder locked. If the run fails and the
folder was made for it and holds nothing else, the folder is removed again
(and a lock file made for the run is removed).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
from pathlib import Path

from .atomic import check_output_folder
from .errors import CavisError

LOCK_NAME = ".cavis-lock"


@contextlib.contextmanager
def locked_folder(path):
    """Hold the output folder ``path`` for the time of the block.

    Parameters
    ----------
    path : str or os.PathLike

    Yields
    ------
    pathlib.Path
        The folder.

    Raises
    ------
    CavisError
        The path is not a folder (:func:`cavis.atomic.check_output_folder`),
        or another run holds it.
    """
    path = Path(path)
    check_output_folder(path)
    created = not path.exists()
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_NAME
    new_lock = not lock.exists()
    fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = os.pread(fd, 32, 0).decode(errors="replace").strip()
            raise CavisError(f"{str(path)!r} is in use by another cavis run"
                             + (f" (process {owner})" if owner.isdigit() else "")
                             + "; wait for it to finish or use another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield path
        except BaseException:
            if created and {p.name for p in path.iterdir()} <= {LOCK_NAME}:
                shutil.rmtree(path, ignore_errors=True)
            elif new_lock:  # still ours: nobody waits on it (the lock is never awaited)
                with contextlib.suppress(OSError):
                    lock.unlink()
            raise
    finally:
        os.close(fd)
