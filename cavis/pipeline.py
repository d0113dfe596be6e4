"""The frame loop: step the automaton, build metaballs, render, write files.

This is the one module that knows both the automaton and the renderers. Which
steps a frame shows: docs/method.md, 'The frame time line'.

Files: ``DIR/frames/frame_00000.png`` ... (sRGB PNG), each written atomically;
a rerun skips the frames already complete (``frame_done``: whole PNGs of the
scene and its image size) and renders anything else again.
``DIR/cavis-render.json`` records the scene's hash and the image size, so a
rerun with another scene is refused instead of mixing frames.
``DIR/animation.mp4`` (or ``.gif``) is assembled from the frames at the end. A
run holds the folder locked (:mod:`cavis.lock`): a second run into it is
refused, and temporary files found there are a dead run's and are removed.

Everything that can be checked (options, the output paths, the GL limits and
the renderer, the Dask scheduler) is checked before the folder is touched:
nothing is created for a run that is refused. An interrupted or failed run
keeps the frames it completed and the manifest, so the next run resumes; an
older video is replaced only by a run that completed every frame.
"""

from __future__ import annotations

import collections
import hashlib
import json
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_folder, atomic_path, check_output_file, check_output_folder, remove_stale_parts
from .errors import CavisError, CavisFailure
from .lock import locked_folder
from .scene import scene_to_dict
from .video import write_mp4
from .automaton import CloudAutomaton
from .automaton.bitplane import unpack
from .metaball import MetaballSet
from .render import make_renderer
from .render.auto import MARCHERS, AutoRenderer
from .render.background import background_image
from .render.bounds import check_render
from .render.camera import EyeCamera
from .render.image import scene_exposure, warn_clipping, write_npy, write_png

__all__ = [
    "render_animation", "SequentialExecutor", "Timeline", "FrameSource", "simulate_cld", "write_video",
    "VIDEO_FORMATS", "MANIFEST", "frame_methods", "methods_label", "frame_path", "linear_path", "linear_done",
]

MANIFEST = "cavis-render.json"
VIDEO_FORMATS = ("mp4", "gif", "none")


