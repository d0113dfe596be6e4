"""The NumPy billboard renderer: the paper's view pass in software (the reference).

The background, then each metaball's eye-facing billboard, farthest first, blended as
``buffer = buffer * A + R * I`` (docs/method.md, 'The view pass', with the formulas;
:func:`eye_billboards` gives the billboards and I). Every billboard's candidate pixels are listed
at once (:mod:`cavis.render.raster`), evaluated, sorted by (pixel, drawing order) and blended by
:func:`composite` from cumulative sums of log A (each clamped at
:data:`cavis.render.texture.LOG_A_MIN`), so deep stacks underflow gracefully to 0 and nothing is
divided by a vanishing alpha. Internally float64; the image is returned as float32.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from ._base import Renderer
from .background import background_radiance
from .camera import EyeCamera
from .multiple import billboard_multiple, billboard_sky, multiple_phase, sky_light
from .optics import FOUR_PI, scene_phase
from .raster import screen_boxes
from .sun import light_direction
from .sunpass import sun_light
from .texture import BillboardTextures


GROUP_PIXELS = 1 << 21
"""Most fragments evaluated at once in the view pass (bounds memory)."""


class NumpyBillboardRenderer(Renderer):
    """Billboard renderer in NumPy, the reference for the VTK actor.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Reads ``optics``, ``sun``, ``camera``, ``background`` and ``render``
        (``sun_pass``, ``sun_read``, ``slabs``, ``sun_resolution``,
        ``levels``, ``texture_size``); ``render.framebuffer`` must be
        ``"float32"`` (the 8-bit window exists only in the VTK renderer).

    Raises
    ------
    CavisError
        For ``render.framebuffer = "uint8"``.

    Examples
    --------
    >>> from cavis.scene import default_scene
    >>> from cavis.metaball import MetaballSet
    >>> scene = default_scene().replace(**{"camera.width": 8, "camera.height": 6})
    >>> image = NumpyBillboardRenderer(scene).render(MetaballSet.empty(2.0))
    >>> image.shape, image.dtype.name
    ((6, 8, 3), 'float32')
    """

    def __init__(self, scene):
        if scene.render.framebuffer != "float32":
            raise CavisError(
                f"render.framebuffer {scene.render.framebuffer!r}: the NumPy billboard renderer "
                "has only a float32 buffer (use renderer 'vtk' for the 8-bit window)"
            )
        self.scene = scene
        self.camera = EyeCamera.from_scene(scene.camera)
        _, directions = self.camera.rays()
        self._background = background_radiance(scene.background, directions, scene.sun).reshape(-1, 3)

    def sun_light(self, metaballs):
        """Light ``E`` (N, 3) reaching each metaball, by ``scene.render.sun_pass``."""
        return sun_light(metaballs, self.scene)

    def render(self, metaballs, light=None):
        """Render the metaballs.

        Parameters
        ----------
        metaballs : cavis.metaball.MetaballSet
        light : numpy.ndarray, optional
            (N, 3) light E per metaball; computed with :meth:`sun_light` when omitted.

        Returns
        -------
        numpy.ndarray
            (H, W, 3) float32 linear RGB, row 0 at the top.
        """
        cam = self.camera
        opt = self.scene.optics
        radius = float(metaballs.radius)
        light = self.sun_light(metaballs) if light is None else light
        c, q, n, u, v, intensity = eye_billboards(cam, self.scene, metaballs, light)

        textures = BillboardTextures(radius, opt.kappa, self.scene.render.levels, self.scene.render.texture_size)
        pix, bb, r, log_a = self._fragments(c, n, u, v, q, radius, textures)
        out = composite(pix, log_a, r, bb, intensity, self._background)
        return out.reshape(cam.height, cam.width, 3).astype(np.float32)

    def stack(self, metaballs):
        """Per pixel: how many billboards are blended into it and their total transmittance (for :func:`~cavis.render.billboard.uint8_floor`).

        Returns
        -------
        count : numpy.ndarray
            (H, W) int64 number of fragments blended into each pixel.
        transmittance : numpy.ndarray
            (H, W) float64 product of their A (1 where none).
        """
        cam = self.camera
        centers = np.asarray(metaballs.centers, dtype=np.float64).reshape(-1, 3)
        q = np.asarray(metaballs.q, dtype=np.float64)
        order = cam.view_order(centers)
        order = order[cam.depth(centers[order]) > 0.0]
        c, q = centers[order], q[order]
        n, u, v = cam.billboard_frames(c)
        opts, opt = self.scene.render, self.scene.optics
        textures = BillboardTextures(float(metaballs.radius), opt.kappa, opts.levels, opts.texture_size)
        pix, _, _, log_a = self._fragments(c, n, u, v, q, float(metaballs.radius), textures)
        n_pix = cam.width * cam.height
        count = np.bincount(pix, minlength=n_pix)
        transmittance = np.exp(np.bincount(pix, weights=log_a, minlength=n_pix))
        return count.reshape(cam.height, cam.width), transmittance.reshape(cam.height, cam.width)

    def _coefficients(self, c, n, u, v):
        """Per-billboard coefficients (12, N) of the ray-plane hit as functions of a pixel's (X, Y).

        With the pixel's offsets ``X, Y`` (:attr:`EyeCamera.half_extent`
        times its NDC) the perspective ray is ``eye + s (forward + X right +
        Y up)``; with ``k = (c - eye) . n`` the plane is met at
        ``s = k / (D . n)`` (``s`` is the hit's depth) and the offsets are
        ``s (D . u)`` and ``s (D . v)`` (as ``(eye - c) . u = 0``). The
        orthographic ray is ``eye + X right + Y up + s forward``. Rows:
        ``n, u, v`` dotted with (forward, right, up) (0-8), ``k`` (9),
        ``(eye - c) . u`` (10), ``(eye - c) . v`` (11).
        """
        cam = self.camera
        frame = np.stack([cam.forward, cam.right, cam.up], axis=1)  # columns f, r, u
        rel = c - cam.position
        dots = [np.einsum("ij,ij->i", rel, a)[:, None] for a in (n, u, v)]
        return np.concatenate([n @ frame, u @ frame, v @ frame, dots[0], -dots[1], -dots[2]], axis=1).T.copy()

    def _fragments(self, c, n, u, v, q, radius, textures):
        """Every covered pixel of every billboard, sorted by (pixel, drawing order).

        Billboards are evaluated in groups of equal screen-box size as dense
        (m, h, w) arrays (no per-pixel gathers); fragments outside the
        square, behind the eye, in front of the near plane, or with
        R = 0 and A = 1 (outside the disc; analytic mode tests the disc
        directly) are dropped.

        Returns
        -------
        pix, bb, r, log_a : numpy.ndarray
            Pixel index (row-major), billboard index, R and log A of each
            fragment; ascending pixel, and in drawing order within a pixel.
        """
        cam = self.camera
        c0, c1, r0, r1 = screen_boxes(cam, c, u, v, radius)
        w = np.maximum(c1 - c0 + 1, 0)
        h = np.maximum(r1 - r0 + 1, 0)
        count = w * h
        offset = np.cumsum(count) - count  # fragment numbers in drawing order
        if count.sum() >= 1 << 32:
            raise CavisError(f"too many billboard fragments ({count.sum()}); lower the image size")
        coef = self._coefficients(c, n, u, v)
        ndc_x, ndc_y = cam.pixel_ndc()
        hx, hy = cam.half_extent
        big_x, big_y = (ndc_x * hx).astype(np.float32), (ndc_y * hy).astype(np.float32)
        live = np.flatnonzero(count > 0)
        size_key = w[live] * (cam.height + 1) + h[live]
        by_size = live[np.argsort(size_key, kind="stable")]
        starts = np.flatnonzero(np.r_[True, np.diff(np.sort(size_key)) != 0])
        analytic = textures.levels is None
        keys, xs, ys, bbs = [], [], [], []
        groups = np.split(by_size, starts[1:]) if len(live) else []
        # pieces of at most GROUP_PIXELS pixels bound the memory of big (near) billboards
        pieces = [p for g in groups for p in np.array_split(g, -(-len(g) * int(count[g[0]]) // GROUP_PIXELS))]
        for group in pieces:
            gw, gh = int(w[group[0]]), int(h[group[0]])
            cols = c0[group][:, None] + np.arange(gw)  # (m, w)
            rows = r0[group][:, None] + np.arange(gh)  # (m, h)
            bx = big_x[cols][:, None, :]
            by = big_y[rows][:, :, None]
            k = coef[:, group][:, :, None, None].astype(np.float32)  # fragment geometry in float32, as on a GPU
            with np.errstate(divide="ignore", invalid="ignore"):
                if cam.perspective:
                    nd = (k[0] + k[2] * by) + k[1] * bx
                    depth = k[9] / nd
                    x = depth * ((k[3] + k[5] * by) + k[4] * bx)
                    y = depth * ((k[6] + k[8] * by) + k[7] * bx)
                    keep = (nd < 0.0) & (depth >= cam.near)
                else:
                    depth = ((k[9] - k[2] * by) - k[1] * bx) / k[0]
                    x = (k[10] + k[5] * by) + k[4] * bx + depth * k[3]
                    y = (k[11] + k[8] * by) + k[7] * bx + depth * k[6]
                    keep = (k[0] < 0.0) & (depth >= cam.near)
            if analytic:  # outside the disc R = 0 and A = 1: nothing to draw; R depends on s only
                s2 = x * x + y * y
                keep &= s2 < radius * radius
                xs.append(s2[keep])
            else:
                keep &= (np.abs(x) <= radius) & (np.abs(y) <= radius)
                xs.append(x[keep])
                ys.append(y[keep])
            # key = pixel << 32 | fragment number, summed from a per-row and a per-column part
            row_part = ((rows * cam.width) << 32) + offset[group][:, None] + np.arange(gh) * gw
            col_part = (cols << 32) + np.arange(gw)
            keys.append((row_part[:, :, None] + col_part[:, None, :])[keep])
            bbs.append(np.repeat(group, keep.reshape(len(group), -1).sum(axis=1)))
        if not keys:
            empty = np.zeros(0)
            return empty.astype(np.int64), empty.astype(np.int64), empty, empty
        key = np.concatenate(keys)
        sorted_key = np.sort(key)
        where = np.empty(int(count.sum()), dtype=np.int64)  # fragment number -> position in `key`
        where[key & 0xFFFFFFFF] = np.arange(len(key))
        perm = where[sorted_key & 0xFFFFFFFF]
        pix, bb = sorted_key >> 32, np.concatenate(bbs)[perm]
        if analytic:
            r, log_a = textures.sample_radial(q[bb], np.sqrt(np.concatenate(xs)[perm].astype(np.float64)))
        else:  # texels at the square's corners may be R = 0, A = 1
            x = np.concatenate(xs)[perm].astype(np.float64)
            r, log_a = textures.sample(q[bb], x, np.concatenate(ys)[perm].astype(np.float64))
            seen = (r > 0.0) | (log_a < 0.0)
            pix, bb, r, log_a = pix[seen], bb[seen], r[seen], log_a[seen]
        return pix, bb, r, log_a


def eye_billboards(camera, scene, metaballs, light):
    """The view pass's billboards (docs/method.md, 'The view pass'), shared by the NumPy and the VTK renderer.

    Metaballs whose sphere lies wholly outside the view are skipped too
    (:meth:`~cavis.render.camera.EyeCamera.in_view`: they cannot touch a
    pixel). ``I`` gains, with ``optics.scattering = "multiple"``, the light
    scattered more than once and the sky's
    (:func:`cavis.render.multiple.billboard_multiple`), with
    ``optics.sky_light`` in single scattering the sky's scattered once
    (:func:`cavis.render.multiple.billboard_sky`).

    Parameters
    ----------
    camera : cavis.render.camera.EyeCamera
    scene : cavis.scene.Scene
        Reads ``optics`` and ``sun`` (and ``background`` where the sky lights the clouds).
    metaballs : cavis.metaball.MetaballSet
    light : array_like
        (N, 3) light E reaching each metaball.

    Returns
    -------
    c, q : numpy.ndarray
        (M, 3) centers and (M,) center densities, farthest first.
    n, u, v : numpy.ndarray
        (M, 3) each: the unit vector from the center to the eye and the billboard's in-plane axes.
    intensity : numpy.ndarray
        (M, 3) light I scattered toward the eye.
    """
    opt = scene.optics
    centers = np.asarray(metaballs.centers, dtype=np.float64).reshape(-1, 3)
    light = np.asarray(light, dtype=np.float64)
    if light.shape != (len(centers), 3):
        raise CavisError(f"light must have shape ({len(centers)}, 3), got {light.shape}")
    visible = np.flatnonzero(camera.in_view(centers, float(metaballs.radius)))
    order = visible[camera.view_order(centers[visible])]
    order = order[camera.depth(centers[order]) > 0.0]
    c = centers[order]
    n, u, v = camera.billboard_frames(c)
    cos_theta = n @ light_direction(scene.sun)
    intensity = (opt.albedo * opt.kappa) * scene_phase(opt, cos_theta)[:, None] * light[order]
    if opt.scattering == "multiple":  # the light scattered more than once, and the sky's (cavis.render.multiple)
        toward = np.zeros_like(centers)
        toward[order] = n
        sun, diffuse, sky = billboard_multiple(metaballs, light, scene, toward)
        intensity += opt.kappa * (opt.albedo * (multiple_phase(opt, cos_theta)[:, None] * sun[order]
                                                + diffuse[order] / FOUR_PI)
                                  + sky_light(opt, scene.background, scene.sun) * sky[order, None])
    elif opt.sky_light:  # the sky's light scattered once (cavis.render.multiple.sky_first_order)
        sky = billboard_sky(metaballs, scene)
        intensity += opt.kappa * sky_light(opt, scene.background, scene.sun) * sky[order, None]
    return c, np.asarray(metaballs.q, dtype=np.float64)[order], n, u, v, intensity


def composite(pix, log_a, r, bb, intensity, background):
    """Blend fragments ``buffer = buffer * A + R * I`` in drawing order, per pixel.

    Parameters
    ----------
    pix : numpy.ndarray
        (F,) pixel index of each fragment, ascending; within a pixel the
        fragments are in drawing order (earlier = drawn first, farther).
    log_a : numpy.ndarray
        (F,) log transmittance of each fragment (<= 0).
    r : numpy.ndarray
        (F,) color texture value R of each fragment.
    bb : numpy.ndarray
        (F,) billboard of each fragment, indexing ``intensity``.
    intensity : numpy.ndarray
        (N, 3) scattered light I of each billboard.
    background : numpy.ndarray
        (P, 3) the initial buffer, one row per pixel.

    Returns
    -------
    numpy.ndarray
        (P, 3) float64: the sequential blend per pixel (the module docstring says how).
    """
    n_pix = len(background)
    out = background.copy()
    if len(pix) == 0:
        return out
    cum = np.cumsum(log_a)
    last = np.flatnonzero(np.r_[pix[1:] != pix[:-1], True])  # last fragment of each pixel
    seg_end = np.repeat(last, np.diff(np.r_[-1, last]))
    weight = r * np.exp(np.minimum(cum[seg_end] - cum, 0.0))  # R times the A drawn after it
    total = np.diff(np.r_[0.0, cum[last]])  # sum of log A over the pixel
    out[pix[last]] *= np.exp(np.minimum(total, 0.0))[:, None]
    for ch, channel in enumerate(np.ascontiguousarray(intensity.T)):
        out[:, ch] += np.bincount(pix, weights=weight * channel[bb], minlength=n_pix)
    return out


UINT8_STEP = 1.0 / 255.0
"""One step of an 8-bit buffer."""


def uint8_floor(renderer, metaballs):
    """Detect the 1/255 floor of an 8-bit framebuffer for these metaballs.

    An 8-bit buffer holds no transmittance below 1/255 (docs/method.md, 'The view pass'). The pixels
    at risk are those with at least one blend and a true (float) transmittance below 1/255 (where one
    A alone is below 1/510 the 8-bit buffer does reach 0, so not every flagged pixel sticks).

    Parameters
    ----------
    renderer : NumpyBillboardRenderer
        Built from the scene (its camera and textures are used).
    metaballs : cavis.metaball.MetaballSet

    Returns
    -------
    dict
        ``pixels``: (H, W) bool mask of floored pixels; ``fraction``: their
        share of the covered pixels (0 when none is covered); ``max_depth``:
        the deepest stack (fragments in one pixel); ``message``: one line
        stating it, for a report.
    """
    count, transmittance = renderer.stack(metaballs)
    floored = (count > 0) & (transmittance < UINT8_STEP)
    covered = int((count > 0).sum())
    fraction = float(floored.sum()) / covered if covered else 0.0
    depth = int(count.max()) if count.size else 0
    message = (f"8-bit buffer: {int(floored.sum())} of {covered} covered pixels ({100 * fraction:.1f} %) have a "
               f"transmittance below 1/255, which an 8-bit buffer cannot hold; deepest stack {depth} billboards")
    return {"pixels": floored, "fraction": fraction, "max_depth": depth, "message": message}
