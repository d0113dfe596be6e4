"""The benchmark header and the host-load line printed after every benchmark."""

from __future__ import annotations

from cavis.bench import machine


def test_steal_line_reports_the_share_taken_by_the_host(monkeypatch):
    ticks = iter([(100, 10_000), (400, 12_000)])  # 300 of 2000 jiffies stolen
    monkeypatch.setattr(machine, "_cpu_ticks", lambda: next(ticks))
    assert machine.describe().startswith("date: ")
    line = machine.steal_line()
    assert "15 %" in line and "busy" in line


def test_steal_line_quiet_and_unknown(monkeypatch):
    ticks = iter([(100, 10_000), (110, 12_000)])
    monkeypatch.setattr(machine, "_cpu_ticks", lambda: next(ticks))
    machine.describe()
    line = machine.steal_line()  # 10 of 2000 jiffies
    assert "quiet" in line and ": 0 % of" in line
    monkeypatch.setattr(machine, "_cpu_ticks", lambda: None)
    machine.describe()
    assert machine.steal_line() == ""


def test_proc_stat_is_read_where_there_is_one():
    ticks = machine._cpu_ticks()
    if ticks is not None:
        steal, total = ticks
        assert 0 <= steal <= total and total > 0