def scene_hash(scene):
    """Return a short hex digest identifying everything that affects the frames."""
    text = json.dumps(scene_to_dict(scene), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Timeline:
    """Which automaton steps each frame shows.

    Attributes
    ----------
    n_frames : int
    fps : int
    warmup_steps : int
    steps_per_frame : float
        Automaton steps per frame (``steps_per_second / fps``).
    """

    n_frames: int
    fps: int
    warmup_steps: int
    steps_per_frame: float

    @classmethod
    def from_scene(cls, scene, n_frames=None):
        """Build the time line of ``scene.animation`` (optionally only its first ``n_frames``)."""
        an = scene.animation
        total = max(1, round(an.duration * an.fps))
        if n_frames is not None:
            if n_frames < 1:
                raise CavisError(f"number of frames must be >= 1, got {n_frames}")
            total = min(total, n_frames)
        return cls(total, an.fps, an.warmup_steps, an.steps_per_second / an.fps)

    def step_and_weight(self, frame):
        """Return ``(step, w)``: frame ``frame`` lies between ``step`` and ``step + 1``."""
        s = self.warmup_steps + frame * self.steps_per_frame
        step = math.floor(s + 1e-9)
        w = s - step
        if w < 1e-9:
            w = 0.0
        return step, w

    @property
    def last_step(self):
        """The last automaton step any frame needs (inclusive)."""
        step, w = self.step_and_weight(self.n_frames - 1)
        return step + (1 if w > 0 else 0)


def simulate_cld(scene, last_step, *, automaton=None):
    """Run the scene's automaton and return the ``cld`` lattice of every step.

    Parameters
    ----------
    scene : cavis.scene.Scene
    last_step : int
        Run until this step (inclusive); index ``s`` of the result is step ``s``.
    automaton : cavis.automaton.CloudAutomaton, optional
        Start from this automaton (at step 0) instead of a fresh one.

    Returns
    -------
    list of numpy.ndarray
        Packed bit-planes of ``cld`` (see :mod:`cavis.automaton.bitplane`), compact
        enough to keep every step of a long animation.
    """
    ca = automaton if automaton is not None else CloudAutomaton(scene.lattice.shape, scene=scene)
    out = [ca.planes["cld"].copy()]
    for _ in range(last_step):
        ca.step()
        out.append(ca.planes["cld"].copy())
    return out


class FrameSource:
    """Metaballs of each frame, built from the packed ``cld`` of each step.

    Metaball sets of a step are cached (two consecutive frames usually share
    both ends of their interval).

    Parameters
    ----------
    scene : cavis.scene.Scene
    cld_steps : list of numpy.ndarray
        Packed ``cld`` per step, as from :func:`simulate_cld`.
    timeline : Timeline
    """

    def __init__(self, scene, cld_steps, timeline):
        self.scene = scene
        self.digest = scene_hash(scene)  # recorded in each frame (frame_done)
        self.cld_steps = cld_steps
        self.timeline = timeline
        self._cache = {}

    def _set_of_step(self, step):
        if step not in self._cache:
            if len(self._cache) > 4:
                self._cache.pop(min(self._cache))
            lat = self.scene.lattice
            cld = unpack(self.cld_steps[step], lat.shape[0])
            self._cache[step] = MetaballSet.from_lattice(
                cld, self.scene.metaball.radius, spacing=lat.spacing, origin=lat.origin
            )
        return self._cache[step]

    def metaballs(self, frame):
        """Return the :class:`~cavis.metaball.MetaballSet` shown in ``frame``."""
        step, w = self.timeline.step_and_weight(frame)
        a = self._set_of_step(step)
        if w == 0.0:
            return a
        return MetaballSet.interpolate(a, self._set_of_step(step + 1), w)


def frame_methods(scene, source, frames):
    """How each of ``frames`` is drawn: ``{"method": ..., "march_weight": w}`` per frame.

    The method is the scene's renderer, or for ``"auto"`` the one its
    :class:`~cavis.render.auto.Estimate` of the frame names (``"blend"``: both,
    cross-faded with the march's share ``march_weight``).
    """
    name = scene.render.renderer
    if name != "auto":
        weight = 1.0 if name in MARCHERS else 0.0
        return [{"method": name, "march_weight": weight} for _ in frames]

    chooser = AutoRenderer(scene)  # makes no renderer until it renders
    out = []
    for frame in frames:
        est = chooser.choose(source.metaballs(frame))
        out.append({"method": est.method, "march_weight": round(est.march_weight, 6)})
    return out


def methods_label(methods):
    """The progress bar's label, the methods of ``methods`` and their counts: ``"frames (40 vtk, 30 blend)"``."""
    counts = collections.Counter(m["method"] for m in methods)  # in the order first seen
    return "frames (" + ", ".join(f"{n} {name}" for name, n in counts.items()) + ")"


def frame_path(out_dir, frame):
    """Path of frame number ``frame`` under ``out_dir``."""
    return Path(out_dir) / "frames" / f"frame_{frame:05d}.png"


def linear_path(out_dir, frame):
    """Path of the linear radiance of frame ``frame`` under ``out_dir`` (``render_animation(..., linear=True)``)."""
    return frame_path(out_dir, frame).with_suffix(".npy")


def linear_done(path, width, height):
    """Whether ``path`` is a whole ``.npy`` of a frame's radiance: float32, ``(height, width, 3)``, every byte there.

    Reads the header only (``numpy.lib.format``), and the file's size.
    """
    from numpy.lib import format as npy

    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False
        with open(path, "rb") as fh:
            version = npy.read_magic(fh)
            header = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
            shape, fortran, dtype = header(fh)
            start = fh.tell()
            size = os.fstat(fh.fileno()).st_size
    except (OSError, ValueError):
        return False
    return (shape == (height, width, 3) and not fortran and dtype == np.dtype("<f4")
            and size == start + height * width * 3 * 4)


#: the first bytes of every PNG, and its closing chunk (length 0, IEND, CRC)
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"
#: bytes read from the start of a frame: its chunks before the pixels fit in them
_PNG_HEAD = 4096
#: the PNG text key under which a frame records the hash of its scene
SCENE_KEY = "cavis:scene"


def frame_done(path, width, height, digest=None):
    """Whether ``path`` is a complete frame: a regular file holding a whole PNG of ``width`` x ``height``.

    Reads the signature, the size in the header chunk, the chunks before the
    pixels and the closing chunk (a truncated or foreign file fails), not
    the pixels. With ``digest``, the frame must also say it shows that scene
    (the ``cavis:scene`` text the frame loop writes): a frame of another
    scene of the same size does not count.
    """
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):  # before open: a FIFO would block it
            return False
        with open(path, "rb") as fh:
            head = fh.read(_PNG_HEAD)
            fh.seek(-len(_PNG_END), os.SEEK_END)
            tail = fh.read()
    except OSError:
        return False
    ok = (head[:8] == _PNG_SIGNATURE and head[12:16] == b"IHDR"
          and int.from_bytes(head[16:20], "big") == width and int.from_bytes(head[20:24], "big") == height
          and tail == _PNG_END)
    return ok and (digest is None or _png_texts(head).get(SCENE_KEY) == digest)


