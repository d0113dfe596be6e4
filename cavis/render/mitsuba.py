"""The reference for every scattering order: a cavis scene rendered by Mitsuba 3's volumetric path tracer.

Needs the optional extra (``pip install 'cavis[mitsuba]'``). Each part of
the scene maps onto Mitsuba 3 as follows:

density
    rho (eq. 6) on the grid of :func:`cavis.render.lightvolume.density_grid`
    with :data:`SAMPLES_PER_RADIUS` points per metaball radius D (spacing
    D/8; coarser only where the float32 grid would pass
    :data:`MAX_GRID_BYTES`). A ``gridvolume`` maps its N texels onto [0, 1]
    with texel centers at (i + 0.5) / N, so its box runs half a spacing
    outside the first and last grid points: texel i then sits on grid point
    i and Mitsuba's trilinear filter interpolates between the same points
    as the light volume does. Measured on the paper scene, the grid's bias
    in the mean radiance is +0.3 % at D/8 (+1 % at D/4, +3.9 % at D/2).
medium
    ``heterogeneous``: ``sigma_t`` the grid scaled by kappa, ``albedo``
    omega, the scene's phase function (``isotropic``; ``hg`` for
    Henyey-Greenstein, with the same sign of g; Cornette-Shanks as a
    ``tabphase`` of :data:`TABPHASE_SIZE` values regular in cos(theta)).
    The extinction is grey (``has_spectral_extinction = False``): Mitsuba's
    default divides ``exp(-majorant t)`` by its own pdf in float32 and
    returns 0 for free flights longer than about 87 / majorant.
sun
    a ``directional`` emitter along the sunlight's direction of travel with
    irradiance :func:`cavis.render.sun.sun_irradiance` per channel (both
    are power per unit area normal to the beam).
sky
    the background as an emitter: ``constant``, or an ``envmap`` of
    :func:`cavis.render.background.background_radiance`. With
    ``optics.scattering = "single"`` (the paper's model) the sky is only
    *seen* through the clouds and never lights them, as in every other
    renderer: the sky is then a second render of the directly visible
    emitters alone (``max_depth = 1``), added to the sun's; with
    ``optics.sky_light`` that second render lights the clouds with the sky
    scattered once (``max_depth = 2``), whatever ``render.max_order`` the
    sun's render has. With ``"multiple"`` the sky lights the clouds in
    every order (up to ``render.max_order``), in the one render.
camera
    ``perspective`` with cavis's vertical field of view, or
    ``orthographic``; ``near_clip`` at cavis's near plane (rays start
    where the other renderers' do); a ``box`` pixel filter, so each pixel
    is the mean over its area (cavis's other renderers take one ray through
    its center: on the paper scene the two differ by 3 % relative RMSE at
    64 x 48). Where the eye lies in the grid's box the medium's cube grows
    around it and the sensor starts inside the medium.
integrator
    ``volpath`` with ``max_depth = render.max_order + 1`` (Mitsuba counts
    scattering events; 2 is single scattering) or -1 for every order, and
    no Russian roulette (no extra noise; with omega <= 1 every path ends
    by escaping or at the depth).

Mitsuba's variant is the first that runs of :data:`VARIANTS`, or the one
named by the environment variable ``CAVIS_MITSUBA_VARIANT``: ``cuda_ad_rgb``
needs a CUDA GPU, ``llvm_ad_rgb`` libLLVM :data:`MIN_LLVM` or newer (Debian's
``libllvm19``; ``DRJIT_LIBLLVM_PATH`` names it if Dr.Jit finds an older one
first), ``scalar_rgb`` runs anywhere. With one seed and
one variant a scene renders to the same image every time.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import CavisError
from ._base import Renderer
from .background import background_radiance
from .camera import EyeCamera
from .lightvolume import density_grid
from .optics import scene_phase
from .sun import light_direction, sun_irradiance

#: Mitsuba variants tried in turn, fastest first
VARIANTS = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")

#: grid points per metaball radius D tried for the density, finest first
SAMPLES_PER_RADIUS = (8, 4, 2)

#: the largest float32 density grid chosen (Mitsuba keeps its own copy)
MAX_GRID_BYTES = 256 * 2**20

#: entries of the Cornette-Shanks table, regular in cos(theta): 8192 resolve the forward peak
#: of g = 0.9 with about 25 entries over its half width
TABPHASE_SIZE = 8192

#: rows x columns of the sky's environment map (the sky depends on the elevation only)
ENVMAP_SHAPE = (512, 8)

#: the oldest libLLVM the ``llvm`` variants accept: with Debian bookworm's LLVM 15 (the one Mesa
#: loads) Dr.Jit aborts the whole process in instruction selection; LLVM 19 (``libllvm19``) is tested
MIN_LLVM = (19, 0)

#: ``rr_depth`` beyond any path's length: no Russian roulette
NO_ROULETTE = 1 << 30

#: path vertices a second per core of the ``scalar`` variants, measured (about 1e5 on two cores, on
#: the 24 x 24 x 6 test scene at orders 2 ... all); the JIT variants run in parallel over the
#: whole image, many times faster, and are not bounded here
SCALAR_VERTICES_PER_CORE_SECOND = 5e4

#: longest frame :func:`~cavis.render.mitsuba.check_paths` lets the ``scalar`` variants start, in estimated seconds
MAX_FRAME_SECONDS = 300


def expected_order(scene):
    """The mean number of scattering events of a path, estimated from the scene alone.

    At most ``render.max_order``; a path ends on absorption after
    ``1 / (1 - omega)`` events on average; in a cloud of optical size tau
    = kappa D (a metaball at density 1) a diffusing path scatters about
    tau^2 times before it escapes, plus the first event. Measured on the
    24 x 24 x 6 test scene: about 6 and 28 at kappa 1 and 4 (estimated 5 and 65).
    """
    opt, r = scene.optics, scene.render
    order = 1.0 + (opt.kappa * scene.metaball.radius) ** 2
    if opt.albedo < 1.0:
        order = min(order, 1.0 / (1.0 - opt.albedo))
    return order if r.max_order is None else min(order, float(r.max_order))


def path_vertices(scene):
    """Path vertices of a frame: pixels x ``render.spp`` x (:func:`expected_order` + the sky's pass, where there is one).

    The sky's pass takes one vertex a path, two where it lights the clouds (``optics.sky_light``).
    """
    sky_pass = 0 if scene.optics.scattering == "multiple" or _black(scene.background) else 1 + scene.optics.sky_light
    return scene.camera.width * scene.camera.height * scene.render.spp * (expected_order(scene) + sky_pass)


def check_paths(scene, variant):
    """Refuse, in one line, a frame the ``scalar`` variant ``variant`` would trace for more than :data:`MAX_FRAME_SECONDS`.

    A refusal, not a warning: such a render goes on for hours a frame
    (and an animation for days) where a JIT variant, fewer paths, a
    smaller image or a bounded ``render.max_order`` does the same in
    minutes; the message names them.

    Raises
    ------
    CavisError
    """
    if not variant.startswith("scalar"):
        return
    seconds = path_vertices(scene) / (SCALAR_VERTICES_PER_CORE_SECOND * (os.cpu_count() or 1))
    if seconds > MAX_FRAME_SECONDS:
        r, cam = scene.render, scene.camera
        order = "none" if r.max_order is None else r.max_order
        raise CavisError(
            f"scene: render.spp: {r.spp} paths a pixel at {cam.width}x{cam.height} (render.max_order {order}) "
            f"would take about {seconds:.3g} s a frame on Mitsuba's {variant}, more than {MAX_FRAME_SECONDS} s: "
            "lower render.spp, the image size or render.max_order, or use llvm_ad_rgb or cuda_ad_rgb")


def require_mitsuba():
    """Import Mitsuba 3, or refuse in one line naming the extra to install.

    Returns
    -------
    module
        ``mitsuba``, its variant not yet chosen.

    Raises
    ------
    CavisError
        Without the optional dependency.
    """
    try:
        import mitsuba
    except ImportError as exc:
        raise CavisError("render.renderer = \"mitsuba\" needs Mitsuba 3: pip install 'cavis[mitsuba]' "
                         f"({exc})") from None
    return mitsuba


def use_variant(mi, variant=None):
    """Set Mitsuba's variant: ``variant``, ``$CAVIS_MITSUBA_VARIANT`` or the first of :data:`VARIANTS` that runs."""
    wanted = variant or os.environ.get("CAVIS_MITSUBA_VARIANT")
    if wanted:
        if wanted not in mi.variants():
            raise CavisError(f"Mitsuba variant {wanted!r} is not available (available: {', '.join(mi.variants())})")
        mi.set_variant(wanted)
        return wanted
    for name in VARIANTS:
        if name not in mi.variants():
            continue
        try:
            mi.set_variant(name)
            if not name.startswith("scalar"):  # the JIT variants fail only at their first kernel
                import drjit as dr

                dr.eval(dr.arange(mi.Float, 4) + 1)
                if name.startswith("llvm") and tuple(dr.detail.llvm_version())[:2] < MIN_LLVM:
                    continue
            return name
        except Exception:  # noqa: BLE001 - no libLLVM or no GPU: try the next one
            continue
    raise CavisError(f"no Mitsuba variant of {', '.join(VARIANTS)} runs here")


def choose_samples(metaballs):
    """Grid points per D: the finest of :data:`SAMPLES_PER_RADIUS` whose float32 grid fits :data:`MAX_GRID_BYTES`."""
    radius = float(metaballs.radius)
    lo, hi = metaballs.bounds()
    extent = np.asarray(hi) - np.asarray(lo)
    for n in SAMPLES_PER_RADIUS:
        spacing = radius / n
        if metaballs.lattice is not None:  # the lattice grid's spacing divides the cell
            h = metaballs.lattice.spacing
            spacing = h / max(1, int(np.ceil(n * h / radius - 1e-9)))
        if 4 * np.prod(np.ceil(extent / spacing) + 3) <= MAX_GRID_BYTES:
            return n
    return SAMPLES_PER_RADIUS[-1]


def _box(mi, lo, hi, cube=False):
    """Transform of the unit cube [0, 1]^3 (``cube``: Mitsuba's cube [-1, 1]^3) onto the box [lo, hi]."""
    T = mi.ScalarTransform4f
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if cube:
        return T().translate(((lo + hi) / 2).tolist()) @ T().scale(((hi - lo) / 2).tolist())
    return T().translate(lo.tolist()) @ T().scale((hi - lo).tolist())


def phase_dict(optics):
    """The Mitsuba phase function of a :class:`cavis.scene.Optics`."""
    if optics.phase == "isotropic":
        return {"type": "isotropic"}
    if optics.phase == "henyey-greenstein":
        return {"type": "hg", "g": float(optics.g)}
    mu = np.linspace(-1.0, 1.0, TABPHASE_SIZE)  # cos(theta) = 1 is forward, as in cavis
    return {"type": "tabphase", "values": ", ".join(f"{v:.9g}" for v in scene_phase(optics, mu))}


def sky_dict(mi, background, sun=None):
    """The environment emitter of a :class:`cavis.scene.Background` (the physical sky needs the ``sun``)."""
    if background.kind == "constant":
        return {"type": "constant", "radiance": {"type": "rgb", "value": [float(c) for c in background.color]}}
    rows, cols = ENVMAP_SHAPE
    # envmap texel (j, i): theta = pi (j + 0.5) / rows from its up axis, phi = 2 pi (i + 0.5) / cols,
    # local direction (sin phi sin theta, cos theta, -cos phi sin theta)
    theta = np.pi * (np.arange(rows) + 0.5) / rows
    phi = 2 * np.pi * (np.arange(cols) + 0.5) / cols
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    local = np.stack([np.sin(ph) * np.sin(th), np.cos(th), -np.cos(ph) * np.sin(th)], axis=-1)
    turn = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # the map's up to cavis's +z
    image = background_radiance(background, local @ turn.T, sun).astype(np.float32)
    to_world = mi.ScalarTransform4f(np.block([[turn, np.zeros((3, 1))], [np.zeros((1, 3)), 1.0]]).tolist())
    return {"type": "envmap", "bitmap": mi.Bitmap(image), "to_world": to_world}


def _black(background):
    if background.kind == "sky":
        return False
    colors = [background.color] if background.kind == "constant" else [background.horizon, background.zenith]
    return max(max(c) for c in colors) == 0.0


def sensor_dict(mi, camera, spp, inside_medium=False):
    """The Mitsuba sensor of an :class:`~cavis.render.camera.EyeCamera` with ``spp`` samples per pixel."""
    T = mi.ScalarTransform4f
    look = T().look_at(origin=camera.position.tolist(), target=(camera.position + camera.forward).tolist(),
                       up=camera.up.tolist())
    film = {"type": "hdrfilm", "width": camera.width, "height": camera.height, "pixel_format": "rgb",
            "component_format": "float32", "rfilter": {"type": "box"}}
    out = {"near_clip": float(camera.near), "far_clip": 1e7, "film": film,
           "sampler": {"type": "independent", "sample_count": int(spp)}}
    if camera.perspective:
        fov = float(np.degrees(2.0 * np.arctan(camera.tan_half_fov)))
        out.update(type="perspective", fov=fov, fov_axis="y", to_world=look)
    else:  # Mitsuba's orthographic image spans x in [-1, 1] and y in [-1 / aspect, 1 / aspect]
        s = camera.parallel_scale * camera.aspect
        out.update(type="orthographic", to_world=look @ T().scale([s, s, 1.0]))
    if inside_medium:
        out["medium"] = {"type": "ref", "id": "cloud"}
    return out


def _eye_points(camera):
    """The points the medium's cube must hold when it holds the eye: the eye, an orthographic near rectangle."""
    points = [camera.position]
    if not camera.perspective:
        hx, hy = camera.half_extent
        for sx in (-1, 1):
            for sy in (-1, 1):
                points.append(camera.position + sx * hx * camera.right + sy * hy * camera.up
                              + camera.near * camera.forward)
    return np.array(points)


class MitsubaRenderer(Renderer):
    """Every order of scattering (or up to ``render.max_order``), by Mitsuba 3's ``volpath``.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Reads ``optics`` (``scattering`` and ``sky_light`` decide whether the sky lights the
        clouds), ``sun``, ``camera``, ``background`` and ``render.max_order``,
        ``render.spp``.
    seed : int, optional
        Seed of Mitsuba's sampler; default ``scene.seeding.seed`` (0 without
        one). Two seeds give two independent estimates, from which the
        noise of one follows.
    variant : str, optional
        A Mitsuba variant (default: :func:`~cavis.render.mitsuba.use_variant`'s choice).

    Raises
    ------
    CavisError
        Without ``cavis[mitsuba]`` installed, for an unavailable variant, or
        for a frame the ``scalar`` variant could not trace in reasonable
        time (:func:`~cavis.render.mitsuba.check_paths`).
    """

    def __init__(self, scene, *, seed=None, variant=None):
        self._mi = require_mitsuba()
        self.variant = use_variant(self._mi, variant)
        check_paths(scene, self.variant)
        self.scene = scene
        self.seed = int(seed if seed is not None else (scene.seeding.seed or 0))
        self.camera = EyeCamera.from_scene(scene.camera)

    def scene_dict(self, *, max_order, sun=True, sky=True, grid=None):
        """The Mitsuba scene (for ``mitsuba.load_dict``) of a density grid lit by the sun and/or the sky.

        ``max_order``: the highest scattering order, None for all, 0 for the
        emitters seen directly; ``grid``: ``(values, origin, spacing)`` as
        :func:`~cavis.render.lightvolume.density_grid` returns (None: no medium).
        """
        mi, opt, cam = self._mi, self.scene.optics, self.camera
        depth = -1 if max_order is None else int(max_order) + 1
        out = {"type": "scene", "integrator": {"type": "volpath", "max_depth": depth, "rr_depth": NO_ROULETTE}}
        inside = False
        if grid is not None and opt.kappa > 0:
            values, origin, spacing = grid
            lo = origin - 0.5 * spacing
            hi = origin + spacing * (np.asarray(values.shape) - 0.5)
            data = np.ascontiguousarray(np.transpose(values, (2, 1, 0))[..., None], dtype=np.float32)
            out["cloud"] = {
                "type": "heterogeneous", "scale": float(opt.kappa), "albedo": float(opt.albedo),
                "phase": phase_dict(opt), "has_spectral_extinction": False,
                "sigma_t": {"type": "gridvolume", "data": mi.TensorXf(data), "to_world": _box(mi, lo, hi),
                            "filter_type": "trilinear", "wrap_mode": "clamp"},
            }
            eye = _eye_points(cam)
            inside = bool(np.any(np.all((eye > lo - cam.near) & (eye < hi + cam.near), axis=1)))
            if inside:  # the cube grows around the eye, which then starts in the medium
                points = np.vstack([lo, hi, eye])
                pad = 1e-3 * float(np.max(hi - lo)) + cam.near
                lo, hi = points.min(axis=0) - pad, points.max(axis=0) + pad
            out["bounds"] = {"type": "cube", "to_world": _box(mi, lo, hi, cube=True), "bsdf": {"type": "null"},
                             "interior": {"type": "ref", "id": "cloud"}}
        out["sensor"] = sensor_dict(mi, cam, self.scene.render.spp, inside)
        if sun and self.scene.sun.intensity > 0:
            out["sun"] = {"type": "directional", "direction": light_direction(self.scene.sun).tolist(),
                          "irradiance": {"type": "rgb", "value": sun_irradiance(self.scene.sun).tolist()}}
        if sky and not _black(self.scene.background):
            out["sky"] = sky_dict(mi, self.scene.background, self.scene.sun)
        return out

    def render(self, metaballs):
        """Trace ``render.spp`` paths per pixel.

        Parameters
        ----------
        metaballs : cavis.metaball.MetaballSet

        Returns
        -------
        numpy.ndarray
            (H, W, 3) float32 linear RGB, row 0 at the top.
        """
        mi = self._mi
        max_order = self.scene.render.max_order
        grid = density_grid(metaballs, choose_samples(metaballs)) if len(metaballs) else None
        multiple = self.scene.optics.scattering == "multiple"
        passes = [dict(max_order=max_order, sun=True, sky=multiple)]
        if not multiple and not _black(self.scene.background):
            # the sky seen through the clouds, and with optics.sky_light its light scattered once
            passes.append(dict(max_order=1 if self.scene.optics.sky_light else 0, sun=False, sky=True))
        image = np.zeros((self.camera.height, self.camera.width, 3), np.float32)
        for k, kwargs in enumerate(passes):
            loaded = mi.load_dict(self.scene_dict(grid=grid, **kwargs))
            image += np.asarray(mi.render(loaded, spp=self.scene.render.spp, seed=2 * self.seed + k),
                                dtype=np.float32)[..., :3]
        return image
