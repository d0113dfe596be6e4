"""The light-volume ray marcher: single scattering through a sampled cloud, in NumPy.

The reference of the OpenGL marcher (:class:`cavis.render._vtk.march.VTKMarchRenderer`), same
model (docs/method.md, 'The light-volume marcher'): each pixel's ray samples the frame's
:class:`~cavis.render.lightvolume.LightVolume` at the midpoints of segments of
``render.march_step * D``, from the near plane or the grid's box to where it leaves the box (or
meets opaque geometry, in a scene), skips empty bricks and stops, opaque, at an optical depth of
:data:`TAU_STOP`. Per pixel it gives the scattered sum S and the optical depth ``tau_view``, and
:func:`compose` the image with the per-pixel terms of :func:`pixel_terms`, made once per renderer.
With multiple scattering, or ``optics.sky_light``, the same march sums the volume's fields W, F
and W_d in place of the sun's transmittance (:mod:`cavis.render.multiple`; W_d with its
direction, :func:`~cavis.render.multiple.diffused_toward`; F alone for the sky's single scattering).
"""

from __future__ import annotations

import numpy as np

from ._base import Renderer
from .background import background_radiance
from .camera import EyeCamera
from .lightvolume import scene_light_volume
from .multiple import diffused_toward, multiple_phase, sky_light
from .optics import FOUR_PI, scene_phase
from .sun import light_direction, sun_irradiance

#: View optical depth at which a ray stops (exp(-10) ~ 4.5e-5).
TAU_STOP = 10.0

#: Most samples one ray takes (a guard against a runaway loop; a ray across 16384 D at step D/4).
MAX_SAMPLES = 1 << 16

#: Samples processed at once by the NumPy march (bounds memory).
SAMPLE_CHUNK = 1 << 21


