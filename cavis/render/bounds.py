"""What a render needs, estimated from the scene alone and refused in one line before any output exists.

Like the automaton's memory check (``cavis simulate``), each estimate is
made from the scene's numbers before any work and compared with a bound:

memory
    The image's buffers (:func:`image_bytes`: each renderer's per-pixel
    arrays, measured, plus the frame loop's copies) and, for the
    light-volume marchers, the light volume (:func:`volume_bytes`, its grid
    as large as the lattice allows). Compared with the memory available
    now when a render starts (:func:`check_render`), with the machine's
    whole memory when a scene is validated (:func:`check_work`).
march samples
    A ray of the light-volume marchers takes at most
    :data:`~cavis.render.march.MAX_SAMPLES` samples, and the NumPy march
    at most :data:`MAX_NUMPY_SAMPLES` in a frame (:func:`march_samples`).
path-tracing work
    Mitsuba's paths of a frame against the time of the variant that would
    trace them (:func:`cavis.render.mitsuba.check_paths`): checked by
    :func:`check_work` with the variant this machine chooses, before a
    render's folder or cluster exists (the workers of a local Dask cluster
    choose the same one), and again by
    :class:`~cavis.render.mitsuba.MitsubaRenderer` with its own.

Every bound refuses (:class:`~cavis.errors.CavisError`, exit 2 before any
output) rather than warns: past a memory bound the run would end in a
MemoryError or ``std::bad_alloc`` after its folder exists, past a sample
bound a ray would be cut short (a wrong image) or a frame would take hours;
a warning on stderr of a run that goes on regardless helps no one, and the
message says what to change. The estimates are upper bounds (every lattice
cell cloudy, every ray across the volume's diagonal): the bounds sit well
above what the shipped scenes need.

The per-pixel figures were measured with ``tracemalloc`` (the NumPy
renderers) and the resident set (VTK's and Mitsuba's own buffers) on
images of 256 x 192 to 2048 x 1536 of a 24 x 24 x 6 scene, as the growth
per added pixel, and rounded up.
"""

from __future__ import annotations

import math

from ..errors import CavisError
from ..limits import check_memory
from ..scene import RENDERER_BYTES_PER_PIXEL, check_image, image_bytes  # the scene's: validation checks the image
from .grid import lattice_grid_shape, samples_per_cell
from .march import MAX_SAMPLES
from .mitsuba import check_paths, require_mitsuba, use_variant

__all__ = ["RENDERER_BYTES_PER_PIXEL", "VOLUME_BYTES_PER_POINT", "MAX_NUMPY_SAMPLES", "image_bytes", "volume_bytes",
           "march_samples", "check_image", "check_work", "check_render"]

#: memory per light-volume grid point, by ``optics.scattering``: the float64 density and sun depth
#: and their float32 copies (21 bytes measured), the multiple-scattering fields (60 measured),
#: and the GL marcher's float32 RGBA textures; single scattering with ``optics.sky_light`` holds
#: the same fields as "multiple" (the sky's among them) and is budgeted as it is
VOLUME_BYTES_PER_POINT = {"single": 64, "multiple": 128}

#: the renderers that march a light volume ("auto" does in thick frames)
MARCHERS = ("numpy-march", "vtk-march", "auto")

#: most samples of one frame of the NumPy march (measured 0.7-0.9 million samples a second on
#: two cores: about 10 minutes)
MAX_NUMPY_SAMPLES = 5 * 10**8


def _volume_shape(scene):
    lat = scene.lattice
    return lattice_grid_shape(lat.shape, lat.spacing, scene.metaball.radius, scene.render.volume_samples)


def volume_bytes(scene):
    """Bytes of the marchers' light volume of ``scene``, its grid as large as its lattice allows (0 for other renderers)."""
    if scene.render.renderer not in MARCHERS:
        return 0
    fields = "multiple" if scene.optics.sky_light else scene.optics.scattering
    return math.prod(_volume_shape(scene)) * VOLUME_BYTES_PER_POINT[fields]


def march_samples(scene):
    """Samples of a ray across the light volume's diagonal, and of a frame in which every ray does.

    Returns
    -------
    per_ray, per_frame : int
    """
    lat, radius = scene.lattice, scene.metaball.radius
    shape = _volume_shape(scene)
    spacing = lat.spacing / samples_per_cell(scene.render.volume_samples, radius, lat.spacing)
    diagonal = spacing * math.sqrt(sum((n - 1) ** 2 for n in shape))
    per_ray = math.ceil(diagonal / (scene.render.march_step * radius))
    return per_ray, per_ray * scene.camera.width * scene.camera.height


def check_work(scene):
    """Refuse, in one line naming its scene key, a render of ``scene`` that could not run or finish here now.

    The module's estimates, the image's by :func:`check_image` (Mitsuba's
    need ``cavis[mitsuba]`` where the render starts). Not a
    part of :func:`cavis.scene.validate`: the light volume and the samples
    are bounded for the worst frame (every cell cloudy, every ray across the
    volume), which ``"auto"`` may never march, so a scene is refused for
    them only when it is about to render.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Its values already in range.

    Raises
    ------
    CavisError
    """
    r, cam = scene.render, scene.camera
    check_image(scene, available=True)
    if r.renderer == "mitsuba":
        check_paths(scene, use_variant(require_mitsuba()))
    if r.renderer not in MARCHERS:
        return
    shape = _volume_shape(scene)
    check_memory(volume_bytes(scene), f"scene: render.volume_samples: a light volume of up to "
                                      f"{'x'.join(map(str, shape))} points ({r.volume_samples} per D)", available=True)
    per_ray, per_frame = march_samples(scene)
    if per_ray > MAX_SAMPLES:
        raise CavisError(
            f"scene: render.march_step: {r.march_step:g} of D is up to {per_ray:.3g} samples a ray across the "
            f"light volume, more than the {MAX_SAMPLES} a ray takes (it would stop short)")
    if r.renderer == "numpy-march" and per_frame > MAX_NUMPY_SAMPLES:
        raise CavisError(
            f"scene: render.march_step: {r.march_step:g} of D at {cam.width}x{cam.height} is up to "
            f"{per_frame:.3g} samples a frame for the NumPy march, more than {MAX_NUMPY_SAMPLES:.3g} (about "
            "10 minutes): take a larger step, a smaller image or render.renderer = \"vtk-march\"")


def check_render(scene):
    """Check ``scene`` as a render about to start needs: its work against the memory available now.

    Where ``cavis render`` and :func:`cavis.render.make_renderer` start. The
    scene's values were checked when it was made (:class:`cavis.scene.Scene`).

    Raises
    ------
    CavisError
    """
    check_work(scene)