def _png_texts(head):
    """The tEXt chunks (key -> value) among the first bytes ``head`` of a PNG, up to its first IDAT."""
    texts, pos = {}, 8
    while pos + 8 <= len(head):
        length, kind = int.from_bytes(head[pos:pos + 4], "big"), head[pos + 4:pos + 8]
        if kind == b"IDAT":
            break
        if kind == b"tEXt":
            key, _, value = head[pos + 8:pos + 8 + length].partition(b"\0")
            texts[key.decode("latin-1")] = value.decode("latin-1")
        pos += 12 + length
    return texts


def _check_frame_paths(out_dir):
    """Refuse a frame path that is taken by something other than a file (a folder, a FIFO ...)."""
    frames = Path(out_dir) / "frames"
    check_output_folder(frames, what="frames folder")
    if not frames.is_dir():
        return
    for entry in os.scandir(frames):
        if (entry.name.startswith("frame_") and entry.name.endswith((".png", ".npy"))
                and not entry.is_file(follow_symlinks=False)):
            kind = "a symbolic link" if entry.is_symlink() else "a folder" if entry.is_dir() else "a special file"
            raise CavisError(f"{entry.path!r} is not a frame file ({kind}); remove it first")


def _manifest(out_dir):
    """What ``DIR/cavis-render.json`` holds: None without one, a dict when it is cavis's, else anything else."""
    path = Path(out_dir) / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return "unreadable"


#: every name a render folder holds (a folder replaced by ``--overwrite`` may hold nothing else)
OWNED = frozenset({MANIFEST, "frames/frame_*.png", "frames/frame_*.npy",
                   *(f"animation.{fmt}" for fmt in VIDEO_FORMATS if fmt != "none")})


def _of_another_scene(out_dir, digest):
    """Whether ``out_dir`` holds a render of another scene (or a manifest that is not cavis's)."""
    old = _manifest(out_dir)
    return old is not None and (not isinstance(old, dict) or old.get("scene_hash") != digest)


def _check_manifest(out_dir, digest, size):
    if _of_another_scene(out_dir, digest):
        what = "frames of another scene" if isinstance(_manifest(out_dir), dict) else f"a {MANIFEST} that is not cavis's"
        raise CavisError(f"{str(out_dir)!r} holds {what}; replace it (overwrite=True, cavis render --overwrite) "
                         "or render into another folder")
    _write_manifest(out_dir, digest, size)


