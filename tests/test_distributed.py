"""Rendering on Dask: byte-identical to the sequential render, survives a dead worker."""

import json
import os
import threading
import time

import pytest

from cavis.errors import CavisError, CavisFailure
from cavis.distributed import DaskExecutor
from cavis.pipeline import MANIFEST, frame_path, render_animation

from test_pipeline import small_scene

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.slow


def scene():
    return small_scene(**{"animation.duration": 1.0})  # 12 frames


def test_two_workers_match_the_sequential_render(tmp_path):
    metered = scene().replace(**{"render.exposure": "auto"})  # metered on frame 0, by a worker
    seq = render_animation(metered, tmp_path / "seq", video="none", progress=False)
    par = render_animation(metered, tmp_path / "par", video="none", progress=False, executor=DaskExecutor(workers=2))
    assert par["rendered"] == len(seq["frames"]) == 12
    for a, b in zip(seq["frames"], par["frames"]):
        assert a.read_bytes() == b.read_bytes(), a.name
    exposures = [json.loads((tmp_path / d / MANIFEST).read_text())["exposure"] for d in ("seq", "par")]
    assert exposures[0] == exposures[1] != 1.0


def test_a_killed_worker_still_completes_every_frame(tmp_path):
    from dask.distributed import Client, LocalCluster

    seq = render_animation(scene(), tmp_path / "seq", video="none", progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            pids = list(client.run(os.getpid).values())

            def kill_one_when_frames_appear():
                deadline = time.monotonic() + 60
                while time.monotonic() < deadline and not frame_path(tmp_path / "par", 1).exists():
                    time.sleep(0.005)
                os.kill(pids[0], 9)

            killer = threading.Thread(target=kill_one_when_frames_appear)
            killer.start()
            render_animation(scene(), tmp_path / "par", video="none", progress=False,
                             executor=DaskExecutor(scheduler=cluster.scheduler_address))
            killer.join()
    for a in seq["frames"]:
        assert a.read_bytes() == (tmp_path / "par" / "frames" / a.name).read_bytes()


def test_unreachable_scheduler_is_one_clear_error(tmp_path, monkeypatch):
    import cavis.distributed

    monkeypatch.setattr(cavis.distributed, "CONNECT_TIMEOUT", "2s")
    with pytest.raises(CavisError, match="cannot reach the Dask scheduler"):
        render_animation(scene(), tmp_path, video="none", progress=False, executor=DaskExecutor(scheduler="tcp://127.0.0.1:1"))


def test_a_failing_frame_is_retried_once_then_reported(tmp_path, monkeypatch):
    from dask.distributed import LocalCluster

    import cavis.distributed as cd

    calls = []
    real = cd.render_frame

    def flaky(renderer, source, out_dir, frame, exposure, linear):
        calls.append(frame)
        if frame == 3:
            raise RuntimeError("GPU on fire")
        return real(renderer, source, out_dir, frame, exposure, linear)

    monkeypatch.setattr(cd, "render_frame", flaky)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with pytest.raises(CavisFailure, match=r"failed twice: \[3\].*GPU on fire"):
            render_animation(scene(), tmp_path, video="none", progress=False,
                             executor=DaskExecutor(scheduler=cluster.scheduler_address))
    assert calls.count(3) == 2
    done = sorted(p.name for p in (tmp_path / "frames").iterdir())
    assert done == [f"frame_{i:05d}.png" for i in range(12) if i != 3]


def test_without_dask_workers_say_what_to_install(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(CavisError, match=r"pip install 'cavis\[dask\]'"):
        render_animation(scene(), tmp_path, video="none", progress=False, executor=DaskExecutor(workers=2))
