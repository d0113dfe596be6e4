"""From linear radiance to 8-bit sRGB pictures.

The radiance is multiplied by ``exposure``, tone-mapped (``tone_map``: ``"none"`` or Narkowicz's
fit of the ACES filmic curve over its limit, :func:`tone_map_curve`), clipped to [0, 1] and
encoded with colour-science's sRGB transfer function, rounded to the nearest of 256 codes
(docs/method.md, 'Exposure and sRGB'); the renderers' linear radiance is unchanged.

Evaluating the transfer function per pixel costs more than rendering a frame,
so :func:`to_srgb8` uses its inverse once instead: the linear value at which
the code changes from k to k + 1 is ``cctf_decoding((k + 0.5) / 255)``. A
table over ``2**16`` equal cells of [0, 1] holds the code at each cell's
start and the one threshold that can fall inside the cell (the thresholds
are at least 3e-4 apart, the cells 1.5e-5 wide), so a pixel's code is one
table look-up and one comparison: the same code as encoding directly, except
for values within rounding of a threshold.
"""

from __future__ import annotations

import functools

import numpy as np

from ..atomic import atomic_path
from ._color import colour_science
from ..errors import CavisError, CavisWarning
from .background import background_image
from .camera import EyeCamera
from ..scene import AUTO_EXPOSURE, TONE_MAPS

__all__ = ["TONE_MAPS", "tone_map_curve", "to_srgb8", "write_png", "cloud_mask", "clipped_fraction",
           "warn_clipping", "CLIP_WARN_FRACTION", "write_npy", "auto_exposure", "scene_exposure"]


CLIP_WARN_FRACTION = 0.01
"""Share of the cloud pixels at the top code above which :func:`warn_clipping` warns (issue 27)."""

TOP_CODE_RADIANCE = ((254.5 / 255 + 0.055) / 1.055) ** 2.4
"""The linear value from which sRGB encodes to code 255 (IEC 61966-2-1)."""

ACES_FIT = (2.51, 0.03, 2.43, 0.59, 0.14)
"""Narkowicz's (2015) fit a, b, c, d, e of the filmic curve (:func:`tone_map_curve`; the clouds' composite too)."""

_CELLS = 1 << 16


@functools.lru_cache(maxsize=1)
def _srgb_table():
    """(code at each cell start, threshold inside each cell or +inf), see the module."""
    colour = colour_science()

    thresholds = np.asarray(colour.cctf_decoding((np.arange(255) + 0.5) / 255.0, function="sRGB"))
    starts = np.arange(_CELLS, dtype=np.float64) / _CELLS
    base = np.searchsorted(thresholds, starts, side="right").astype(np.uint8)
    inside = np.full(_CELLS, np.inf, dtype=np.float64)
    cell = np.floor(thresholds * _CELLS).astype(np.int64)
    exact = thresholds * _CELLS != cell  # a threshold on a cell start is already in base
    inside[cell[exact]] = thresholds[exact]
    return base, inside


def tone_map_curve(x, tone_map="filmic"):
    """The tone curve ``tone_map`` at exposed radiance ``x`` (array, >= 0): ``"none"`` returns ``x``.

    ``"filmic"``: Narkowicz's ACES fit over its limit (docs/method.md, 'Exposure and sRGB'), in [0, 1).
    """
    _check_tone_map(tone_map)
    if tone_map == "none":
        return x
    a, b, c, d, e = ACES_FIT
    x = np.maximum(x, 0.0)
    return x * (a * x + b) / (x * (c * x + d) + e) * (c / a)


def _check_tone_map(tone_map):
    if tone_map not in TONE_MAPS:
        raise CavisError(f"image: unknown tone map {tone_map!r} (known: {', '.join(TONE_MAPS)})")


