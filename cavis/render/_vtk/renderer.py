"""``VTKBillboardRenderer``: the paper's two passes on OpenGL, offscreen.

Same inputs, conventions and results as
:class:`cavis.render.billboard.NumpyBillboardRenderer` (the reference; docs/method.md, 'The
view pass', also for the ``"uint8"`` framebuffer and its bound). The eye-facing billboards
are drawn far to near with the ``"view"`` blend mode (:mod:`cavis.render._vtk.blending`), and
the background of each pixel is then composited on the CPU. Windows, buffers, actors and
textures persist from frame to frame; per frame only the billboard arrays are rewritten.
"""

from __future__ import annotations

import numpy as np

from ... import metaball
from ...errors import CavisError
from .._base import Renderer
from ..background import background_radiance
from ..billboard import eye_billboards
from ..camera import EyeCamera
from ..sun import light_direction, sun_irradiance
from ..sunpass import sun_light as numpy_sun_light
from .actor import BillboardActor
from .blending import CLEAR_COLORS
from .camera import set_eye
from ...gl import check_buffer_size
from .framebuffer import OffscreenTarget
from .sunpass import GPU_SUN_PASSES, GPUSunPass

class BillboardModel:
    """What the view pass of a scene draws, kept from frame to frame: the eye-facing actor and the sun pass.

    Shared by :class:`VTKBillboardRenderer` (its own offscreen window) and
    :class:`cavis.render._vtk.clouds.CloudActor` (the clouds inside another
    scene). The actor and the GPU sun pass are rebuilt only when the
    metaballs' radius changes.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Reads ``optics.kappa`` and ``render`` (``sun_pass``, ``sun_read``,
        ``slabs``, ``sun_resolution``, ``levels``, ``texture_size``,
        ``framebuffer``).

    Attributes
    ----------
    actor : BillboardActor or None
        The ``"view"`` billboards, once :meth:`prepare` has run.
    sun : GPUSunPass or None
        The ``"paper"`` or ``"slabs"`` sun pass (None for ``"exact"``).
    """

    def __init__(self, scene):
        self.scene = scene
        self.actor = None
        self.sun = None
        self._radius = None

    def prepare(self, radius):
        """(Re)build the actor and sun pass for metaballs of radius ``radius``; returns the actor."""
        if radius == self._radius:
            return self.actor
        opts, kappa = self.scene.render, self.scene.optics.kappa
        atlas = None
        if opts.levels is not None:
            r, a = metaball.billboard_texture(opts.texture_size, radius, kappa, levels=opts.levels)
            atlas = np.stack([r, a], axis=-1).reshape(-1, opts.texture_size, 2)
        if self.actor is None:
            self.actor = BillboardActor(radius=radius, kappa=kappa, output="view", atlas=atlas)
        else:
            self.actor.radius = radius
            self.actor.set_atlas(atlas)
        if opts.sun_pass in GPU_SUN_PASSES:
            if self.sun is not None:
                self.sun.close()
            self.sun = GPUSunPass(radius, kappa, opts.sun_resolution, opts.framebuffer, atlas)
        self._radius = radius
        return self.actor

    def layers(self, q):
        """Atlas tile row of each q (textured mode), or None."""
        levels = self.scene.render.levels
        return None if levels is None else metaball.quantize_q(q, levels)[0]

    def sun_light(self, metaballs):
        """Light ``E`` (N, 3) reaching each metaball, float64, by ``scene.render.sun_pass``.

        :data:`~cavis.render._vtk.sunpass.GPU_SUN_PASSES` render on the GPU, the others on the CPU.
        """
        opts = self.scene.render
        if opts.sun_pass not in GPU_SUN_PASSES:
            return numpy_sun_light(metaballs, self.scene)
        q = np.asarray(metaballs.q, dtype=np.float64)
        self.prepare(float(metaballs.radius))
        t = self.sun.transmittance(
            light_direction(self.scene.sun), metaballs.centers, q, mode=opts.sun_pass,
            read=opts.sun_read, slabs=opts.slabs, layer=self.layers(q),
        )
        return t[:, None] * sun_irradiance(self.scene.sun)

    def upload(self, camera, metaballs, light):
        """Orient, sort and light the billboards for ``camera``; returns the centers drawn (M, 3)."""
        actor = self.prepare(float(metaballs.radius))
        c, q, _, u, v, intensity = eye_billboards(camera, self.scene, metaballs, light)
        actor.set_billboards(c, u, v, q, intensity, layer=self.layers(q))
        return c

    def close(self):
        """Release the sun pass's window (idempotent)."""
        if self.sun is not None:
            self.sun.close()
            self.sun = None


class VTKBillboardRenderer(Renderer):
    """Billboard renderer on VTK/OpenGL (offscreen), the paper's method on a GPU.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Reads what :class:`cavis.render.billboard.NumpyBillboardRenderer`
        reads, and ``render.framebuffer`` (``"float32"`` or ``"uint8"``).

    Examples
    --------
    >>> from cavis.scene import default_scene
    >>> from cavis.metaball import MetaballSet
    >>> scene = default_scene().replace(**{"camera.width": 8, "camera.height": 6})
    >>> with VTKBillboardRenderer(scene) as r:                   # doctest: +SKIP
    ...     image = r.render(MetaballSet.empty(2.0))
    """

    def __init__(self, scene):
        check_buffer_size(scene.camera.width, scene.camera.height, "camera: an image")
        if scene.render.sun_pass in GPU_SUN_PASSES:
            check_buffer_size(scene.render.sun_resolution, scene.render.sun_resolution,
                              "render.sun_resolution: a sun view")
        self.scene = scene
        self.camera = EyeCamera.from_scene(scene.camera)
        _, directions = self.camera.rays()
        self._background = background_radiance(scene.background, directions, scene.sun).astype(np.float32)
        self.view = OffscreenTarget(self.camera.width, self.camera.height, scene.render.framebuffer)
        self.view.set_clear_color(CLEAR_COLORS["view"])
        self._model = BillboardModel(scene)

    @property
    def gpu_sun_pass(self):
        """The :class:`~cavis.render.vtk_billboard.GPUSunPass` of ``"paper"`` and ``"slabs"`` (None for ``"exact"`` or before a render)."""
        return self._model.sun

    def sun_light(self, metaballs):
        """Light ``E`` (N, 3) reaching each metaball, float64 (:meth:`~cavis.render._vtk.renderer.BillboardModel.sun_light`)."""
        return self._model.sun_light(metaballs)

    def render(self, metaballs, light=None):
        """Render the metaballs, as the reference :class:`cavis.render.billboard.NumpyBillboardRenderer` does (its ``light``, its image)."""
        if self.view is None:
            raise CavisError("the VTK renderer is closed")
        actor = self._model.prepare(float(metaballs.radius))
        if actor.GetNumberOfConsumers() == 0:
            actor.attach(self.view.renderer)
        light = self.sun_light(metaballs) if light is None else light
        centers = self._model.upload(self.camera, metaballs, light)
        set_eye(self.view.renderer.GetActiveCamera(), self.camera, centers, float(metaballs.radius))
        self.view.render()
        buf = self.view.read()
        return self._background * buf[:, :, 3:4] + buf[:, :, :3]

    def close(self):
        """Release the windows (idempotent)."""
        self._model.close()
        if self.view is not None:
            self.view.close()
            self.view = None