def _write_manifest(out_dir, digest, size, methods=None, exposure=None):
    """``cavis-render.json``: the scene's hash, the frame size and, once known, how each frame is drawn and exposed.

    Without ``methods`` (and ``exposure``) those of a manifest of this scene already there are kept.
    """
    path = Path(out_dir) / MANIFEST
    old = _manifest(out_dir)
    if methods is None and isinstance(old, dict) and old.get("scene_hash") == digest:
        methods, exposure = old.get("frames"), old.get("exposure")
    record = {"scene_hash": digest, "width": size[0], "height": size[1]}
    if methods is not None:
        record["frames"] = methods
    if exposure is not None:
        record["exposure"] = exposure
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(record) + "\n")


def write_video(out_dir, n_frames, fps, fmt="mp4"):
    """Assemble ``frames/frame_*.png`` into ``animation.mp4`` or ``animation.gif``.

    Returns
    -------
    pathlib.Path or None
        The video written, or ``None`` for ``fmt="none"``.
    """
    import imageio.v2 as imageio

    if fmt not in VIDEO_FORMATS:
        raise CavisError(f"unknown video format {fmt!r} (known: {', '.join(VIDEO_FORMATS)})")
    if fmt == "none":
        return None
    path = Path(out_dir) / f"animation.{fmt}"
    frames = (imageio.imread(frame_path(out_dir, f)) for f in range(n_frames))
    with atomic_path(path) as tmp:
        if fmt == "mp4":  # ffmpeg's exit status checked, its words captured (a full disk is one line)
            write_mp4(tmp, frames, fps, quality=8)
        else:
            with imageio.get_writer(tmp, format="GIF", duration=1000.0 / fps, loop=0) as writer:
                for img in frames:
                    writer.append_data(img)
    return path


def write_frame(out_dir, frame, image, exposure, source, linear=False):
    """Write a rendered frame atomically: its linear radiance first when ``linear``, then the PNG.

    The PNG comes last, so a frame whose PNG is whole has its ``.npy`` too
    (:func:`frame_done`, :func:`linear_done`).
    """
    if linear:
        write_npy(linear_path(out_dir, frame), image)
    write_png(frame_path(out_dir, frame), image, exposure=exposure, text={SCENE_KEY: source.digest},
              tone_map=source.scene.render.tone_map)


def render_frame(renderer, source, out_dir, frame, exposure, linear=False):
    """Render one frame and write it atomically (:func:`write_frame`).

    Returns
    -------
    int
        ``frame``, for callers that collect results.
    """
    write_frame(out_dir, frame, renderer.render(source.metaballs(frame)), exposure, source, linear)
    return frame


def render_frames(renderer, source, out_dir, frames, exposure, linear=False):
    """Render ``frames`` in turn, each PNG encoded and written while the next frame renders.

    The encoder (zlib) releases the GIL, so writing frame f overlaps the CPU
    work of frame f + 1; one write is in flight at a time, and a failed write
    raises here. Frames are written even if they exist. The first frame is
    checked for clipping (:func:`cavis.render.image.warn_clipping`).

    Parameters
    ----------
    renderer : object
        With ``render(metaballs)`` returning linear RGB.
    source : FrameSource
    out_dir : str or os.PathLike
        Frames go to :func:`frame_path` under it (its ``frames`` folder must exist).
    frames : iterable of int
    exposure : float
    linear : bool
        Also write each frame's linear radiance (:func:`linear_path`).
    """
    from concurrent.futures import ThreadPoolExecutor

    scene = source.scene
    tone_map = scene.render.tone_map
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="cavis-png") as writer:
        pending = None
        for frame in frames:
            image = renderer.render(source.metaballs(frame))
            if pending is None:
                sky = background_image(scene.background, EyeCamera.from_scene(scene.camera), scene.sun)
                warn_clipping(image, sky, exposure, tone_map)
            else:
                pending.result()
            pending = writer.submit(write_frame, out_dir, frame, image, exposure, source, linear)
        if pending is not None:
            pending.result()


