"""Render frames in parallel on a Dask ``distributed`` cluster.

Simulation is sequential and cheap; frames are independent and dominate long
animations. The automaton runs once in the client; its ``cld`` bit-planes
(packed, 1 bit a cell) are stacked into one array and broadcast to the
workers. Each frame is one task: the worker builds its metaballs, renders
them with its own renderer (one offscreen window per worker process, kept
between tasks) and writes the PNG atomically, exactly as the sequential loop
in :mod:`cavis.pipeline` does, so the files are byte-identical.

A task that raises is retried once (``retries=1``); a worker that dies has
its tasks rescheduled by Dask. Frames that still fail are reported by index
after every other frame has completed.

Dask is optional: ``pip install 'cavis[dask]'``.
"""

from __future__ import annotations

import os

import numpy as np

from .errors import CavisError
from .pipeline import FrameSource, render_frame, scene_hash

#: how long to try reaching a running scheduler
CONNECT_TIMEOUT = "20s"

#: per worker process: scene hash -> (renderer, FrameSource)
_WORKER_STATE = {}


def worker_env(workers):
    """Environment of local worker processes: share the cores instead of oversubscribing them.

    Mesa's llvmpipe starts one rasteriser thread per core in every process,
    and so do BLAS and OpenMP, and the automaton one step process per core
    on large lattices (:mod:`cavis.automaton.team`); N workers on C cores
    get ``C // N`` each.
    """
    share = str(max(1, (os.cpu_count() or 1) // max(1, workers)))
    return {"LP_NUM_THREADS": share, "OMP_NUM_THREADS": share, "OPENBLAS_NUM_THREADS": share,
            "CAVIS_CA_WORKERS": share}


def _import_dask():
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise CavisError("--workers needs Dask; install it with: pip install 'cavis[dask]'") from None
    return Client, LocalCluster, as_completed


def _render_task(scene, cld_stack, timeline, out_dir, frame):
    """Worker side: render one frame with this process's cached renderer."""
    from .render import make_renderer

    key = (scene_hash(scene), timeline)
    if key not in _WORKER_STATE:
        for renderer, _ in _WORKER_STATE.values():
            renderer.close()
        _WORKER_STATE.clear()
        _WORKER_STATE[key] = (make_renderer(scene), FrameSource(scene, cld_stack, timeline))
    renderer, source = _WORKER_STATE[key]
    return render_frame(renderer, source, out_dir, frame, scene.render.exposure)


def render_frames_on_dask(scene, cld_steps, timeline, out_dir, frames, *, workers=None,
                          scheduler=None, progress=True):
    """Render ``frames`` of the animation on a Dask cluster.

    Parameters
    ----------
    scene : cavis.scene.Scene
    cld_steps : list of numpy.ndarray
        Packed ``cld`` of every step (:func:`cavis.pipeline.simulate_cld`).
    timeline : cavis.pipeline.Timeline
    out_dir : pathlib.Path
    frames : list of int
        Frame indices to render.
    workers : int, optional
        Size of the ``LocalCluster`` to start (default 2) when no ``scheduler``.
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``).
    progress : bool
        Show a progress bar over all frames.

    Raises
    ------
    CavisError
        Dask is missing, the scheduler cannot be reached, or frames failed
        twice (their indices are listed; all other frames are complete).
    """
    from tqdm import tqdm

    Client, LocalCluster, as_completed = _import_dask()
    cluster = None
    try:
        if scheduler is not None:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError) as exc:
                raise CavisError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
        else:
            cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                                   dashboard_address=None, env=worker_env(workers or 2))
            client = Client(cluster)
        with client:
            stack = client.scatter(np.stack(cld_steps), broadcast=True)
            token = scene_hash(scene)
            futures = {
                client.submit(_render_task, scene, stack, timeline, out_dir, f,
                              key=f"cavis-frame-{token}-{f}", retries=1, pure=False): f
                for f in frames
            }
            failed = {}
            with tqdm(total=len(futures), desc="frames", unit="frame", disable=not progress) as bar:
                for future in as_completed(futures):
                    if future.status == "error":
                        failed[futures[future]] = future.exception()
                    bar.update()
    finally:
        if cluster is not None:
            cluster.close()
    if failed:
        first = min(failed)
        raise CavisError(
            f"{len(failed)} frame(s) failed twice: {sorted(failed)}; first error (frame {first}): {failed[first]}"
        )
