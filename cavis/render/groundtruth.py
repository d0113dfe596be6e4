"""The ground truth: a single-scattering ray marcher over the metaball density.

Per pixel ray (:mod:`cavis.render.camera`) from the near plane, the view integral marched in
equal segments inside the metaballs' spheres, with the exact sun transmittance of
:func:`cavis.render.sunpass.optical_depth_to_sun` at each segment's midpoint and an
energy-conserving step (``-expm1`` keeps it accurate for thin segments); samples behind an
optical depth of :data:`TAU_CUT` from the eye are skipped (docs/method.md, 'The ground truth').
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import CavisError
from ..scene import RENDERERS, SINGLE_SCATTERING_ONLY
from ._base import Renderer
from .background import background_radiance
from .camera import EyeCamera
from .optics import scene_phase
from .raster import fragments, screen_boxes
from .sun import light_direction, sun_irradiance
from .sunpass import SunColumns, exact_transmittance

STEP_FRACTION = 1.0 / 8.0
"""Default march step as a fraction of the metaball radius D."""

TAU_CUT = 30.0
"""View optical depth beyond which samples no longer add light (exp(-30) ~ 1e-13)."""

SAMPLE_CHUNK = 1 << 20
"""Samples processed at once (bounds memory)."""

BAND_FRAGMENTS = 1 << 20
"""Most (sphere, pixel) pairs, with the band's own rays, of a band of image rows whose intervals are found at
once: the memory of a frame then grows with its pixels alone, not with how many spheres each pixel sees."""


class GroundTruthRenderer(Renderer):
    """Single-scattering ray marcher, the reference the billboard renderers are measured against.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Reads ``optics``, ``sun``, ``camera`` and ``background``.
    step : float, optional
        March step in world units (> 0); default ``STEP_FRACTION * D``.

    Raises
    ------
    CavisError
        For ``optics.sky_light``: the sky lights the clouds here in no
        model (the fast renderers' column depths are an approximation, not
        a reference; Mitsuba with ``render.max_order = 1`` is one).

    Examples
    --------
    >>> from cavis.scene import default_scene
    >>> from cavis.metaball import MetaballSet
    >>> scene = default_scene().replace(**{"camera.width": 8, "camera.height": 6})
    >>> GroundTruthRenderer(scene).render(MetaballSet.empty(2.0)).shape
    (6, 8, 3)
    """

    def __init__(self, scene, *, step=None):
        if scene.optics.sky_light:
            lit = ", ".join(name for name in RENDERERS if name not in SINGLE_SCATTERING_ONLY)
            raise CavisError("optics.sky_light: the ground truth has the sun's light alone; the sky's is drawn by "
                             f"{lit} (mitsuba with render.max_order = 1 is its reference)")
        if step is not None and not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
            raise CavisError(f"ground truth: step must be a finite number > 0, got {step!r}")
        self.scene = scene
        self.step = step
        self.camera = EyeCamera.from_scene(scene.camera)

    def sun_light(self, metaballs):
        """Exact light ``E`` (N, 3) at each metaball's center (the ``"exact"`` sun pass)."""
        d = light_direction(self.scene.sun)
        return exact_transmittance(metaballs, d, self.scene.optics.kappa)[:, None] * sun_irradiance(self.scene.sun)

    def render(self, metaballs):
        """March every pixel's ray through the metaballs: (H, W, 3) float32 linear RGB, row 0 at the top."""
        cam = self.camera
        opt = self.scene.optics
        origins, directions = (a.reshape(-1, 3) for a in cam.rays())
        background = background_radiance(self.scene.background, directions, self.scene.sun)
        d_sun = light_direction(self.scene.sun)
        radius = float(metaballs.radius)
        step = self.step if self.step is not None else STEP_FRACTION * radius

        scattered = np.zeros(len(origins))
        tau_view = np.zeros(len(origins))
        columns = SunColumns(metaballs.centers, metaballs.q, radius, d_sun)
        spheres = self._spheres(metaballs)
        for rows in _bands(spheres, cam.width, cam.height) if len(spheres[0]) else ():
            ray, t0, t1 = self._intervals(spheres, radius, origins, directions, rows)
            for r, a, b in _chunks(ray, t0, t1, step):
                self._march(metaballs, columns, origins, directions, r, a, b, step, scattered, tau_view)
        phase = scene_phase(opt, -(directions @ d_sun))  # cos(theta) = d_sun . (direction to the eye)
        light = (opt.albedo * phase * scattered)[:, None] * sun_irradiance(self.scene.sun)
        out = background * np.exp(-tau_view)[:, None] + light
        return out.reshape(cam.height, cam.width, 3).astype(np.float32)

    def _spheres(self, metaballs):
        """The spheres in front of the near plane: ``centers`` (N, 3), ``boxes`` and ``near`` (N,) bool.

        ``near`` marks a silhouette square that may reach behind the near
        plane, whose sphere is tested against every pixel; ``boxes``, the
        ``(c0, c1, r0, r1)`` of :func:`~cavis.render.raster.screen_boxes`,
        are empty for those.
        """
        cam = self.camera
        centers = np.asarray(metaballs.centers, dtype=np.float64).reshape(-1, 3)
        radius = float(metaballs.radius)
        depth = cam.depth(centers)
        front = depth + radius > cam.near
        centers, depth = centers[front], depth[front]
        _, u, v = cam.billboard_frames(centers)
        if cam.perspective:
            dist = np.linalg.norm(centers - cam.position, axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                half = radius * dist / np.sqrt(np.maximum(dist * dist - radius * radius, 0.0))
        else:
            half = np.full(len(centers), radius)
        near = ~np.isfinite(half) | (depth - np.sqrt(2.0) * np.where(np.isfinite(half), half, 0.0) < cam.near)
        boxes = screen_boxes(cam, centers, u, v, np.where(near, 0.0, half))
        c0, c1, r0, r1 = boxes
        boxes = (np.where(near, 0, c0), np.where(near, -1, c1), np.where(near, 0, r0), np.where(near, -1, r1))
        return centers, boxes, near

    def _intervals(self, spheres, radius, origins, directions, rows):
        """The merged intervals, from the near plane on, inside the :meth:`_spheres` of the rays of ``rows``.

        ``rows`` is ``(first, end)``, the band ``first <= row < end``;
        ``origins``, ``directions`` (H * W, 3) of every pixel's ray. Returns
        ``ray, t0, t1``: disjoint intervals sorted by ray then t (ray
        parameter along the unit direction).
        """
        cam = self.camera
        centers, (c0, c1, r0, r1), near = spheres
        empty = np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        first, end = rows
        ball, row, col = fragments((c0, c1, np.maximum(r0, first), np.minimum(r1, end - 1)))
        rays, balls = [row * cam.width + col], [ball]
        band = np.arange(first * cam.width, end * cam.width)
        close = np.flatnonzero(near)
        per = max(1, SAMPLE_CHUNK // len(band))
        for start in range(0, len(close), per):  # near spheres against every pixel of the band, a few at a time
            group = close[start : start + per]
            ray_all = np.tile(band, len(group))
            ball_all = np.repeat(group, len(band))
            hit = _sphere_hits(centers[ball_all], origins[ray_all], directions[ray_all], radius)[0]
            rays.append(ray_all[hit])
            balls.append(ball_all[hit])
        ray, ball = np.concatenate(rays), np.concatenate(balls)
        hit, b, root = _sphere_hits(centers[ball], origins[ray], directions[ray], radius)
        ray, b, root = ray[hit], b[hit], root[hit]
        t_near = cam.near / (directions[ray] @ cam.forward)
        t0 = np.maximum(b - root, t_near)
        t1 = b + root
        ok = t1 > t0
        ray, t0, t1 = ray[ok], t0[ok], t1[ok]
        if not len(ray):
            return empty
        # merge overlapping intervals of each ray: sort by (ray, t0), running max of t1
        order = np.lexsort((t0, ray))
        ray, t0, t1 = ray[order], t0[order], t1[order]
        span = float(t1.max()) + 1.0
        rank = np.cumsum(np.r_[0, ray[1:] != ray[:-1]])  # dense ray rank keeps offsets small
        reach = np.maximum.accumulate(t1 + rank * span) - rank * span
        starts = np.r_[True, (ray[1:] != ray[:-1]) | (t0[1:] > reach[:-1])]
        first = np.flatnonzero(starts)
        last = np.r_[first[1:] - 1, len(ray) - 1]
        return ray[first], t0[first], reach[last]

    def _march(self, metaballs, columns, origins, directions, ray, t0, t1, step, scattered, tau_view):
        """March one chunk of intervals, accumulating into ``scattered`` and ``tau_view`` per ray."""
        kappa = self.scene.optics.kappa
        count = np.maximum(np.ceil((t1 - t0) / step), 1).astype(np.int64)
        dt_int = (t1 - t0) / count
        which = np.repeat(np.arange(len(ray)), count)
        k = np.arange(len(which)) - np.repeat(np.cumsum(count) - count, count)
        dt = dt_int[which]
        t = t0[which] + (k + 0.5) * dt
        r = ray[which]
        points = origins[r] + t[:, None] * directions[r]
        delta = kappa * metaballs.density(points) * dt
        # optical depth from the eye to each segment's start, per ray (samples are in ray order)
        cum = np.cumsum(delta)
        first = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
        start_cum = np.repeat(cum[first] - delta[first], np.diff(np.r_[first, len(r)]))
        before = cum - delta - start_cum  # a ray never spans two chunks
        live = (before < TAU_CUT) & (delta > 0.0)
        t_sun = np.exp(-kappa * columns.optical_depth(points[live]))
        weight = np.exp(-before[live]) * -np.expm1(-delta[live]) * t_sun
        scattered += np.bincount(r[live], weights=weight, minlength=len(scattered))
        tau_view += np.bincount(r, weights=delta, minlength=len(tau_view))


def _sphere_hits(centers, origins, directions, radius):
    """Ray-sphere test: (hit mask, b = (c - o) . d, half chord length) per (ray, sphere) pair."""
    oc = centers - origins
    b = np.einsum("ij,ij->i", oc, directions)
    disc = radius * radius - (np.einsum("ij,ij->i", oc, oc) - b * b)
    hit = disc > 0.0
    return hit, b, np.sqrt(np.maximum(disc, 0.0))


def _bands(spheres, width, height):
    """Bands ``(first, end)`` of image rows, each of about :data:`BAND_FRAGMENTS` (sphere, pixel) pairs and rays.

    A sphere that is near (:meth:`GroundTruthRenderer._spheres`) counts a
    pair at every pixel; a row of more pairs than the bound is a band alone.
    """
    _, (c0, c1, r0, r1), near = spheres
    wide = np.maximum(c1 - c0 + 1, 0) * (r1 >= r0)
    per_row = np.zeros(height + 1)
    np.add.at(per_row, np.minimum(r0, height), wide)
    np.add.at(per_row, np.minimum(np.maximum(r1 + 1, 0), height), -wide)
    per_row = np.cumsum(per_row)[:height] + width * (1 + int(near.sum()))
    total = np.cumsum(per_row)
    marks = np.arange(1, math.ceil(total[-1] / BAND_FRAGMENTS)) * BAND_FRAGMENTS
    cuts = np.unique(np.r_[0, np.searchsorted(total, marks, side="right"), height])
    cuts = cuts[cuts <= height]
    return [(int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def _chunks(ray, t0, t1, step):
    """Split the intervals at ray boundaries into groups of about SAMPLE_CHUNK samples."""
    if not len(ray):
        return
    samples = np.cumsum(np.maximum(np.ceil((t1 - t0) / step), 1))
    ray_start = np.flatnonzero(np.r_[True, ray[1:] != ray[:-1]])
    before = np.r_[0.0, samples][ray_start]  # samples before each ray's first interval
    marks = np.arange(0.0, samples[-1], SAMPLE_CHUNK)
    cuts = ray_start[np.unique(np.searchsorted(before, marks, side="right") - 1)]
    bounds = np.r_[cuts, len(ray)]
    for a, b in zip(bounds[:-1], bounds[1:]):
        yield ray[a:b], t0[a:b], t1[a:b]
