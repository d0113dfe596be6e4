"""The benchmark header and the host-load line printed after every benchmark."""

from __future__ import annotations

from cavis.bench import machine


def _load(monkeypatch, ticks, own_seconds):
    """The load line of a run whose /proc/stat counters and own CPU seconds went as given."""
    ticks, own = iter(ticks), iter(own_seconds)
    monkeypatch.setattr(machine, "_cpu_ticks", lambda: next(ticks))
    monkeypatch.setattr(machine, "_own_seconds", lambda: next(own))
    monkeypatch.setattr(machine.os, "sysconf", lambda name: 100)  # 100 jiffies a second
    assert machine.describe().startswith("date: ")
    return machine.load_line()


def test_the_load_line_reports_the_share_taken_by_the_host(monkeypatch):
    # 300 of 2000 jiffies stolen; 1000 busy, all of them this process's (10 s)
    line = _load(monkeypatch, [(100, 10_000, 5000), (400, 12_000, 6000)], [1.0, 11.0])
    assert "host steal 15 %" in line and "other processes 0 %" in line and "busy" in line


def test_the_load_line_reports_other_processes(monkeypatch):
    # no steal; 1000 jiffies busy of 2000, of which this process 400: others 600, 30 %
    line = _load(monkeypatch, [(100, 10_000, 5000), (100, 12_000, 6000)], [0.0, 4.0])
    assert "host steal 0 %" in line and "other processes 30 %" in line and "busy machine" in line


def test_the_load_line_quiet_and_unknown(monkeypatch):
    line = _load(monkeypatch, [(100, 10_000, 5000), (110, 12_000, 5900)], [0.0, 8.0])  # 10 stolen, 100 others
    assert "quiet" in line and "host steal 0 %" in line and "other processes 5 %" in line
    monkeypatch.setattr(machine, "_cpu_ticks", lambda: None)
    monkeypatch.setattr(machine, "_own_seconds", lambda: 0.0)
    machine.describe()
    assert machine.load_line() == ""


def test_proc_stat_is_read_where_there_is_one():
    ticks = machine._cpu_ticks()
    if ticks is not None:
        steal, total, busy = ticks
        assert 0 <= steal <= total and 0 <= busy <= total and total > 0
