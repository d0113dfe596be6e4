"""``cavis explore``: bad input is one line and exit 2 before any server; a served page; Ctrl-C."""

from __future__ import annotations

import socket
import urllib.request

import pytest

from cavis.cli import main


def _fails(capsys, argv):
    code = main(["explore", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


@pytest.fixture
def busy_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


@pytest.mark.parametrize("argv, message", [
    (["missing.nc"], "no such file"),
    (["scene.toml"], "give --steps N"),
    (["RUN", "--steps", "4"], "--steps applies to a scene"),
    (["RUN", "--save-every", "2"], "--save-every applies to a scene"),
    (["RUN", "--port", "http"], "--port must be an integer"),
    (["RUN", "--port", "70000"], "--port must be <= 65535"),
    (["RUN", "--host", "no-such-host.invalid"], "is not an address of this machine"),
    (["RUN", "--host", "192.0.2.1"], "cannot listen on 192.0.2.1"),
    (["RUN", "--host", ""], "--host must name an address"),
    (["BAD.toml", "--steps", "3"], "BAD.toml"),
    (["GOOD.toml", "--steps", "0"], "--steps must be >= 1"),
    (["GOOD.toml", "--steps", "3", "--save-every", "0"], "--save-every must be >= 1"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, paper_run_path, argv, message):
    (tmp_path / "BAD.toml").write_text("[lattice\nshape = 3\n")
    (tmp_path / "GOOD.toml").write_text("[lattice]\nshape = [8, 8, 4]\n")
    argv = [str(paper_run_path) if a == "RUN" else str(tmp_path / a) if a.endswith((".nc", ".toml")) else a
            for a in argv]
    code, err = _fails(capsys, argv)
    assert code == 2 and len(err) == 1 and message in err[0], err


def test_a_damaged_or_foreign_file_is_refused(capsys, tmp_path, paper_run_path):
    damaged = tmp_path / "damaged.nc"
    damaged.write_bytes(paper_run_path.read_bytes()[:4000])
    text = tmp_path / "notes.nc"
    text.write_text("not a run\n")
    for path in (damaged, text):
        code, err = _fails(capsys, [str(path)])
        assert code == 2 and len(err) == 1 and str(path) in err[0], err


def test_a_busy_port_is_refused_before_the_run_is_read(capsys, paper_run_path, busy_port):
    code, err = _fails(capsys, [str(paper_run_path), "--port", str(busy_port)])
    assert code == 2 and len(err) == 1 and f"port {busy_port}" in err[0], err


@pytest.mark.slow
@pytest.mark.gl
def test_it_serves_the_page_on_loopback_until_interrupted(paper_run_path):
    from .browser import ServedExplorer

    with ServedExplorer(paper_run_path) as served:
        assert served.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(served.url, timeout=30) as reply:
            assert reply.status == 200 and b"trame" in reply.read().lower()
        code = served.stop()
    assert code == 130  # Ctrl-C ends it as it ends every command: 128 + SIGINT, one line
    assert served.stderr().strip().splitlines() == ["cavis: interrupted (SIGINT)"]


@pytest.mark.slow
@pytest.mark.gl
def test_a_scene_is_simulated_first_and_a_non_loopback_host_is_said_aloud(tmp_path):
    from .browser import ServedExplorer

    scene = tmp_path / "small.toml"
    scene.write_text("[lattice]\nshape = [24, 24, 6]\n")
    with ServedExplorer(scene, ["--steps", "6", "--host", "0.0.0.0"]) as served:
        port = int(served.url.rsplit(":", 1)[1].split("/")[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/index.html", timeout=30) as reply:
            assert reply.status == 200
        served.stop()
    warning = served.stderr()
    assert "reachable from other machines" in warning and "no authentication" in warning
