"""Render frames in parallel on a Dask ``distributed`` cluster.

Frames are independent and dominate long animations (docs/guide/dask.md,
'Scale-out on Dask'). The automaton runs once in the client; its packed
``cld`` bit-planes are stacked into one array and broadcast. Each frame is
one task: the worker builds its metaballs, renders them with its own renderer
(one offscreen window per worker process, kept between tasks) and writes the
PNG atomically as :mod:`cavis.pipeline` does, so the files are byte-identical.
A task that raises is retried once (``retries=1``); a dead worker's tasks are
rescheduled by Dask; frames that still fail are reported by index after all
the others.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
from pathlib import Path

import numpy as np

from .errors import CavisError, CavisFailure
from .pipeline import FrameSource, render_frame, scene_hash
from .render import make_renderer

__all__ = ["DaskExecutor", "dask_client"]

#: how long to try reaching a running scheduler
CONNECT_TIMEOUT = "20s"

#: rounds of submitting the frames whose tasks were lost with a worker (and the scattered clouds)
LOST_ROUNDS = 3

#: per worker process: scene hash -> (renderer, FrameSource)
_WORKER_STATE = {}


def worker_env(workers):
    """Environment of local worker processes: share the cores instead of oversubscribing them.

    Mesa's llvmpipe starts one rasterizer thread per core in every process,
    and so do BLAS and OpenMP; N workers on C cores get ``C // N`` each.
    """
    share = str(max(1, (os.cpu_count() or 1) // max(1, workers)))
    return {"LP_NUM_THREADS": share, "OMP_NUM_THREADS": share, "OPENBLAS_NUM_THREADS": share}


def _import_dask():
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise CavisError("--workers needs Dask; install it with: pip install 'cavis[dask]'") from None
    return Client, LocalCluster, as_completed


def _worker_renderer(scene, cld_stack, cld_digest, timeline):
    """Worker side: this process's cached (renderer, FrameSource) of the run.

    The cache is keyed by the scene, the clouds and the time line, so a
    long-lived worker never renders one run's frame with another's clouds.
    """
    key = (scene_hash(scene), cld_digest, timeline)
    if key not in _WORKER_STATE:
        for renderer, _ in _WORKER_STATE.values():
            renderer.close()
        _WORKER_STATE.clear()
        _WORKER_STATE[key] = (make_renderer(scene), FrameSource(scene, cld_stack, timeline))
    return _WORKER_STATE[key]


def _render_task(scene, cld_stack, cld_digest, timeline, out_dir, frame, exposure, linear):
    """Worker side: render one frame with this process's cached renderer and write it."""
    renderer, source = _worker_renderer(scene, cld_stack, cld_digest, timeline)
    return render_frame(renderer, source, out_dir, frame, exposure, linear)


def _first_frame_task(scene, cld_stack, cld_digest, timeline):
    """Worker side: the linear radiance of frame 0 (what ``render.exposure = "auto"`` meters)."""
    renderer, source = _worker_renderer(scene, cld_stack, cld_digest, timeline)
    return renderer.render(source.metaballs(0))


def _check_address(scheduler):
    """Refuse, in one line, a scheduler address Dask could not parse."""
    from urllib.parse import urlsplit

    parts = urlsplit(scheduler)
    if parts.scheme == "inproc":  # a scheduler in this process (tests, notebooks)
        return
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in ("tcp", "tls", "ws", "wss") or not parts.hostname or port is None:
        raise CavisError(f"--scheduler {scheduler!r}: expected an address like tcp://host:8786")


@contextlib.contextmanager
def _quiet_dask():
    """Keep Dask's routine INFO and WARNING lines (cluster start and close) out of a run's output; errors still show."""
    names = ("distributed", "distributed.worker", "distributed.nanny", "distributed.scheduler",
             "distributed.core", "distributed.comm", "distributed.batched", "tornado.application")
    loggers = [logging.getLogger(n) for n in names]
    levels = [log.level for log in loggers]
    for log in loggers:
        log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for log, level in zip(loggers, levels):
            log.setLevel(level)


@contextlib.contextmanager
def dask_client(*, workers=None, scheduler=None):
    """A Dask client: to the running scheduler at ``scheduler``, or on a new ``LocalCluster`` of ``workers``.

    Raises
    ------
    CavisError
        Dask is missing, or the scheduler's address is malformed or cannot
        be reached within ``CONNECT_TIMEOUT``.
    """
    Client, LocalCluster, _ = _import_dask()
    if scheduler is not None:
        _check_address(scheduler)
    with _quiet_dask():
        cluster = None
        try:
            if scheduler is not None:
                try:
                    client = Client(scheduler, timeout=CONNECT_TIMEOUT)
                except (OSError, TimeoutError) as exc:
                    raise CavisError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
            else:
                cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, env=worker_env(workers or 2),
                                       silence_logs=logging.ERROR)
                client = Client(cluster)
            with client:
                yield client
        finally:
            if cluster is not None:
                cluster.close()