def to_srgb8(linear, exposure=1.0, tone_map="none"):
    """Encode a linear RGB image as 8-bit sRGB.

    Parameters
    ----------
    linear : array_like
        Shape (H, W, 3), linear RGB; NaN counts as 0.
    exposure : float
        Multiplier (> 0) applied before encoding.
    tone_map : str
        One of :data:`TONE_MAPS`, applied after ``exposure`` (:func:`tone_map_curve`);
        ``"none"`` gives the bytes cavis always wrote.

    Returns
    -------
    numpy.ndarray
        Shape (H, W, 3), uint8.

    Raises
    ------
    CavisError
        If the image is not (H, W, 3), ``exposure`` is not a positive finite number
        or ``tone_map`` is unknown.
    """
    linear = np.asarray(linear)
    if linear.ndim != 3 or linear.shape[2] != 3:
        raise CavisError(f"image: expected an (H, W, 3) array, got shape {linear.shape}")
    if not (np.isfinite(exposure) and exposure > 0):
        raise CavisError(f"image: exposure must be a finite number > 0, got {exposure!r}")
    _check_tone_map(tone_map)
    scaled = np.nan_to_num(linear * np.float64(exposure), nan=0.0, posinf=1.0, neginf=0.0)
    if tone_map != "none":
        scaled = tone_map_curve(scaled, tone_map)
    np.clip(scaled, 0.0, 1.0, out=scaled)
    base, inside = _srgb_table()
    cell = np.minimum((scaled * _CELLS).astype(np.intp), _CELLS - 1)
    code = base[cell]
    code += scaled >= inside[cell]
    return code


def _png_color_chunks(text=None):
    """``PngInfo`` with the chunks that say the pixels are sRGB (and ``text``: key -> value, as tEXt chunks).

    ``sRGB`` (rendering intent 0, perceptual), and the ``gAMA`` and ``cHRM``
    values the PNG specification (section 11.3.3.5) asks writers of sRGB to
    add for decoders that do not know the sRGB chunk.
    """
    import struct

    from PIL.PngImagePlugin import PngInfo

    info = PngInfo()
    info.add(b"sRGB", b"\x00")
    info.add(b"gAMA", struct.pack(">I", 45455))
    white_and_primaries = (31270, 32900, 64000, 33000, 30000, 60000, 15000, 6000)
    info.add(b"cHRM", struct.pack(">8I", *white_and_primaries))
    for key, value in (text or {}).items():
        info.add_text(key, value)
    return info


def write_png(path, linear, exposure=1.0, text=None, tone_map="none"):
    """Write a linear RGB image as an sRGB PNG (with its sRGB chunk), atomically (temporary name, then rename).

    Parameters
    ----------
    path : str or os.PathLike
    linear : array_like
        Shape (H, W, 3), linear RGB, row 0 at the top.
    exposure : float
        See :func:`to_srgb8`.
    text : dict of str, optional
        Written as PNG tEXt chunks before the pixels (the frame loop records its scene there).
    tone_map : str
        See :func:`to_srgb8`.
    """
    import imageio.v3 as iio

    pixels = to_srgb8(linear, exposure, tone_map)
    # encoded in memory, then written in one call: a full disk is one OSError, and no
    # half-closed image plugin is left to complain when it is collected
    # (zlib level 3: half the time of the default 6 for files ~20 % larger)
    data = iio.imwrite("<bytes>", pixels, extension=".png", compress_level=3, pnginfo=_png_color_chunks(text))
    with atomic_path(path, suffix=".png") as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def cloud_mask(linear, background):
    """(H, W) bool: the pixels where the clouds change the background-only image ``background`` (H, W, 3).

    The renderers give no coverage, so a cloud pixel is one whose radiance
    differs from the background's by more than float32 rounding (1e-4,
    plus 1e-4 of the background's value).
    """
    linear = np.nan_to_num(np.asarray(linear, dtype=np.float64))
    background = np.asarray(background, dtype=np.float64)
    return np.any(np.abs(linear - background) > 1e-4 * (1.0 + np.abs(background)), axis=-1)


def clipped_fraction(linear, background, exposure=1.0, tone_map="none"):
    """The cloud pixels that reach the top code 255 in a channel: ``(clipped, cloud)`` pixel counts.

    Parameters
    ----------
    linear : array_like
        (H, W, 3), the frame.
    background : array_like
        (H, W, 3), the same view without clouds
        (:func:`cavis.render.background.background_image`).
    exposure, tone_map
        As for :func:`to_srgb8`.
    """
    cloud = cloud_mask(linear, background)
    top = np.any(to_srgb8(linear, exposure, tone_map) == 255, axis=-1)
    return int(np.count_nonzero(top & cloud)), int(np.count_nonzero(cloud))