class SequentialExecutor:
    """Frames rendered in turn in this process, by one renderer (the default executor of :func:`render_animation`).

    An executor has ``start(scene, stack)``, which makes what rendering
    needs (a renderer, a cluster) inside the ``contextlib.ExitStack``
    ``stack`` and may refuse the run before its output folder is touched,
    ``render(scene, cld_steps, timeline, out_dir, frames, progress, exposure, linear)``
    and, for ``render.exposure = "auto"``, ``first_frame(scene, cld_steps,
    timeline)``: the radiance of frame 0, which the exposure is metered on.
    :class:`cavis.distributed.DaskExecutor` renders on Dask.

    Parameters
    ----------
    renderer : object, optional
        With ``render(metaballs)`` returning linear RGB; default
        ``make_renderer(scene)``, made at :meth:`start` and closed after the run.
    """

    def __init__(self, renderer=None):
        self.renderer = renderer

    def start(self, scene, stack):
        """Make the scene's renderer (checks its GL limits), unless one was given or made."""
        if self.renderer is None:
            self.renderer = stack.enter_context(make_renderer(scene))
            stack.callback(setattr, self, "renderer", None)

    def first_frame(self, scene, cld_steps, timeline):
        """The linear radiance of the animation's frame 0 (what ``render.exposure = "auto"`` meters)."""
        return self.renderer.render(FrameSource(scene, cld_steps, timeline).metaballs(0))

    def render(self, scene, cld_steps, timeline, out_dir, frames, progress=True, exposure=None, linear=False):
        """Render ``frames`` in turn (``render_frames``); ``progress``: a bar, labeled by it when it is a str.

        ``exposure``: that of every frame (default ``render.exposure``, which must then be a number);
        ``linear``: also write each frame's linear radiance.
        """
        from tqdm import tqdm

        source = FrameSource(scene, cld_steps, timeline)
        label = progress if isinstance(progress, str) else "frames"
        render_frames(self.renderer, source, out_dir, tqdm(frames, desc=label, unit="frame", disable=not progress),
                      scene.render.exposure if exposure is None else exposure, linear)


def _complete(out_dir, frame, size, digest, linear):
    """Whether frame ``frame`` of the scene ``digest`` is whole in ``out_dir``: its PNG, and its radiance when ``linear``."""
    return frame_done(frame_path(out_dir, frame), *size, digest) and (
        not linear or linear_done(linear_path(out_dir, frame), *size))


def _todo(out_dir, n_frames, digest, size, linear=False):
    """Whether a run would render anything, judged without touching the folder (the manifest is checked again under the lock)."""
    old = _manifest(out_dir)
    if not (isinstance(old, dict) and old.get("scene_hash") == digest):
        return True
    return any(not _complete(out_dir, f, size, digest, linear) for f in range(n_frames))


