"""The sun passes on the GPU: billboards facing the sun, read back at the centers.

The frame is :class:`cavis.render.sunview.SunView` (square buffer, pixel (i, j) with j = 0 at
the bottom, as OpenGL reads it); the buffer starts at 1 and every billboard multiplies its A
into it (blend mode ``"sun"``). ``"paper"`` is the ranked single-render pass and ``"slabs"``
one render a slab (docs/method.md, 'The sun pass'); ``"exact"`` has no buffer and runs on the
CPU (:mod:`cavis.render.sunpass`). In ``"paper"`` each render draws only the billboards that
reach one of its readers (box around the reader's pixel, rank low enough), and the layers of
a crowded pixel are dealt farthest from the sun first, so the later renders draw few
billboards. The ``"uint8"`` framebuffer rounds every blend (:mod:`cavis.render._vtk.renderer`).
"""

from __future__ import annotations

import numpy as np

from ...errors import CavisError
from ..sunpass import slab_index
from ..sunview import SunView
from .actor import BillboardActor, update_float_texture
from .blending import CLEAR_COLORS
from .camera import set_orthographic
from .framebuffer import OffscreenTarget


#: Channels per render of the ranked paper pass (R, G, B, A).
CHANNELS = 4

#: the sun passes (of ``cavis.scene.SUN_PASSES``) done on the GPU; the others run on the CPU
GPU_SUN_PASSES = ("paper", "slabs")


def reader_layers(pixel, key):
    """Give each reader a layer: 0, 1, ... among the readers of the same pixel, by ascending ``key``.

    ``pixel``: (N,) int64 flat sun-view pixel of each metaball; ``key``: (N,)
    distinct int64 sort keys (minus the sun rank deals the farthest first).
    Returns the (N,) int64 layers, distinct among the readers of one pixel.
    """
    order = np.lexsort((key, pixel))
    p = pixel[order]
    start = np.flatnonzero(np.r_[True, p[1:] != p[:-1]])
    first = np.repeat(start, np.diff(np.r_[start, len(p)]))
    layer = np.empty(len(pixel), dtype=np.int64)
    layer[order] = np.arange(len(p)) - first
    return layer


def pixel_boxes(frame, centers, radius):
    """Inclusive pixel ranges ``(i0, i1, j0, j1)`` that each sun-facing billboard may cover.

    A pixel is covered when its center lies in the billboard's square; the
    ranges are grown by one pixel so that rounding can never miss one.
    """
    a, b, _ = frame.coords(centers)
    last = frame.resolution - 1

    def span(x, x0):
        lo = np.ceil((x - radius - x0) / frame.pixel - 0.5) - 1
        hi = np.floor((x + radius - x0) / frame.pixel - 0.5) + 1
        return np.clip(lo, 0, last).astype(np.int64), np.clip(hi, 0, last).astype(np.int64)

    return (*span(a, frame.a0), *span(b, frame.b0))


def _window_max(x, width, axis):
    """``out[k] = max(x[k : k + width])`` along ``axis`` (x padded there by at least width - 1).

    A sparse table: maxima over 1, 2, 4, ... by doubling, then two
    overlapping powers of two cover any width (log2(width) NumPy calls
    instead of ``width``).
    """
    x = np.moveaxis(x, axis, 0)
    n = x.shape[0] - width + 1
    span, m = 1, x
    while 2 * span <= width:
        m = np.maximum(m[:-span], m[span:])
        span *= 2
    return np.moveaxis(np.maximum(m[:n], m[width - span : width - span + n]), 0, axis)


def box_max(image, i0, j0, width):
    """Largest value of ``image`` (rows j, columns i) in each ``width`` x ``width`` box at (i0, j0).

    Boxes reaching past the image see -1 there.
    """
    rows, cols = image.shape
    padded = np.full((rows + width, cols + width), -1, dtype=image.dtype)
    padded[:rows, :cols] = image
    down = _window_max(padded, width, axis=0)  # [y, x] = max over rows y .. y+width-1
    both = _window_max(down, width, axis=1)
    return both[j0, i0]


