"""The scene: every setting a cavis command reads, as plain frozen dataclasses.

A scene is loaded from TOML (:func:`load_scene`, :func:`scene_from_toml`) or
built in Python, and written back with :func:`scene_to_toml`. It is validated
when it is made (:class:`Scene`), before any work starts: unknown keys, wrong
types, non-finite numbers and values beyond the bounds of :mod:`cavis.limits`
raise a one-line :class:`~cavis.errors.CavisError` naming the key. A scene file
is laid over the paper's scene, ``cavis/data/paper.toml``, the one home of the
defaults (:func:`default_scene`, :func:`scene_from_dict`); the dataclasses'
defaults are the neutral parts of a scene built in Python (docs/guide/scenes.md,
'Scenes', 'Every table and key').
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import reprlib
import tomllib
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import get_args, get_origin, get_type_hints

from .errors import CavisError
from .limits import (
    IMAGE_BYTES_PER_PIXEL,
    MAX_COORDINATE,
    MAX_FRAMES,
    MAX_IMAGE_SIDE,
    MAX_ORDER,
    MAX_RADIUS_CELLS,
    MAX_SCENE_BYTES,
    MAX_SEED,
    MAX_SPP,
    MAX_STEPS,
    SUN_BYTES_PER_PIXEL,
    TEXTURE_BYTES_PER_TEXEL,
    automaton_bytes,
    check_input_file,
    check_memory,
    check_shape,
    check_t_ext,
    words_per_row,
)


__all__ = [
    "Scene", "Lattice", "Seeding", "ControlPoint", "Keyframe", "Metaball", "Optics", "Sun", "Camera",
    "Background", "Render", "Animation", "default_scene", "load_scene", "scene_from_toml", "scene_to_toml",
    "scene_from_dict", "scene_to_dict", "validate",
]


# The name lists a scene's keys take, each defined here alone: validation reads
# them, and so do the modules that implement the names (and the command line).

#: the lattice boundaries (``lattice.boundary``): cells outside read 0, or x and y wrap around
BOUNDARIES = ("zero", "periodic-xy")

#: the phase functions a scene can name (``optics.phase``)
PHASES = ("isotropic", "henyey-greenstein", "cornette-shanks")

#: the scattering models of ``optics.scattering``
SCATTERING = ("single", "multiple")

#: the kinds of background (``background.kind``)
BACKGROUNDS = ("constant", "gradient", "sky")

#: the tone maps applied before the sRGB encoding (``render.tone_map``), see :mod:`cavis.render.image`
TONE_MAPS = ("none", "filmic")

#: the scenes shipped in ``cavis/data`` (:func:`default_scene`), the paper's first
BUILT_IN_SCENES = ("paper", "realistic")

#: the word of ``render.exposure`` that meters each animation once (:func:`cavis.render.image.scene_exposure`)
AUTO_EXPOSURE = "auto"

#: the range of ``background.turbidity`` (the Preetham sky's fit, :mod:`cavis.render.sky`)
TURBIDITY_RANGE = (2.0, 10.0)

#: the renderers (``render.renderer``): name -> (module, class), built by :func:`cavis.render.make_renderer`
RENDERERS = {
    "auto": ("cavis.render.auto", "AutoRenderer"),
    "vtk": ("cavis.render.vtk_billboard", "VTKBillboardRenderer"),
    "vtk-march": ("cavis.render.vtk_march", "VTKMarchRenderer"),
    "numpy": ("cavis.render.billboard", "NumpyBillboardRenderer"),
    "numpy-march": ("cavis.render.march", "NumpyMarchRenderer"),
    "groundtruth": ("cavis.render.groundtruth", "GroundTruthRenderer"),
    "mitsuba": ("cavis.render.mitsuba", "MitsubaRenderer"),
}

#: the renderers of single scattering alone, refused with ``optics.scattering = "multiple"``
SINGLE_SCATTERING_ONLY = ("groundtruth",)

#: the sun passes (``render.sun_pass``), see :mod:`cavis.render.sunpass`
SUN_PASSES = ("paper", "slabs", "exact")

#: when the ``"paper"`` pass reads a metaball's light (``render.sun_read``): after or before its own billboard
SUN_READS = ("after", "before")

#: the eye pass's color buffers (``render.framebuffer``), see :mod:`cavis.render._vtk.framebuffer`
FRAMEBUFFERS = ("float32", "uint8")

# The memory of a scene's image, checked when it is validated (check_image); the
# render's other bounds, checked when it starts, are in cavis.render.bounds.

#: memory per image pixel of each renderer's own arrays (rays, the march's sums, the NumPy billboards'
#: fragments, GL's read-back RGBA and depth, Mitsuba's film), measured (1381, 618, 814, 119, 232, 64
#: bytes) and rounded up; "auto" holds both VTK renderers. Issue 31, 14 spheres a pixel: ground truth
#: 579 (a band of rows at a time), NumPy billboards 1268, the VTK render 190-202 with the loop's 64
RENDERER_BYTES_PER_PIXEL = {
    "numpy": 1536,
    "numpy-march": 768,
    "groundtruth": 1024,
    "vtk": 160,
    "vtk-march": 256,
    "auto": 160 + 256,
    "mitsuba": 96,
}


# --------------------------------------------------------------------------
# dataclasses
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Keyframe:
    """A control point's values at one automaton step.

    Attributes
    ----------
    step : float
        Automaton step at which these values hold; values between keyframes
        are interpolated linearly in time, and held before the first and
        after the last.
    position : tuple of float
        Position in world units.
    p_hum, p_act, p_ext : float
        Probability, per step and per unlocked cell, that the bit turns 0 -> 1.
    radius : float or None
        Radius of influence in world units; ``None`` means unlimited.
    """

    step: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    p_hum: float = 0.0
    p_act: float = 0.0
    p_ext: float = 0.0
    radius: float | None = None


@dataclass(frozen=True)
class ControlPoint:
    """A control point: one or more keyframes, sorted by step.

    In TOML either the keys of a :class:`Keyframe` directly (a static point)
    or a list ``[[seeding.control.keyframes]]``.
    """

    keyframes: tuple[Keyframe, ...] = ()

    def __post_init__(self):
        # sorted here, so that a point built in Python is too, and a message names a keyframe by its sorted index
        try:
            keyframes = tuple(sorted(self.keyframes, key=lambda kf: kf.step))
        except (TypeError, AttributeError):
            return  # not keyframes with comparable steps: left for validation to refuse, or for the caller's own types
        object.__setattr__(self, "keyframes", keyframes)


@dataclass(frozen=True)
class Lattice:
    """Lattice size and rules.

    Attributes
    ----------
    shape : tuple of int
        (nx, ny, nz), each >= 1.
    spacing : float
        Cell spacing h in world units.
    origin : tuple of float
        World position of lattice point (0, 0, 0).
    t_ext : int
        Cloud lifetime T_ext in steps (0: the plain rules).
    boundary : str
        ``"zero"`` or ``"periodic-xy"``.
    meters_per_unit : float
        Meters in one world unit: the ``units`` of a run's x, y and z
        (``"100 m"``). It scales nothing in the model, which has no
        length of its own. The default, 100, makes the paper scene's
        lattice an 8 km square and its cloud layer (z from 8 to 17) a
        cumulus layer from 0.8 to 1.7 km, the heights of fair-weather cumulus.
    """

    shape: tuple[int, int, int] = (80, 80, 10)
    spacing: float = 1.0
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    t_ext: int = 0
    boundary: str = "zero"
    meters_per_unit: float = 100.0


@dataclass(frozen=True)
class Seeding:
    """Probabilities of turning hum, act, ext on, and the random seed.

    Attributes
    ----------
    seed : int or None
        Seed of the ``numpy.random.Generator``; ``None`` draws fresh entropy.
    background : tuple of float
        (p_hum, p_act, p_ext) far from every control point.
    control : tuple of ControlPoint
        The control points.
    """

    seed: int | None = 0
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    control: tuple[ControlPoint, ...] = ()


@dataclass(frozen=True)
class Metaball:
    """Metaball settings.

    Attributes
    ----------
    radius : float
        Effective radius D in world units.
    """

    radius: float = 2.0


@dataclass(frozen=True)
class Optics:
    """The physical model shared by every renderer.

    Attributes
    ----------
    kappa : float
        Extinction coefficient of cloud particles, per world unit at density 1.
    albedo : float
        Single-scattering albedo omega in [0, 1].
    phase : str
        ``"isotropic"``, ``"henyey-greenstein"`` or ``"cornette-shanks"``.
    g : float
        Asymmetry parameter in (-1, 1) of the anisotropic phase functions.
    scattering : str
        ``"single"`` (the paper's model: sunlight scattered once; the sky is
        seen through the clouds and lights them only with ``sky_light``) or
        ``"multiple"`` (every order, and the sky's light: approximated by
        the fast renderers, :mod:`cavis.render.multiple`, traced by ``"mitsuba"``).
    sky_light : bool
        Whether the sky lights the clouds in single scattering: its light
        scattered once, isotropically, after crossing the column depths to
        the zenith (upper hemisphere) and the ground (lower;
        :func:`cavis.render.multiple.sky_first_order`). Off in the paper's
        model; ``"multiple"`` implies it, whatever this key says. The
        ``"groundtruth"`` renderer refuses it (``"mitsuba"`` with
        ``render.max_order = 1`` is its reference).
    """

    kappa: float = 1.0
    albedo: float = 1.0
    phase: str = "henyey-greenstein"
    g: float = 0.5
    scattering: str = "single"
    sky_light: bool = False


@dataclass(frozen=True)
class Sun:
    """The sun.

    Attributes
    ----------
    elevation, azimuth : float
        Direction *towards* the sun in degrees; azimuth 0 along +x, 90 along +y.
    color : tuple of float or None
        Irradiance in linear RGB; ``None`` computes it from a black body
        reddened by the air mass at this elevation.
    intensity : float
        Scale applied to ``color``.
    """

    elevation: float = 40.0
    azimuth: float = 60.0
    color: tuple[float, float, float] | None = None
    intensity: float = 1.0


@dataclass(frozen=True)
class Camera:
    """The eye.

    Attributes
    ----------
    projection : str
        ``"perspective"`` or ``"orthographic"``.
    position, focal_point, up : tuple of float
        World position, the point looked at, the view-up direction.
    fov : float
        Vertical field of view in degrees (perspective).
    parallel_scale : float
        Half the image height in world units (orthographic).
    width, height : int
        Image size in pixels, at most 16384 a side; the image's buffers
        (``RENDERER_BYTES_PER_PIXEL`` of ``render.renderer``, plus 64, a
        pixel) must fit this machine's memory and, when a render starts, the
        memory available.
    """

    projection: str = "perspective"
    position: tuple[float, float, float] = (40.0, -75.0, 2.0)
    focal_point: tuple[float, float, float] = (40.0, 40.0, 12.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov: float = 45.0
    parallel_scale: float = 40.0
    width: int = 400
    height: int = 300


@dataclass(frozen=True)
class Background:
    """What is seen where no cloud is.

    Attributes
    ----------
    kind : str
        ``"constant"`` (``color``), ``"gradient"`` (``horizon`` to ``zenith``
        by the view ray's elevation) or ``"sky"``: the daylight of Preetham,
        Shirley and Smits (1999) lit by the scene's sun, in the unit of its
        ``intensity`` so that one exposure fits clouds and sky
        (:mod:`cavis.render.sky`).
    color, horizon, zenith : tuple of float
        Linear RGB.
    turbidity : float
        The ``"sky"``'s haze, in [2, 10]: 2 very clear, 3 clear, 6 hazy.
    """

    kind: str = "gradient"
    color: tuple[float, float, float] = (0.25, 0.4, 0.7)
    horizon: tuple[float, float, float] = (0.55, 0.7, 0.9)
    zenith: tuple[float, float, float] = (0.12, 0.25, 0.6)
    turbidity: float = 3.0


@dataclass(frozen=True)
class Render:
    """Renderer options.

    Attributes
    ----------
    renderer : str
        ``"auto"`` (per frame the billboards or the light-volume marcher, by
        the clouds' optical thickness and the phase function's peak:
        :mod:`cavis.render.auto`), ``"vtk"`` (OpenGL billboards),
        ``"vtk-march"`` (OpenGL light-volume ray marcher), ``"numpy"`` and
        ``"numpy-march"`` (their NumPy references), ``"groundtruth"``
        (the single-scattering reference: refused with ``optics.scattering
        = "multiple"``) or ``"mitsuba"`` (Mitsuba 3's path tracer, every
        order: ``pip install 'cavis[mitsuba]'``).
    sun_pass : str
        ``"paper"``, ``"slabs"`` or ``"exact"``.
    sun_read : str
        ``"after"`` (the paper's order) or ``"before"``: when the paper sun pass reads
        the buffer relative to drawing the metaball's own billboard.
    self_shadow : bool
        Whether, in the ``"exact"`` sun pass, a metaball's own density
        attenuates the light it scatters (the exact transmittance to its
        center, half its own chord) or only the other metaballs do (like the
        paper pass reading before its own billboard). Off by default: one
        light value stands for the whole metaball, whose sunlit half scatters
        most, and leaving its own shadow out is closer to the ground truth
        (BENCHMARKS.md).
    slabs : int
        Number of slabs K of the ``"slabs"`` sun pass.
    sun_resolution : int
        Side in pixels of the sun-view buffer of the ``"paper"`` and
        ``"slabs"`` sun passes. 128, the fastest and among the most accurate
        (BENCHMARKS.md), suits lattices of the paper's width (80 cells):
        scale it with the lattice's width.
    levels : int or None
        Texture quantization levels (the paper's 32); ``None``: exact q.
    texture_size : int
        Side of the billboard textures in texels.
    framebuffer : str
        ``"float32"`` or ``"uint8"`` (the 8-bit window, the paper's).
    exposure : float or str
        Multiplier applied before sRGB encoding, or ``"auto"``: a camera-like
        meter (:func:`cavis.render.image.auto_exposure`) reads the first frame
        and every frame takes that value (:func:`cavis.render.image.scene_exposure`;
        docs/method.md, 'Exposure and sRGB').
    tone_map : str
        ``"none"`` (clip at 1) or ``"filmic"`` (Narkowicz's ACES fit, which
        rolls the highlights off): applied after ``exposure`` when 8-bit
        frames are written (:mod:`cavis.render.image`).
    march_step : float
        Step of the light-volume marchers (``"vtk-march"``,
        ``"numpy-march"``, ``"auto"``) as a fraction of D. Refused when a
        render starts if a ray across the light volume's diagonal would take
        more than 65536 steps (:data:`~cavis.render.march.MAX_SAMPLES`), or,
        for ``"numpy-march"``, a frame of such rays more than 5e8 (about 10
        minutes: :data:`~cavis.render.bounds.MAX_NUMPY_SAMPLES`).
    volume_samples : int
        Grid points per metaball radius D, at least, of the marchers' light
        volume (:mod:`cavis.render.lightvolume`): 4 gives 2 per cell for
        D = 2 cells. Refused when a render starts if the volume, as large as
        the lattice allows (64 bytes a point, 128 with ``optics.scattering =
        "multiple"``), exceeds the memory available.
    max_order : int or None
        Highest scattering order the ``"mitsuba"`` renderer traces: 1 is
        single scattering (the ground truth's); ``none``, every order. At
        most 2147483646 (Mitsuba's depth, ``max_order + 1``, is an int32).
    spp : int
        Paths per pixel of the ``"mitsuba"`` renderer (its noise falls as
        1 / sqrt(spp)), at most 2^20. On Mitsuba's ``scalar`` variants a
        render is refused when it starts if a frame's paths (pixels x spp x
        the expected scattering order, bounded by ``max_order``) would take
        more than 300 s on this machine's cores
        (:func:`cavis.render.mitsuba.check_paths`).
    """

    renderer: str = "auto"
    sun_pass: str = "exact"
    sun_read: str = "after"
    self_shadow: bool = False
    slabs: int = 8
    sun_resolution: int = 128
    levels: int | None = None
    texture_size: int = 64
    framebuffer: str = "float32"
    exposure: float | str = 1.0
    tone_map: str = "none"
    march_step: float = 0.25
    volume_samples: int = 4
    max_order: int | None = None
    spp: int = 128


@dataclass(frozen=True)
class Animation:
    """The animation's time line.

    Attributes
    ----------
    duration : float
        Length in seconds.
    fps : int
        Frames per second.
    steps_per_second : float
        Automaton steps per second of animation; frames between two steps
        interpolate the metaball densities.
    warmup_steps : int
        Steps run before the first frame.
    """

    duration: float = 15.0
    fps: int = 24
    steps_per_second: float = 4.0
    warmup_steps: int = 20


@dataclass(frozen=True, repr=False)
class Scene:
    """Everything a cavis command reads.

    Its repr is one short line; :func:`scene_to_dict` gives every value.
    Validated when it is made (:func:`validate`, in ``__post_init__``), in
    Python or by ``dataclasses.replace`` as from a file, so the code that
    takes a scene does not check it again. Its parts (:class:`Lattice`, ...)
    are checked only within a scene, since some checks read several (the
    metaball radius against the lattice spacing, the renderer against the
    scattering). A scene *file* starts from the paper's scene, not from the
    fields' defaults (:func:`scene_from_dict`).
    """

    def __post_init__(self):
        validate(self)

    lattice: Lattice = field(default_factory=Lattice)
    seeding: Seeding = field(default_factory=Seeding)
    metaball: Metaball = field(default_factory=Metaball)
    optics: Optics = field(default_factory=Optics)
    sun: Sun = field(default_factory=Sun)
    camera: Camera = field(default_factory=Camera)
    background: Background = field(default_factory=Background)
    render: Render = field(default_factory=Render)
    animation: Animation = field(default_factory=Animation)

    def __repr__(self):
        lat, cam, r = self.lattice, self.camera, self.render
        return (f"Scene(lattice {'x'.join(map(str, lat.shape))} T_ext {lat.t_ext} {lat.boundary}, "
                f"{len(self.seeding.control)} control point(s), seed {self.seeding.seed}, "
                f"camera {cam.width}x{cam.height}, renderer {r.renderer!r} sun pass {r.sun_pass!r}, "
                f"{self.animation.duration:g} s at {self.animation.fps:g} fps)")

    def replace(self, **sections):
        """Return a copy with whole sections or ``"section.key"`` values replaced.

        Examples
        --------
        >>> s = default_scene().replace(**{"optics.kappa": 5.0})
        >>> s.optics.kappa
        5.0
        """
        parts = {}
        for key, value in sections.items():
            if "." in key:
                sec, name = key.split(".", 1)
                value = dataclasses.replace(parts.get(sec, getattr(self, sec)), **{name: value})
                key = sec
            parts[key] = value
        return dataclasses.replace(self, **parts)  # one new scene, validated once with every change in place


# --------------------------------------------------------------------------
# loading from plain data
# --------------------------------------------------------------------------
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 40
_REPR.maxlevel = 2


#: a short repr of a value for a message (long strings and deep lists cut with "...")
_shown = _REPR.repr


def _fail(where, message):
    raise CavisError(f"scene: {where}: {message}")


def _number(value, where, kind=float):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(where, f"expected a number, got {_shown(value)}")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            _fail(where, f"expected an integer, got {_shown(value)}")
        return int(value)
    value = float(value)
    if not math.isfinite(value):
        _fail(where, f"must be finite, got {_shown(value)}")
    return value


def _convert(value, hint, where):
    """Convert plain TOML data ``value`` to the annotated type ``hint``."""
    origin = get_origin(hint)
    args = get_args(hint)  # of a union, args[0] is the type that is not None (or str)
    if origin is types.UnionType:
        if str in args:  # a number or a word (render.exposure): the section's checks say which words
            return value if isinstance(value, str) else _convert(value, args[0], where)
        if value is None or (isinstance(value, str) and value.lower() in ("none", "auto")):
            return None
        return _convert(value, args[0], where)
    if hint is bool:
        if not isinstance(value, bool):
            _fail(where, f"expected true or false, got {_shown(value)}")
        return value
    if hint is float:
        return _number(value, where)
    if hint is int:
        return _number(value, where, int)
    if hint is str:
        if not isinstance(value, str):
            _fail(where, f"expected a string, got {_shown(value)}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            _fail(where, f"expected a list, got {_shown(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            _fail(where, f"expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if dataclasses.is_dataclass(hint):
        return _from_dict(hint, value, where)
    raise TypeError(f"unsupported annotation {hint!r}")  # pragma: no cover


def _from_dict(cls, data, where):
    if cls is ControlPoint and isinstance(data, dict) and "keyframes" not in data:
        data = {"keyframes": [data]}  # a static point
    if not isinstance(data, dict):
        _fail(where, f"expected a table, got {_shown(data)}")
    hints = get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        _fail(where, f"unknown key {_shown(unknown[0])} (known: {', '.join(names)})")
    kwargs = {k: _convert(v, hints[k], f"{where}.{k}" if where else k) for k, v in data.items()}
    return cls(**kwargs)


PAPER_TOML = Path(__file__).with_name("data") / "paper.toml"


@functools.cache
def _paper_text():
    return PAPER_TOML.read_text(encoding="utf-8")


@functools.cache
def _paper_data():
    """The paper scene's plain data (read, never changed: :func:`_over` builds new tables)."""
    return tomllib.loads(_paper_text())


def _over(base, data):
    """``data`` laid over ``base``: tables merged key by key, every other value (lists included) replaced."""
    if not (isinstance(base, dict) and isinstance(data, dict)):
        return data
    out = dict(base)
    for key, value in data.items():
        out[key] = _over(base[key], value) if key in base else value
    return out


def scene_from_dict(data):
    """Build and validate a :class:`Scene` from plain nested dicts.

    ``data`` is laid over the paper scene's (:func:`default_scene`), table by
    table and key by key; a list (``[[seeding.control]]``) replaces the paper's
    whole, and a key the paper's file leaves out takes the dataclass's default.

    Parameters
    ----------
    data : dict
        As parsed from TOML.

    Returns
    -------
    Scene

    Raises
    ------
    CavisError
        Unknown keys, wrong types, non-finite numbers or values out of range.
    """
    return _from_dict(Scene, _over(_paper_data(), data), "")  # the keyframes sorted by ControlPoint, validated by Scene


def load_scene(path):
    """Load and validate a scene from a TOML file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Scene

    Raises
    ------
    CavisError
        A missing file, one that is not a regular file (a FIFO would block
        the read), larger than :data:`~cavis.limits.MAX_SCENE_BYTES`, not
        UTF-8, not TOML or nested too deeply to parse, and every bad value
        (:func:`validate`).
    """
    path = Path(path)
    size = check_input_file(path, "scene")  # a regular file, checked before it is opened
    if size > MAX_SCENE_BYTES:
        raise CavisError(
            f"scene {str(path)!r} is {size / 2**20:.3g} MiB, larger than the {MAX_SCENE_BYTES // 2**20} MiB a scene may be"
        )
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CavisError(f"cannot read scene {str(path)!r}: {exc.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CavisError(
            f"scene {str(path)!r} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
    return scene_from_toml(text, where=f"scene {str(path)!r}")


def scene_from_toml(text, where="scene"):
    """Parse and validate a scene from TOML text (the inverse of :func:`scene_to_toml`).

    Parameters
    ----------
    text : str
    where : str
        How a message names the text (``"scene 'S.toml'"``).

    Returns
    -------
    Scene

    Raises
    ------
    CavisError
        Text that is not TOML or nested too deeply to parse, and every bad
        value (:func:`validate`).
    """
    if not isinstance(text, str):
        raise CavisError(f"{where} is not text (got {type(text).__name__})")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CavisError(f"{where} is not valid TOML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise CavisError(f"{where} is nested too deeply to parse") from None
    return scene_from_dict(data)


def scene_to_dict(scene):
    """Return the scene as plain nested dicts (``None`` values omitted)."""

    def clean(obj):
        if isinstance(obj, dict):
            return {k: clean(v) for k, v in obj.items() if v is not None}
        if isinstance(obj, (list, tuple)):
            return [clean(v) for v in obj]
        return obj

    return clean(dataclasses.asdict(scene))


_NUMBER_ARRAY = re.compile(r"\[\n(?:[ ]+[-+0-9.eEinfa]+,\n)+[ ]*\]")


def _toml_data(obj, paper=None):
    """Plain data of a dataclass for TOML: ``None`` omitted where it is the default, else written ``"none"``.

    ``paper``: the same part of the paper's scene, whose values a file without the key gets
    (:func:`scene_from_dict`); without it (a keyframe) the dataclass's defaults.
    """
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if value is None:
                if paper is not None:
                    default = getattr(paper, f.name)
                else:
                    default = f.default_factory() if f.default is dataclasses.MISSING else f.default
                if default is not None:
                    out[f.name] = "none"  # TOML has no null; the loader reads "none" as None
                continue
            part = getattr(paper, f.name) if paper is not None else None
            out[f.name] = _toml_data(value, part if dataclasses.is_dataclass(part) else None)
        return out
    if isinstance(obj, (list, tuple)):
        return [_toml_data(v) for v in obj]
    return obj


def scene_to_toml(scene):
    """Return the scene as TOML text that :func:`scene_from_toml` reads back to an equal scene.

    Every value is written (defaults included), so the text stays the same
    scene when the defaults change. ``None`` is left out where a file without
    the key gets ``None`` (a keyframe's unlimited ``radius``, ``sun.color``)
    and written ``"none"`` where it does not (``seeding.seed``, the paper's 2000).
    """
    import tomli_w

    text = tomli_w.dumps(_toml_data(scene, default_scene()))
    # tomli_w puts each array item on a line of its own: put arrays of numbers on one line
    # (strings are written on one line, so this pattern can only be an array)
    return _NUMBER_ARRAY.sub(lambda m: "[" + ", ".join(m[0][1:-1].replace(",", " ").split()) + "]", text)


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------
def _check(cond, where, message):
    if not cond:
        _fail(where, message)


def _finite_all(obj, where):
    """Reject NaN/inf anywhere (dataclasses built in Python skip _convert)."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            _finite_all(getattr(obj, f.name), f"{where}.{f.name}" if where else f.name)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _finite_all(v, f"{where}[{i}]")
    elif isinstance(obj, float) and not math.isfinite(obj):
        _fail(where, f"must be finite, got {obj!r}")


def _probability(p, where):
    _check(0.0 <= p <= 1.0, where, f"probability must be in [0, 1], got {p!r}")


def _check_lattice(lat):
    check_shape(lat.shape, "scene: lattice.shape")
    _check(0 < lat.spacing <= MAX_COORDINATE, "lattice.spacing", f"must be in (0, {MAX_COORDINATE:g}], got {lat.spacing:g}")
    for i, x in enumerate(lat.origin):
        _check(abs(x) <= MAX_COORDINATE, f"lattice.origin[{i}]", f"must be in [-{MAX_COORDINATE:g}, {MAX_COORDINATE:g}], got {x:g}")
    check_t_ext(lat.t_ext, "scene: lattice.t_ext")
    _check(math.isfinite(lat.meters_per_unit) and 0 < lat.meters_per_unit <= MAX_COORDINATE, "lattice.meters_per_unit",
           f"must be in (0, {MAX_COORDINATE:g}], got {lat.meters_per_unit:g}")
    _check(lat.boundary in BOUNDARIES, "lattice.boundary", f"unknown boundary {_shown(lat.boundary)} (known: {', '.join(BOUNDARIES)})")
    nx, ny, nz = lat.shape
    check_memory(automaton_bytes(lat.shape, lat.t_ext), f"scene: lattice.shape: a {nx}x{ny}x{nz} lattice (T_ext {lat.t_ext})")


def _check_seeding(seeding):
    _check(seeding.seed is None or seeding.seed >= 0, "seeding.seed", f"must be >= 0, got {seeding.seed}")
    _check(seeding.seed is None or seeding.seed <= MAX_SEED, "seeding.seed", f"must be <= {MAX_SEED} (2**63 - 1), got {seeding.seed}")
    for i, p in enumerate(seeding.background):
        _probability(p, f"seeding.background[{i}]")
    for c, cp in enumerate(seeding.control):
        _check(len(cp.keyframes) >= 1, f"seeding.control[{c}]", "needs at least one keyframe")
        for k, kf in enumerate(cp.keyframes):
            where = f"seeding.control[{c}].keyframes[{k}]"
            for name in ("p_hum", "p_act", "p_ext"):
                _probability(getattr(kf, name), f"{where}.{name}")
            _check(kf.radius is None or kf.radius > 0, f"{where}.radius", f"must be > 0, got {kf.radius}")


def _check_metaball(metaball, spacing):
    radius, bound = metaball.radius, MAX_RADIUS_CELLS * spacing
    _check(radius > 0, "metaball.radius", f"must be > 0, got {radius}")
    _check(
        radius <= bound, "metaball.radius",
        f"must be <= {MAX_RADIUS_CELLS} * lattice.spacing ({bound:g}), got {radius:g}: a metaball overlaps "
        "about (2 * radius / spacing)^3 cells, and rendering slows down with that count",
    )


def _check_optics(opt):
    _check(opt.kappa >= 0, "optics.kappa", f"must be >= 0, got {opt.kappa}")
    _check(0 <= opt.albedo <= 1, "optics.albedo", f"must be in [0, 1], got {opt.albedo}")
    _check(opt.phase in PHASES, "optics.phase", f"unknown phase {_shown(opt.phase)} (known: {', '.join(PHASES)})")
    _check(-1 < opt.g < 1, "optics.g", f"must be in (-1, 1), got {opt.g}")
    _check(opt.scattering in SCATTERING, "optics.scattering",
           f"must be one of {', '.join(SCATTERING)}, got {_shown(opt.scattering)}")
    _check(isinstance(opt.sky_light, bool), "optics.sky_light", f"expected true or false, got {_shown(opt.sky_light)}")


def _check_sun(sun):
    _check(0 <= sun.elevation <= 90, "sun.elevation",
           f"must be in [0, 90] degrees, got {sun.elevation}: a sun below the horizon sends no direct light "
           "to the clouds, the only light this model scatters")
    _check(sun.intensity >= 0, "sun.intensity", f"must be >= 0, got {sun.intensity}")
    _check(sun.color is None or min(sun.color) >= 0, "sun.color", "must be >= 0")


def _check_side(pixels, where):
    _check(pixels <= MAX_IMAGE_SIDE, where, f"must be <= {MAX_IMAGE_SIDE} pixels (the usual GL_MAX_TEXTURE_SIZE and GL_MAX_RENDERBUFFER_SIZE of OpenGL), got {pixels}")


def _check_camera(cam):
    projections = ("perspective", "orthographic")
    _check(cam.projection in projections, "camera.projection", f"unknown projection {_shown(cam.projection)} (known: {', '.join(projections)})")
    _check(0 < cam.fov < 180, "camera.fov", f"must be in (0, 180) degrees, got {cam.fov}")
    _check(cam.parallel_scale > 0, "camera.parallel_scale", f"must be > 0, got {cam.parallel_scale}")
    _check(cam.width >= 1 and cam.height >= 1, "camera", f"image size must be >= 1, got {cam.width}x{cam.height}")
    _check_side(cam.width, "camera.width")
    _check_side(cam.height, "camera.height")
    view = [b - a for a, b in zip(cam.position, cam.focal_point)]
    _check(any(abs(v) > 0 for v in view), "camera", "position and focal_point coincide")
    cross = (
        view[1] * cam.up[2] - view[2] * cam.up[1],
        view[2] * cam.up[0] - view[0] * cam.up[2],
        view[0] * cam.up[1] - view[1] * cam.up[0],
    )
    _check(any(abs(c) > 1e-12 for c in cross), "camera.up", "is parallel to the view direction")


def _check_background(bg):
    _check(bg.kind in BACKGROUNDS, "background.kind", f"unknown kind {_shown(bg.kind)} (known: {', '.join(BACKGROUNDS)})")
    for name in ("color", "horizon", "zenith"):
        _check(min(getattr(bg, name)) >= 0, f"background.{name}", "must be >= 0")
    lo, hi = TURBIDITY_RANGE
    _check(lo <= bg.turbidity <= hi, "background.turbidity", f"must be in [{lo:g}, {hi:g}], got {bg.turbidity}")


def _check_render(r):
    _check(r.renderer in RENDERERS, "render.renderer", f"unknown renderer {_shown(r.renderer)} (known: {', '.join(RENDERERS)})")
    _check(r.sun_pass in SUN_PASSES, "render.sun_pass", f"unknown sun pass {_shown(r.sun_pass)} (known: {', '.join(SUN_PASSES)})")
    _check(r.sun_read in SUN_READS, "render.sun_read", f"must be one of {', '.join(SUN_READS)}, got {_shown(r.sun_read)}")
    _check(r.slabs >= 1, "render.slabs", f"must be >= 1, got {r.slabs}")
    _check(r.sun_resolution >= 1, "render.sun_resolution", f"must be >= 1, got {r.sun_resolution}")
    _check_side(r.sun_resolution, "render.sun_resolution")
    side = r.sun_resolution
    check_memory(side * side * SUN_BYTES_PER_PIXEL, f"scene: render.sun_resolution: a {side}x{side} sun view ({SUN_BYTES_PER_PIXEL} bytes a pixel at least)")
    _check(r.levels is None or r.levels >= 1, "render.levels", f"must be >= 1 or none, got {r.levels}")
    _check(r.texture_size >= 2, "render.texture_size", f"must be >= 2, got {r.texture_size}")
    side, levels = r.texture_size, r.levels or 1
    check_memory(levels * side * side * TEXTURE_BYTES_PER_TEXEL, f"scene: render.texture_size: a texture set of {levels} levels of {side}x{side} texels")
    _check(r.framebuffer in FRAMEBUFFERS, "render.framebuffer", f"must be one of {', '.join(FRAMEBUFFERS)}, got {_shown(r.framebuffer)}")
    _check(r.exposure == AUTO_EXPOSURE if isinstance(r.exposure, str)
           else not isinstance(r.exposure, bool) and r.exposure > 0, "render.exposure",
           f"must be > 0 or {AUTO_EXPOSURE!r}, got {_shown(r.exposure)}")
    _check(r.tone_map in TONE_MAPS, "render.tone_map", f"must be one of {', '.join(TONE_MAPS)}, got {_shown(r.tone_map)}")
    _check(r.march_step > 0, "render.march_step", f"must be > 0 (a fraction of D), got {r.march_step}")
    _check(r.volume_samples >= 1, "render.volume_samples", f"must be >= 1, got {r.volume_samples}")
    _check(r.max_order is None or 1 <= r.max_order <= MAX_ORDER, "render.max_order",
           f"must be in [1, {MAX_ORDER}] (Mitsuba's max_depth, max_order + 1, is an int32) or none, got {r.max_order}")
    _check(1 <= r.spp <= MAX_SPP, "render.spp", f"must be in [1, {MAX_SPP}], got {r.spp}")


def _check_scattering(scene):
    """Refuse a renderer that would draw another scattering model than ``optics.scattering`` asks for."""
    r = scene.render.renderer
    multiple = [name for name in RENDERERS if name not in SINGLE_SCATTERING_ONLY]
    _check(scene.optics.scattering != "multiple" or r not in SINGLE_SCATTERING_ONLY, "render.renderer",
           f"{_shown(r)} draws single scattering only, and optics.scattering is \"multiple\": "
           f"use one of {', '.join(multiple)}, or optics.scattering = \"single\"")
    _check(not scene.optics.sky_light or r not in SINGLE_SCATTERING_ONLY, "render.renderer",
           f"{_shown(r)} draws the sun's light alone, and optics.sky_light is true: "
           f"use one of {', '.join(multiple)}, or optics.sky_light = false")


def _check_animation(an, lattice):
    _check(an.duration > 0, "animation.duration", f"must be > 0, got {an.duration}")
    _check(an.fps >= 1, "animation.fps", f"must be >= 1, got {an.fps}")
    _check(an.steps_per_second > 0, "animation.steps_per_second", f"must be > 0, got {an.steps_per_second}")
    _check(0 <= an.warmup_steps <= MAX_STEPS, "animation.warmup_steps", f"must be in [0, {MAX_STEPS}], got {an.warmup_steps}")
    frames = an.duration * an.fps
    _check(frames <= MAX_FRAMES, "animation", f"{an.duration:g} s at {an.fps} fps is {frames:.3g} frames, at most {MAX_FRAMES}")
    frames = max(1, round(frames))
    steps = an.warmup_steps + (frames - 1) * an.steps_per_second / an.fps
    _check(
        steps <= MAX_STEPS, "animation",
        f"needs {steps:.3g} automaton steps ({an.warmup_steps} warm-up steps, then {frames} frames at "
        f"{an.steps_per_second:g} steps per second), at most {MAX_STEPS}",
    )
    kept = math.ceil(steps) + 1  # the packed cld of every step, the first included
    nx, ny, nz = lattice.shape
    check_memory(kept * words_per_row(nx) * ny * nz * 8, f"scene: animation: the packed cloud bits of its {kept} steps")


def validate(scene):
    """Check every value of ``scene``; raise :class:`~cavis.errors.CavisError` on the first bad one.

    Besides types and ranges, the bounds of :mod:`cavis.limits` keep a scene
    from ending in a hang, an overflow or an allocation beyond this
    machine's memory (the message gives the estimate).
    """
    _finite_all(scene, "")
    _check_lattice(scene.lattice)
    _check_seeding(scene.seeding)
    _check_metaball(scene.metaball, scene.lattice.spacing)
    _check_optics(scene.optics)
    _check_sun(scene.sun)
    _check_camera(scene.camera)
    _check_background(scene.background)
    _check_render(scene.render)
    _check_scattering(scene)
    _check_animation(scene.animation, scene.lattice)
    check_image(scene)
    return scene


def image_bytes(scene):
    """Bytes of the image buffers of a frame of ``scene``: its renderer's and the frame loop's."""
    cam = scene.camera
    return cam.width * cam.height * (RENDERER_BYTES_PER_PIXEL[scene.render.renderer] + IMAGE_BYTES_PER_PIXEL)


def check_image(scene, *, available=False):
    """Refuse, in one line, an image of ``scene`` whose buffers (:func:`image_bytes`) exceed the memory.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Its values already in range (:func:`cavis.scene.validate` calls this last).
    available : bool
        Compare with the memory available now (a render about to start)
        instead of the machine's whole memory (a scene).

    Raises
    ------
    CavisError
    """
    cam, name = scene.camera, scene.render.renderer
    per_pixel = RENDERER_BYTES_PER_PIXEL[name] + IMAGE_BYTES_PER_PIXEL
    check_memory(image_bytes(scene), f"scene: camera: a {cam.width}x{cam.height} image for render.renderer "
                                     f"{name!r} ({per_pixel} bytes a pixel)", available=available)


def default_scene(name="paper"):
    """Return a built-in scene: ``"paper"`` (the default) or ``"realistic"``.

    ``"paper"`` (80 x 80 x 10 lattice, 400 x 300 image; ``"auto"`` draws its
    thin clouds with the billboards) is ``cavis/data/paper.toml``, the one home
    of the paper's values, from which every scene file starts
    (:func:`scene_from_dict`). ``"realistic"`` (``cavis/data/realistic.toml``)
    is the paper's scene with multiple scattering, sky light, metered exposure
    and the filmic curve (docs/guide/scenes.md, 'Scenes').

    Raises
    ------
    CavisError
        ``name`` is not one of ``cavis.scene.BUILT_IN_SCENES``.
    """
    if name not in BUILT_IN_SCENES:
        raise CavisError(f"unknown built-in scene {_shown(name)} (known: {', '.join(BUILT_IN_SCENES)})")
    if name == "paper":
        return scene_from_toml(_paper_text(), where=f"scene {str(PAPER_TOML)!r}")
    path = PAPER_TOML.with_name(f"{name}.toml")
    return scene_from_toml(path.read_text(encoding="utf-8"), where=f"scene {str(path)!r}")