def render_animation(scene, out_dir, *, n_frames=None, video="mp4", progress=True, overwrite=False,
                     executor=None, linear=False):
    """Render the scene's animation into ``out_dir``; skip frames already there.

    Parameters
    ----------
    scene : cavis.scene.Scene
    out_dir : str or os.PathLike
    n_frames : int, optional
        Render only the first ``n_frames`` frames.
    video : {"mp4", "gif", "none"}
    progress : bool
        Show a progress bar (tqdm) on stderr, labeled with how many frames
        each method draws (:func:`methods_label`).
    overwrite : bool
        Replace a render of a different scene found in ``out_dir``: the new
        render is made in a folder beside it and takes its place in one step
        when it is whole (video included), so until then, or if it fails or is
        stopped, the old render is there as it was. The folder may hold
        nothing but a render (``cavis.pipeline.OWNED``).
    executor : SequentialExecutor or cavis.distributed.DaskExecutor, optional
        Who renders the frames; default a :class:`SequentialExecutor` with
        the scene's renderer.
    linear : bool
        Also write each frame's linear radiance, before exposure and tone
        map, as ``frames/frame_NNNNN.npy`` (float32, (height, width, 3), row 0
        at the top; :func:`linear_path`). A frame is complete only with both
        files: a rerun with ``linear`` adds the radiance to a render without.

    Returns
    -------
    dict
        ``frames`` (paths), ``rendered`` (how many were rendered now, the rest
        were already complete), ``video`` (path or None) and ``exposure``
        (that of the frames, metered for ``render.exposure = "auto"``; None
        when nothing was rendered and the folder does not record it). How
        each frame is drawn and its exposure are recorded in the folder's
        ``cavis-render.json`` (``frames``: :func:`frame_methods`; ``exposure``).
    """
    import contextlib

    if video not in VIDEO_FORMATS:
        raise CavisError(f"unknown video format {video!r} (known: {', '.join(VIDEO_FORMATS)})")
    if n_frames is not None and n_frames < 1:
        raise CavisError(f"n_frames must be >= 1, got {n_frames}")

    check_render(scene)  # the render's memory and work, before anything exists
    executor = SequentialExecutor() if executor is None else executor
    out_dir = Path(out_dir).absolute()  # workers elsewhere (Dask) must write here, not in their own folder
    timeline = Timeline.from_scene(scene, n_frames)
    size = (scene.camera.width, scene.camera.height)
    digest = scene_hash(scene)
    check_output_folder(out_dir)
    _check_frame_paths(out_dir)
    check_output_file(out_dir / MANIFEST, what="manifest")
    if video != "none":
        check_output_file(out_dir / f"animation.{video}", what="video")
    with contextlib.ExitStack() as stack:
        # what can fail goes first: the renderer (GL limits) or the cluster, then the folder
        replacing = overwrite and _of_another_scene(out_dir, digest)
        started = replacing or _todo(out_dir, timeline.n_frames, digest, size, linear)
        if started:
            executor.start(scene, stack)
        if replacing:  # the other scene's render stays whole until the new one is: built beside it, swapped in
            target = stack.enter_context(atomic_folder(out_dir, OWNED, what="--out"))
        else:
            stack.enter_context(locked_folder(out_dir))
            target = out_dir
        _check_manifest(target, digest, size)
        (target / "frames").mkdir(exist_ok=True)
        for folder in (target, target / "frames"):  # a dead run's temporary files: we hold the lock
            remove_stale_parts(folder)
        for stale in [*(target / "frames").glob(".frame_*.part.png"), *(target / "frames").glob(".frame_*.part.npy")]:
            stale.unlink()
        todo = [f for f in range(timeline.n_frames) if not _complete(target, f, size, digest, linear)]
        exposure = _manifest(target).get("exposure") if isinstance(_manifest(target), dict) else None
        if todo:
            if not started:  # frames went missing since the first look
                executor.start(scene, stack)
            cld_steps = simulate_cld(scene, timeline.last_step)
            methods = frame_methods(scene, FrameSource(scene, cld_steps, timeline), range(timeline.n_frames))
            label = methods_label([methods[f] for f in todo])
            exposure = scene_exposure(scene, lambda: executor.first_frame(scene, cld_steps, timeline))
            executor.render(scene, cld_steps, timeline, target, todo, label if progress else False, exposure=exposure,
                            linear=linear)
            missing = [f for f in todo if not _complete(target, f, size, digest, linear)]
            if missing:
                raise CavisFailure(f"{len(missing)} frame(s) were reported rendered but are not in "
                                   f"{str(out_dir / 'frames')!r}: {missing[:10]}")
            _write_manifest(target, digest, size, methods, exposure)  # once every frame is whole: a stopped run changes none
        written = write_video(target, timeline.n_frames, timeline.fps, video)
        path = None if written is None else out_dir / written.name  # where it is once swapped in
    return {
        "frames": [frame_path(out_dir, f) for f in range(timeline.n_frames)],
        "rendered": len(todo),
        "video": path,
        "exposure": exposure,
    }