def warn_clipping(linear, background, exposure=1.0, tone_map="none", limit=CLIP_WARN_FRACTION):
    """Warn (one line, :class:`~cavis.errors.CavisWarning`) if more than ``limit`` of the cloud pixels clip.

    Returns
    -------
    float
        The clipped share of the cloud pixels (0 without clouds).
    """
    import warnings

    clipped, cloud = clipped_fraction(linear, background, exposure, tone_map)
    share = clipped / cloud if cloud else 0.0
    if share > limit:
        hint = "lower render.exposure" + (' or set render.tone_map = "filmic"' if tone_map == "none" else "")
        warnings.warn(f"{100 * share:.1f} % of the cloud pixels ({clipped} of {cloud}) clip (code 255 in a channel) "
                      f"at exposure {exposure:g}, tone map {tone_map}: {hint}", CavisWarning, stacklevel=2)
    return share


def write_npy(path, linear):
    """Write a frame's linear radiance, (H, W, 3) float32, as a NumPy ``.npy`` file, atomically.

    The float counterpart of :func:`write_png`: no exposure, no tone map, no
    clipping (``numpy.load`` reads it back; row 0 at the top).
    """
    linear = np.asarray(linear)
    if linear.ndim != 3 or linear.shape[2] != 3:
        raise CavisError(f"image: expected an (H, W, 3) array, got shape {linear.shape}")
    with atomic_path(path, suffix=".npy") as tmp:
        with open(tmp, "wb") as fh:
            np.save(fh, linear.astype(np.float32, copy=False), allow_pickle=False)


def auto_exposure(linear, background=None, tone_map="none", percentile=99.0, key=0.5):
    """An exposure for one frame: for ``"none"``, the largest with at most ``100 - percentile`` % of pixels clipping.

    ``"none"``: ``w / q`` with ``w`` = 0.9911, the radiance that encodes to
    code 255 (``TOP_CODE_RADIANCE``), and ``q`` the ``percentile`` of the pixels' largest
    channel (among the cloud pixels when ``background``, the background-only
    image, is given; all pixels when there are none). ``"filmic"``: the
    photographic key of Reinhard et al. (2002): ``key`` over the geometric
    mean of the luminance (Rec. 709 weights) of the same pixels, the curve's
    shoulder taking the highlights. The default key 0.5, 1.5 stops above
    Reinhard's middle grey 0.18, is for the cloud pixels: a bright subject,
    placed high as photographers place snow and cloud. Per frame; :func:`scene_exposure`
    takes one frame's for ``render.exposure = "auto"``. 1 for a black image.
    """
    _check_tone_map(tone_map)
    linear = np.nan_to_num(np.asarray(linear, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    pixels = linear.reshape(-1, 3)
    if background is not None:
        cloud = cloud_mask(linear, background).ravel()
        if cloud.any():
            pixels = pixels[cloud]
    pixels = np.maximum(pixels, 0.0)
    if tone_map == "none":
        q = float(np.percentile(pixels.max(axis=1), percentile))
        return TOP_CODE_RADIANCE / q if q > 0 else 1.0
    lum = pixels @ np.array([0.2126, 0.7152, 0.0722])
    lit = lum[lum > 0]
    if lit.size == 0:
        return 1.0
    return float(key / np.exp(np.mean(np.log(lit))))


def scene_exposure(scene, first_frame, background=None):
    """The exposure every frame of ``scene`` is encoded with.

    ``render.exposure`` when it is a number. For ``"auto"``, the meter
    :func:`auto_exposure` (under the scene's ``render.tone_map``) read once,
    on the cloud pixels of the animation's first frame: every frame takes
    that value (docs/method.md, 'Exposure and sRGB', says why).

    Parameters
    ----------
    scene : cavis.scene.Scene
    first_frame : array_like or callable
        (H, W, 3) linear radiance of the first frame, or a function of no
        arguments that renders it (called only for ``"auto"``).
    background : array_like, optional
        (H, W, 3), the same view without clouds; default the scene's
        background seen from its camera.

    Returns
    -------
    float
        > 0.
    """
    exposure = scene.render.exposure
    if exposure != AUTO_EXPOSURE:
        return float(exposure)
    image = first_frame() if callable(first_frame) else first_frame
    if background is None:
        background = background_image(scene.background, EyeCamera.from_scene(scene.camera), scene.sun)
    return auto_exposure(image, background, scene.render.tone_map)