class GPUSunPass:
    """Light reaching each metaball from a sun-view render on the GPU.

    Parameters
    ----------
    radius : float
        D.
    kappa : float
        Extinction coefficient.
    resolution : int
        Pixels on each side of the square sun-view buffer.
    framebuffer : {"float32", "uint8"}
    atlas : numpy.ndarray, optional
        Quantized textures (see :class:`~cavis.render._vtk.actor.BillboardActor`);
        with it pass each metaball's tile ``layer`` to :meth:`transmittance`.
    """

    def __init__(self, radius, kappa, resolution, framebuffer="float32", atlas=None):
        from vtkmodules.vtkRenderingOpenGL2 import vtkTextureObject

        self.radius = float(radius)
        self.resolution = int(resolution)
        self.target = OffscreenTarget(self.resolution, self.resolution, framebuffer)
        self.target.set_clear_color(CLEAR_COLORS["sun"])
        self._ranked = BillboardActor(radius=radius, kappa=kappa, output="sun-ranked", atlas=atlas)
        self._plain = BillboardActor(radius=radius, kappa=kappa, output="sun", atlas=atlas)
        self._ranked.attach(self.target.renderer)
        self._plain.attach(self.target.renderer)
        self.target.window.Initialize()
        #: rows of the tallest texture this GL takes (readers of several renders share one upload)
        self._max_rows = vtkTextureObject.GetMaximumTextureSize(self.target.window)
        self.renders = 0  # renders of the last call, for benchmarks and tests

    def close(self):
        """Release the window."""
        self.target.close()

    def frame(self, direction, centers):
        """The sun-view frame of these centers (:class:`~cavis.render.sunview.SunView`)."""
        return SunView.from_centers(direction, centers, self.radius, self.resolution)

    def transmittance(self, direction, centers, q, *, mode="paper", read="after", slabs=8, layer=None):
        """Transmittance T_i from the sun to each center's pixel, as read from the buffer.

        Parameters
        ----------
        direction : array_like
            The sunlight's direction of travel d.
        centers : numpy.ndarray
            (N, 3).
        q : numpy.ndarray
            (N,) center densities.
        mode : {"paper", "slabs"}
        read : {"after", "before"}
            ``"paper"`` only.
        slabs : int
            K, ``"slabs"`` only.
        layer : numpy.ndarray of int, optional
            Atlas tile row per metaball (textured mode).

        Returns
        -------
        numpy.ndarray
            (N,) float64 in [0, 1]; multiply by the sun's RGB for E.
        """
        centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        n = len(centers)
        self.renders = 0
        if n == 0:
            return np.zeros(0)
        frame = self.frame(direction, centers)
        set_orthographic(self.target.renderer.GetActiveCamera(), frame, centers, self.radius)
        i, j = frame.pixel_of(centers)
        if mode == "paper":
            return self._paper(frame, centers, q, layer, i, j, read == "before")
        if mode == "slabs":
            return self._slabs(frame, centers, q, layer, i, j, slabs)
        raise CavisError(f"GPU sun pass: unknown mode {mode!r} (known: {', '.join(GPU_SUN_PASSES)})")

    def _paper(self, frame, centers, q, layer, i, j, strict):
        res = self.resolution
        order = frame.order(centers)
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        self._plain.SetVisibility(False)
        actor = self._ranked
        actor.strict = strict
        i0, i1, j0, j1 = pixel_boxes(frame, centers[order], self.radius)
        width = int(max((i1 - i0).max(), (j1 - j0).max())) + 1
        layer = None if layer is None else np.asarray(layer)[order]
        # layer 0 = the reader farthest from the sun in its pixel: the later renders serve
        # the readers nearest the sun in crowded pixels, which only few billboards reach
        group, channel = np.divmod(reader_layers(i * res + j, -rank), CHANNELS)
        n_groups = int(group.max()) + 1
        per_upload = max(1, self._max_rows // res)
        out = np.empty(len(centers))
        for first in range(0, n_groups, per_upload):
            count = min(per_upload, n_groups - first)
            ranks = np.full((count * res, res, CHANNELS), -1.0, np.float32)
            sel = np.flatnonzero((group >= first) & (group < first + count))
            ranks[(group[sel] - first) * res + j[sel], i[sel], channel[sel]] = rank[sel]
            update_float_texture(actor.readers, ranks)
            for g in range(count):
                mine = sel[group[sel] - first == g]
                # only the billboards that reach a reader of this render: one whose
                # pixel lies in the billboard's box and whose rank is high enough
                latest = np.full((res, res), -1, np.int64)
                np.maximum.at(latest, (j[mine], i[mine]), rank[mine])
                need = np.flatnonzero(box_max(latest, i0, j0, width) >= np.arange(len(order)) + strict)
                s = order[need]
                actor.set_billboards(centers[s], frame.right, frame.up, q[s], key=need,
                                     layer=None if layer is None else layer[need])
                actor.reader_row = g * res
                self.target.render()
                self.renders += 1
                buf = self.target.read()  # row 0 at the top
                out[mine] = buf[res - 1 - j[mine], i[mine], channel[mine]]
        return out

    def _slabs(self, frame, centers, q, layer, i, j, slabs):
        res = self.resolution
        slab = slab_index(frame, centers, slabs)
        order = np.argsort(slab, kind="stable")
        self._ranked.SetVisibility(False)
        actor = self._plain
        actor.set_billboards(centers[order], frame.right, frame.up, q[order], key=slab[order],
                             layer=None if layer is None else np.asarray(layer)[order])
        out = np.ones(len(centers))
        present = np.unique(slab)
        for k, s in enumerate(present):
            readers = np.flatnonzero(slab == s)
            if k > 0:
                buf = self.target.read()
                out[readers] = buf[res - 1 - j[readers], i[readers], 0]
            if k + 1 < len(present):  # the last slab is read by no one
                actor.draw_key = int(s)
                self.target.render(keep=k > 0)
                self.renders += 1
        actor.draw_key = -1
        return out
