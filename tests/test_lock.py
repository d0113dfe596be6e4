"""The output folder's lock: one holder at a time, even when a failed run removes the lock file it made."""

import os

import pytest

from cavis.errors import CavisError
from cavis.lock import LOCK_NAME, locked_folder


def test_a_second_holder_is_refused_and_the_lock_goes_with_the_block(tmp_path):
    with locked_folder(tmp_path):
        with pytest.raises(CavisError, match=f"in use by another cavis run \\(process {os.getpid()}\\)"):
            with locked_folder(tmp_path):
                pass
    with locked_folder(tmp_path):  # free again
        pass


def test_a_lock_file_removed_by_a_failed_run_is_not_the_one_a_later_run_locks(tmp_path, monkeypatch):
    """A run that opened the lock file just before a failing run removed it must not hold a lock on the removed file."""
    import cavis.lock as lock

    (tmp_path / "keep").write_text("x")  # the folder is not removed with the lock file
    with pytest.raises(RuntimeError):
        with locked_folder(tmp_path):
            stale = os.open(tmp_path / LOCK_NAME, os.O_RDWR)  # the other run opened it here ...
            raise RuntimeError("the first run fails")  # ... and this run removes it
    real_open = os.open
    calls = []

    def open_stale_first(path, *args, **kwargs):  # the other run's first open is the stale descriptor
        calls.append(path)
        return os.dup(stale) if len(calls) == 1 else real_open(path, *args, **kwargs)

    monkeypatch.setattr(lock.os, "open", open_stale_first)
    with locked_folder(tmp_path):
        monkeypatch.setattr(lock.os, "open", real_open)
        assert len(calls) == 2  # it noticed and took the folder's current lock file
        with pytest.raises(CavisError, match="in use"):  # and a third run is refused
            with locked_folder(tmp_path):
                pass
    os.close(stale)