class DaskExecutor:
    """Frames rendered on a Dask cluster, for :func:`cavis.pipeline.render_animation`.

    Parameters
    ----------
    workers : int, optional
        Size of the ``LocalCluster`` to start (default 2) when no ``scheduler``.
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``).

    Raises
    ------
    CavisError
        At construction, ``workers < 1`` or a malformed address; at
        :meth:`start` (before the output folder is touched), Dask missing or
        the scheduler unreachable.
    """

    def __init__(self, *, workers=None, scheduler=None):
        if workers is not None and workers < 1:
            raise CavisError(f"--workers must be >= 1, got {workers}")
        if scheduler is not None:
            _check_address(scheduler)
        self.workers, self.scheduler = workers, scheduler
        self.client = None

    def start(self, scene, stack):
        """Connect to the scheduler, or start the local cluster (once)."""
        if self.client is None:
            self.client = stack.enter_context(dask_client(workers=self.workers, scheduler=self.scheduler))
            stack.callback(setattr, self, "client", None)

    def first_frame(self, scene, cld_steps, timeline):
        """The linear radiance of the animation's frame 0, rendered by a worker."""
        cld = np.stack(cld_steps)
        digest = hashlib.sha256(cld.tobytes()).hexdigest()[:16]
        return self.client.submit(_first_frame_task, scene, cld, digest, timeline, pure=False).result()

    def render(self, scene, cld_steps, timeline, out_dir, frames, progress=True, exposure=None, linear=False):
        """Render ``frames`` on the cluster (``render_frames_on_dask``)."""
        render_frames_on_dask(self.client, scene, cld_steps, timeline, out_dir, frames, progress=progress,
                              exposure=exposure, linear=linear)


def render_frames_on_dask(client, scene, cld_steps, timeline, out_dir, frames, *, progress=True, exposure=None,
                          linear=False):
    """Render ``frames`` of the animation on the cluster of ``client``.

    Parameters
    ----------
    client : distributed.Client
        From :func:`dask_client`.
    scene : cavis.scene.Scene
    cld_steps : list of numpy.ndarray
        Packed ``cld`` of every step (:func:`cavis.pipeline.simulate_cld`).
    timeline : cavis.pipeline.Timeline
    out_dir : pathlib.Path
    frames : list of int
        Frame indices to render.
    progress : bool or str
        Show a progress bar over all frames (labeled by ``progress`` when it is a str).
    exposure : float, optional
        That of every frame; default ``render.exposure`` (which must then be a number).
    linear : bool
        Also write each frame's linear radiance (:func:`cavis.pipeline.linear_path`).

    Raises
    ------
    CavisFailure
        Frames failed twice (their indices are listed; all other frames are complete).

    Notes
    -----
    Task keys name the run: the scene, the clouds and the output folder, so
    two runs on one cluster never share a task (a shared key would make
    Dask hand the second run the first run's results and write nothing).
    """
    from tqdm import tqdm

    _, _, as_completed = _import_dask()
    cld = np.stack(cld_steps)
    cld_digest = hashlib.sha256(cld.tobytes()).hexdigest()[:16]
    run = hashlib.sha256(f"{scene_hash(scene)}:{cld_digest}:{Path(out_dir).resolve()}".encode()).hexdigest()[:16]
    exposure = float(scene.render.exposure if exposure is None else exposure)
    failed, todo = {}, list(frames)
    label = progress if isinstance(progress, str) else "frames"
    with _quiet_dask(), tqdm(total=len(todo), desc=label, unit="frame", disable=not progress) as bar:
        for attempt in range(LOST_ROUNDS):
            # a worker that dies can take the only copy of the scattered clouds with it: the
            # frames of tasks lost that way are submitted again, with the clouds scattered again
            stack = client.scatter(cld, broadcast=True)
            futures = {
                client.submit(_render_task, scene, stack, cld_digest, timeline, out_dir, f, exposure, linear,
                              key=f"cavis-frame-{run}-{attempt}-{f}", retries=1, pure=False): f
                for f in todo
            }
            lost = []
            try:
                for future in as_completed(futures):
                    if future.status == "error":
                        failed[futures[future]] = future.exception()
                    elif future.status != "finished":
                        lost.append(futures[future])
                        continue
                    bar.update()
            except BaseException:
                # interrupted: tasks not yet started are dropped (a running one may still finish its
                # frame; frames record their scene, so a later run of another scene will not take it)
                client.cancel(list(futures))
                raise
            todo = sorted(lost)
            if not todo:
                break
        for f in todo:
            failed[f] = "its task was lost with a worker, in every round"
    if failed:
        first = min(failed)
        raise CavisFailure(
            f"{len(failed)} frame(s) failed twice: {sorted(failed)}; first error (frame {first}): {failed[first]}"
        )