def box_span(camera, volume, origins, directions):
    """The part of each ray inside the volume's box, from the near plane on.

    Returns
    -------
    t0, t1 : numpy.ndarray
        (M,) ray parameters (world units along the unit direction); t1 <= t0
        where the ray misses the box.
    """
    lo = volume.origin
    hi = volume.origin + volume.spacing * (np.asarray(volume.shape) - 1)
    t0 = camera.near / (directions @ camera.forward)
    t1 = np.full(len(directions), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(3):
            dk = directions[:, k]
            a = (lo[k] - origins[:, k]) / dk
            b = (hi[k] - origins[:, k]) / dk
            flat = dk == 0.0
            outside = flat & ((origins[:, k] < lo[k]) | (origins[:, k] > hi[k]))
            t0 = np.where(flat, t0, np.maximum(t0, np.minimum(a, b)))
            t1 = np.where(flat, t1, np.minimum(t1, np.maximum(a, b)))
            t1 = np.where(outside, -np.inf, t1)  # parallel to this slab and outside it: a miss
    return t0, t1


def pixel_terms(scene, camera, background=None):
    """What the image adds per pixel to the march's sums, which depends on the scene and camera only.

    Parameters
    ----------
    scene : cavis.scene.Scene
    camera : cavis.render.camera.EyeCamera
    background : numpy.ndarray, optional
        (H * W, 3) radiance behind each pixel; default the scene's sky.

    Returns
    -------
    background, light, light_multiple, light_sky, light_diffuse : numpy.ndarray
        (H * W, 3) each (the last two (3,)): the radiance behind the clouds,
        ``omega * phase(theta) * E_sun``, the factor of S, the same with the
        phase of multiple scattering (:func:`cavis.render.multiple.multiple_phase`),
        the factor of its sum, ``omega * E_sky / (4 pi)``, the factor of
        the sky's sum (:func:`cavis.render.multiple.sky_weight`), and
        ``omega * E_sun / (4 pi)``, the factor of the isotropic diffused light's.
    """
    _, directions = (a.reshape(-1, 3) for a in camera.rays())
    if background is None:
        background = background_radiance(scene.background, directions, scene.sun)
    opt = scene.optics
    cos_theta = -(directions @ light_direction(scene.sun))
    sun = opt.albedo * sun_irradiance(scene.sun)
    sky = sky_light(opt, scene.background, scene.sun)
    return (background, scene_phase(opt, cos_theta)[:, None] * sun, multiple_phase(opt, cos_theta)[:, None] * sun,
            sky, sun / FOUR_PI)


def compose(terms, camera, scattered, tau_view):
    """The image from the march's per-pixel sums: ``background * exp(-tau_view) + light * S``.

    Parameters
    ----------
    terms : tuple
        ``(background, light, light_multiple, light_sky, light_diffuse)`` of :func:`pixel_terms`.
    camera : cavis.render.camera.EyeCamera
    scattered, tau_view : numpy.ndarray
        (H, W) the scattered sum S and the view optical depth; for multiple
        scattering (or ``optics.sky_light``) ``scattered`` is (H, W, 4): S,
        the multiple part's sum, the sky's and the isotropic diffused light's.

    Returns
    -------
    numpy.ndarray
        (H, W, 3) float32 linear RGB.
    """
    background, light, light_multiple, light_sky, light_diffuse = terms
    sums = np.asarray(scattered, np.float64).reshape(camera.height * camera.width, -1)
    out = background * np.exp(-np.asarray(tau_view, np.float64).ravel())[:, None] + light * sums[:, :1]
    if sums.shape[1] == 4:
        out += light_multiple * sums[:, 1:2] + light_sky * sums[:, 2:3] + light_diffuse * sums[:, 3:4]
    return out.reshape(camera.height, camera.width, 3).astype(np.float32)


class _Marcher(Renderer):
    """What the NumPy and the OpenGL marcher share: the frame's light volume, and the image from ``integrate``."""

    def __init__(self, scene):
        self.scene = scene
        self.step = float(scene.render.march_step)  # > 0: checked when the scene was made
        self.camera = EyeCamera.from_scene(scene.camera)
        self._terms = pixel_terms(scene, self.camera)

    def light_volume(self, metaballs):
        """The frame's :class:`~cavis.render.lightvolume.LightVolume` (depends on the sun, not the camera)."""
        return scene_light_volume(metaballs, self.scene)

    def render(self, metaballs, volume=None):
        """March every pixel's ray.

        Parameters
        ----------
        metaballs : cavis.metaball.MetaballSet
        volume : LightVolume, optional
            The frame's volume, computed with :meth:`light_volume` when omitted.

        Returns
        -------
        numpy.ndarray
            (H, W, 3) float32 linear RGB, row 0 at the top.
        """
        volume = self.light_volume(metaballs) if volume is None else volume
        scattered, tau_view = self.integrate(volume, float(metaballs.radius))
        return compose(self._terms, self.camera, scattered, tau_view)


class NumpyMarchRenderer(_Marcher):
    """The light-volume ray marcher in NumPy (the reference of the OpenGL one).

    Parameters
    ----------
    scene : cavis.scene.Scene
        Reads ``optics``, ``sun``, ``camera``, ``background`` and
        ``render.march_step``, ``render.volume_samples``.

    Examples
    --------
    >>> from cavis.scene import default_scene
    >>> from cavis.metaball import MetaballSet
    >>> scene = default_scene().replace(**{"camera.width": 8, "camera.height": 6})
    >>> NumpyMarchRenderer(scene).render(MetaballSet.empty(2.0)).shape
    (6, 8, 3)
    """

    def integrate(self, volume, radius, limit=None):
        """The per-pixel sums S and tau_view, (H, W) float64 each (see the module).

        Where the volume holds the field ``multiple`` S is (H, W, 4), the
        sums of :func:`~cavis.render.march.compose` (0 for W and W_d where the volume is ``sky_only``).
        ``limit`` (H, W), optional: where each ray ends at opaque geometry
        (ray parameter, world units; inf: nowhere), as the march inside a
        scene ends at the scene's depth.
        """
        cam = self.camera
        origins, directions = (a.reshape(-1, 3) for a in cam.rays())
        n_pix = len(origins)
        sums = 1 if volume.multiple is None else 4
        scattered = np.zeros((n_pix, sums))
        tau_view = np.zeros(n_pix)
        dt = self.step * radius
        shape = (cam.height, cam.width) if sums == 1 else (cam.height, cam.width, sums)
        if not volume.occupancy.any():
            return scattered.reshape(shape), tau_view.reshape(cam.height, cam.width)
        t0, t1 = box_span(cam, volume, origins, directions)
        if limit is not None:
            t1 = np.minimum(t1, np.asarray(limit, dtype=np.float64).ravel())
        count = np.where(t1 > t0, np.minimum(np.ceil((t1 - t0) / dt - 0.5), MAX_SAMPLES), 0.0).astype(np.int64)
        rays = np.flatnonzero(count)
        bounds = np.searchsorted(np.cumsum(count[rays]), np.arange(0, count.sum(), SAMPLE_CHUNK), side="right")
        for a, b in zip(bounds, np.r_[bounds[1:], len(rays)]):
            if b > a:
                self._march(volume, origins, directions, rays[a:b], t0, count, dt, scattered, tau_view)
        tau_view[tau_view >= TAU_STOP] = np.inf  # stopped: opaque
        return scattered.reshape(shape), tau_view.reshape(cam.height, cam.width)

    def _march(self, volume, origins, directions, rays, t0, count, dt, scattered, tau_view):
        """March the samples of ``rays``, accumulating into ``scattered`` and ``tau_view``."""
        kappa = self.scene.optics.kappa
        n = count[rays]
        r = np.repeat(rays, n)
        k = np.arange(len(r)) - np.repeat(np.cumsum(n) - n, n)
        points = origins[r] + (t0[r] + (k + 0.5) * dt)[:, None] * directions[r]
        live = np.flatnonzero(volume.occupied(points))
        rho, tau_sun = volume.sample(points[live])
        delta = np.zeros(len(r))
        delta[live] = kappa * rho * dt
        # optical depth from the eye before each sample, per ray (samples are in ray order)
        cum = np.cumsum(delta)
        first = np.cumsum(n) - n
        before = cum - delta - np.repeat(cum[first] - delta[first], n)
        keep = before < TAU_STOP
        fraction = np.zeros(len(r))  # of the light reaching a sample, what it scatters toward the eye
        fraction[live] = -np.expm1(-delta[live])
        fraction *= np.exp(-before) * keep
        sun = np.zeros(len(r))
        sun[live] = np.exp(-kappa * tau_sun)
        scattered[:, 0] += np.bincount(r, weights=fraction * sun, minlength=len(scattered))
        if volume.multiple is not None:  # W, F and W_d in place of the sun's transmittance (F alone: sky_only)
            channels = (2,) if volume.sky_only else (1, 2, 3)
            fields = volume._trilinear(points[live], tuple(volume.multiple[..., k - 1] for k in channels))
            if not volume.sky_only:  # the diffused light toward the eye: W_d and its direction F_J
                fields[2] = diffused_toward(fields[2], volume.direction.sample(points[live]), -directions[r[live]])
            for k, field in zip(channels, fields):
                sun[live] = field
                scattered[:, k] += np.bincount(r, weights=fraction * sun, minlength=len(scattered))
        tau_view += np.bincount(r, weights=delta * keep, minlength=len(tau_view))
