"""Clouds in any VTK or PyVista scene: :func:`~cavis.render.add_clouds` and :class:`CloudActor`.

The actor is one prop of the renderer's translucent pass. It draws the
clouds with billboards or, where ``render.renderer`` says so (``"auto"``
for thick clouds, :mod:`cavis.render.auto`; ``"vtk-march"``), with the
light-volume march (:mod:`cavis.render._vtk.march`). When VTK draws it:

1. **Billboards for this camera.** The mapper's ``StartEvent`` (before
   anything of this prop is drawn) reads the renderer's current camera and,
   if it moved or the clouds changed, orients the billboards to it, sorts
   them far to near and gives each the light scattered toward this eye
   (:func:`cavis.render.billboard.eye_billboards`); the sun pass only when
   the metaballs or the sun change (``CloudActor.sun_passes``).
2. **The clouds' own buffer.** Still in that event, the scene drawn so far
   (color and depth) is copied into textures (``_Buffers.copy_scene``), and
   the billboards are drawn into a private framebuffer of the viewport's
   size, as in :class:`cavis.render.vtk_billboard.VTKBillboardRenderer`: the
   clouds' radiance L and transmittance T in front of the opaque geometry.
   The billboards are soft particles (:mod:`cavis.render._vtk.shaders`),
   faded by the scene's depth instead of cut by a depth test. The fade costs
   about as much again per fragment on a software rasterizer, so it is used
   only in frames where a visible opaque prop's bounds reach into the
   metaballs' box; other frames keep the plain billboards and a depth test.
   Marched clouds instead draw one screen-filling quad into that buffer, which
   marches the light volume (made, like the sun pass, only when the clouds or
   the sun change) along the camera's own rays (its composite projection
   inverted, so tiles and off-center views get their rays), each ray ending at
   the depth of the scene. Within the cross-fade band of ``"auto"`` both are
   drawn, the march into a second buffer made on the first such frame
   (docs/method.md, 'Choosing a method without a jump').
3. **Composite.** The actor's own geometry, one screen-filling triangle pair,
   then writes ``encode(decode(scene) * T + exposure * L)`` where a cloud is,
   with the exposure and transfer function of :mod:`cavis.render.image`. With
   ``sky=True`` the pixels where no geometry was drawn start from the scene's
   sky (:mod:`cavis.render.background`) instead of the renderer's background.
   Pixels no cloud covers are left untouched.

The GL state each step changes (framebuffer bindings, blend, depth test and
mask) is saved before and restored after, so other props never notice the
clouds. The renderer's order-independent transparency and depth peeling
are kept off (``_keep_compatible``). A multisampled window stays
multisampled (the clouds, composited per pixel, are not smoothed by it;
the edges of the meshes they do not cover are). VTK draws
translucent props in the order they were added and they write no depth: a
translucent prop added *before* the clouds is drawn under them even where it
stands in front (add the clouds first, or accept it).
"""

from __future__ import annotations

import warnings
import weakref

import numpy as np

from ...errors import CavisError
from ...gl import require_gl
from ..background import background_radiance
from ..image import scene_exposure
from ..auto import march_weight
from ..lightvolume import light_volume_key, scene_light_volume
from .actor import observe_draw
from .march import MarchActor
from . import shaders
from .camera import camera_key, eye_of, inverse_projection
from .. import make_renderer
from ...glenums import (GL_BLEND, GL_COLOR_BUFFER_BIT, GL_DEPTH_BUFFER_BIT, GL_DEPTH_TEST, GL_DRAW_FRAMEBUFFER,
                        GL_NEAREST, GL_SAMPLES, GL_SCISSOR_BOX, GL_VIEWPORT)
from .quad import screen_quad, set_box
from .renderer import BillboardModel

require_gl()

from vtkmodules.util.vtkConstants import VTK_FLOAT, VTK_UNSIGNED_CHAR  # noqa: E402
from vtkmodules.vtkRenderingCore import vtkActor  # noqa: E402
from vtkmodules.vtkRenderingOpenGL2 import vtkOpenGLFramebufferObject, vtkTextureObject  # noqa: E402

#: half extent of the bounds of clouds without metaballs that draw the sky (world units)
SKY_EXTENT = 1e12
#: billboards faded by the scene's depth (soft particles, :data:`cavis.render._vtk.shaders.SOFT_DEC`)
#: instead of cut by a depth test; False only to show, in a test, the rings that the cut draws
_SOFT_PARTICLES = True


def _gl_box(state, enum):
    """(x, y, width, height) of a GL box (the viewport, the scissor box) from ``state``."""
    box = np.zeros(4, np.int32)
    state.vtkglGetIntegerv(enum, box)
    return tuple(int(v) for v in box)


class _Buffers:
    """The textures and framebuffer the clouds' draws use, at the size of the viewport drawn into."""

    def __init__(self, window, width, height, framebuffer):
        self.window, self.size = window, (width, height)
        fmt = VTK_FLOAT if framebuffer == "float32" else VTK_UNSIGNED_CHAR
        self.clouds = self._texture(width, height, 4, fmt)
        self.scene = self._texture(width, height, 4, VTK_UNSIGNED_CHAR)
        self.depth = vtkTextureObject()
        self.depth.SetContext(window)
        if not self.depth.AllocateDepth(width, height, vtkTextureObject.Float32):
            raise CavisError("cannot allocate the clouds' depth texture")
        self.sky = None
        self._format = fmt
        # the march of a cross-faded frame and its color-only framebuffer (made when first needed)
        self.march = self.march_fbo = None
        state = window.GetState()
        state.PushFramebufferBindings()
        self.fbo = self._framebuffer(self.clouds, self.depth)
        # the march reads the depth as a texture: a framebuffer without it as an attachment
        self.color_fbo = self._framebuffer(self.clouds)
        state.PopFramebufferBindings()
        # made for a multisampled scene (copy_scene)
        self.resolve_fbo = self.resolved_depth_fbo = None
        # what the draws read: the copies above, or the resolved multisampled scene
        self.scene_in, self.depth_in, self.depth_fbo = self.scene, self.depth, self.fbo

    def _texture(self, width, height, components, vtk_type):
        tex = vtkTextureObject()
        tex.SetContext(self.window)
        if not tex.Allocate2D(width, height, components, vtk_type):
            raise CavisError(f"cannot allocate a {width}x{height} texture for the clouds")
        return tex

    def _framebuffer(self, color, depth=None):
        """A framebuffer drawing into the texture ``color`` (depth-tested against ``depth``), left bound."""
        fbo = vtkOpenGLFramebufferObject()
        fbo.SetContext(self.window)
        fbo.Bind()
        fbo.AddColorAttachment(0, color)
        if depth is not None:
            fbo.AddDepthAttachment(depth)
        fbo.ActivateDrawBuffer(0)
        return fbo

    def march_target(self):
        """The framebuffer of :attr:`march`, the march's own texture in a cross-faded frame (made on first use).

        Color only, as :attr:`color_fbo`: the march reads the scene's depth as a texture.
        """
        if self.march_fbo is None:
            width, height = self.size
            self.march = self._texture(width, height, 4, self._format)
            state = self.window.GetState()
            state.PushFramebufferBindings()
            try:
                self.march_fbo = self._framebuffer(self.march)
            finally:
                state.PopFramebufferBindings()
        return self.march_fbo

    def set_sky(self, pixels):
        """Upload the sky of each pixel, (height, width, 4) float32 (row 0 at the bottom)."""
        if self.sky is not None:
            self.sky.ReleaseGraphicsResources(self.window)
        self.sky = vtkTextureObject()
        self.sky.SetContext(self.window)
        self._sky_pixels = pixels  # the upload reads it
        if not self.sky.Create2DFromRaw(pixels.shape[1], pixels.shape[0], 4, VTK_FLOAT, pixels):
            raise CavisError("cannot upload the sky texture of the clouds")

    def release(self):
        """Free the GL objects (while the window's context is alive)."""
        for tex in (self.clouds, self.scene, self.depth, self.sky, self.march):
            if tex is not None:
                tex.ReleaseGraphicsResources(self.window)
        for fbo in (self.fbo, self.color_fbo, self.resolved_depth_fbo, self.resolve_fbo, self.march_fbo):
            if fbo is not None:
                fbo.ReleaseGraphicsResources(self.window)

    def copy_scene(self, state, x0, y0):
        """The color and depth drawn so far in the viewport at (x0, y0), into :attr:`scene_in` and :attr:`depth_in`.

        A single-sample framebuffer is copied into :attr:`scene` and
        :attr:`depth`. A multisampled one cannot be copied into a texture
        (``glCopyTexImage2D`` refuses it): it is resolved instead
        (``glBlitFramebuffer``, which averages the color samples and keeps
        one depth sample per pixel) into a single-sample framebuffer made as
        VTK makes the window's display framebuffer, so that its depth format
        is the source's, which a depth blit needs (a blit into the float
        depth texture fails), and its own textures are read. Copying from
        that framebuffer fails as well on llvmpipe (GL_INVALID_OPERATION).
        """
        width, height = self.size
        samples = np.zeros(1, np.int32)
        state.vtkglGetIntegerv(GL_SAMPLES, samples)
        if samples[0] == 0:
            self.scene.CopyFromFrameBuffer(x0, y0, 0, 0, width, height)
            self.depth.CopyFromFrameBuffer(x0, y0, 0, 0, width, height)
            self.scene_in, self.depth_in, self.depth_fbo = self.scene, self.depth, self.fbo
            return
        state.PushFramebufferBindings()
        try:
            if self.resolve_fbo is None:
                self._make_resolve(state)
            self.resolve_fbo.Bind(GL_DRAW_FRAMEBUFFER)
            state.vtkglBlitFramebuffer(x0, y0, x0 + width, y0 + height, 0, 0, width, height,
                                       GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT, GL_NEAREST)
        finally:
            state.PopFramebufferBindings()
        self.scene_in = self.resolve_fbo.GetColorAttachmentAsTextureObject(0)
        self.depth_in = self.resolve_fbo.GetDepthAttachmentAsTextureObject()
        self.depth_fbo = self.resolved_depth_fbo

    def _make_resolve(self, state):
        width, height = self.size
        state.PushFramebufferBindings()  # populating binds the framebuffer for drawing and reading
        try:
            self.resolve_fbo = vtkOpenGLFramebufferObject()
            self.resolve_fbo.SetContext(self.window)
            if not self.resolve_fbo.PopulateFramebuffer(width, height, True, 1, VTK_UNSIGNED_CHAR, True, 32, 0,
                                                        bool(self.window.GetStencilCapable())):
                raise CavisError("cannot make the framebuffer that resolves the multisampled scene")
            # the hard depth test (soft particles off) against the resolved depth
            resolved_depth = self.resolve_fbo.GetDepthAttachmentAsTextureObject()
            self.resolved_depth_fbo = self._framebuffer(self.clouds, resolved_depth)
        finally:
            state.PopFramebufferBindings()


class _Resources:
    """The GL objects the clouds own: the view pass's model (and a GPU sun pass's window) and the buffers.

    Released by :meth:`CloudActor.close`, or when the hooks are collected
    (the plotter closed, the actor removed or replaced), so a plotter that
    is simply closed leaks no window.
    """

    def __init__(self, model):
        self.model, self.buffers, self.march = model, None, None

    def release_buffers(self):
        if self.buffers is not None:
            self.buffers.release()
            self.buffers = None

    def release_march(self):
        if self.march is not None:
            self.march.release()
            self.march = None

    def close(self):
        self.release_buffers()
        self.release_march()
        self.model.close()


def metered_exposure(scene, metaballs):
    """The clouds' exposure: ``render.exposure``, or for ``"auto"`` the meter read once on ``metaballs``.

    The meter (:func:`cavis.render.image.scene_exposure`) reads the clouds as
    ``cavis render`` draws them, from the scene's own camera, so the value
    does not follow the plotter's camera. :func:`cavis.render.add_clouds` reads it for the
    clouds it is given, and ``CloudActor.update`` again when it is given
    a scene, on that update's clouds; a later ``update(metaballs)`` keeps it,
    so an animation does not pump.
    """
    def first_frame():
        with make_renderer(scene) as renderer:
            return renderer.render(metaballs)

    return scene_exposure(scene, first_frame)


class _Hooks:
    """What the mapper's observers read and change; they must not hold the actor (see actor.py)."""

    def __init__(self, scene, metaballs, sky):
        self.scene, self.metaballs, self.sky = scene, metaballs, sky
        self.res = _Resources(BillboardModel(scene))
        weakref.finalize(self, self.res.close)
        self.light = None  # E per metaball, for self.metaballs and the scene's sun
        self.volume = None  # the light volume, for self.metaballs and the scene's sun (the march)
        self.weight = 0.0  # the march's share of this camera's frame (render.renderer; auto.march_weight)
        self.sun_passes = 0
        self.camera_key = None
        self.renderer = None  # weak reference, set when the actor is added
        self.active = []  # textures activated for the composite draw
        self.pushed = None
        self.origin = (0, 0)  # of the viewport drawn into
        self._sky_pixels, self._sky_changed, self._sky_key = None, True, None
        self.closed = False
        self.soft = False  # whether the last billboard frame drew soft particles
        self._box_of = None  # (metaballs, (lo, hi)) of their spheres' box
        self.exposure = metered_exposure(scene, metaballs)

    model = property(lambda self: self.res.model)
    buffers = property(lambda self: self.res.buffers)

    def set(self, metaballs=None, scene=None):
        if scene is not None and scene is not self.scene:
            sun_changed = scene.sun != self.scene.sun or scene.optics != self.scene.optics
            if scene.render != self.scene.render or scene.optics.kappa != self.scene.optics.kappa:
                self.res.model.close()
                self.res.model = BillboardModel(scene)
            else:
                self.model.scene = scene
            if sun_changed:
                self.light = None
            if light_volume_key(scene) != light_volume_key(self.scene):
                self.volume = None  # what the light volume depends on, besides the metaballs
            self.scene = scene
            self.exposure = metered_exposure(scene, self.metaballs if metaballs is None else metaballs)
        if metaballs is not None:
            self.metaballs = metaballs
            self.light = self.volume = None
        self.camera_key = None

    def _box(self):
        """(lo, hi) of the box of the metaballs' spheres, or None without metaballs (computed once per set)."""
        balls = self.metaballs
        if self._box_of is None or self._box_of[0] is not balls:
            box = None
            if len(balls):
                box = (balls.centers.min(axis=0) - balls.radius, balls.centers.max(axis=0) + balls.radius)
            self._box_of = (balls, box)
        return self._box_of[1]

    def _renderer(self):
        ren = None if self.renderer is None else self.renderer()
        if ren is None:
            raise CavisError("the clouds were not added with add_clouds (or their renderer is gone)")
        return ren

    def before_draw(self):
        """The mapper's StartEvent: billboards (or the march) for this camera, drawn into the private buffer.

        Sizes and positions come from the viewport VTK is drawing into (a
        subplot, a supersampled or tiled render), not from the window.
        """
        if self.closed:
            return
        ren = self._renderer()
        window = ren.GetRenderWindow()
        state = window.GetState()
        x0, y0, width, height = _gl_box(state, GL_VIEWPORT)
        cam = ren.GetActiveCamera()
        balls = self.metaballs
        actor = self.model.prepare(float(balls.radius))
        key = camera_key(cam, width, height)
        if key != self.camera_key:
            eye = eye_of(cam, width, height)
            # 0: billboards, 1: the march, between: both, cross-faded in the composite
            self.weight = march_weight(self.scene, balls, eye)
            if self.weight > 0.0:
                if self.volume is None:
                    self.volume = scene_light_volume(balls, self.scene)
                    self.sun_passes += 1
                self.eye = eye
            if self.weight < 1.0:
                if self.light is None:
                    self.light = self.model.sun_light(balls)
                    self.sun_passes += 1
                    window.MakeCurrent()  # a GPU sun pass renders in a window of its own
                self.model.upload(eye, balls, self.light)
            sky_key = (key, self.scene.background, self.scene.sun)  # the view and the light, not the metaballs
            if self.sky and sky_key != self._sky_key:
                self._sky_pixels, self._sky_key = self._sky(cam, width, height), sky_key
                self._sky_changed = True
            self.camera_key = key
        if self.buffers is None or self.buffers.window is not window or self.buffers.size != (width, height):
            self.res.release_buffers()
            self.res.buffers = _Buffers(window, width, height, self.scene.render.framebuffer)
            self._sky_changed = True
        buf = self.buffers
        if self.sky and self._sky_changed:
            buf.set_sky(self._sky_pixels)
            self._sky_changed = False
        # the scene so far, from the framebuffer VTK is drawing into
        buf.copy_scene(state, x0, y0)
        self.origin = (x0, y0)
        # soft particles only where a visible opaque prop reaches into the clouds' box (module docstring)
        marching, billboards = self.weight >= 1.0, self.weight < 1.0
        soft = _SOFT_PARTICLES and billboards and _props_reach(ren, self._box())
        self.soft = soft
        if billboards:  # (a marched frame leaves the billboards' shader alone)
            actor.soft = soft
            actor.set_scene_depth(buf.depth_in, cam.GetClippingRange(), cam.GetParallelProjection())
        scissor = _gl_box(state, GL_SCISSOR_BOX)
        state.PushFramebufferBindings()
        try:
            # the march and soft billboards read the depth: it is no attachment of their target
            target = buf.color_fbo if marching or soft else buf.depth_fbo
            # a cross-faded frame: the billboards in buf.clouds, the march in buf.march
            targets = [(target, marching)] + ([(buf.march_target(), True)] if self.blending else [])
            state.vtkglViewport(0, 0, width, height)
            state.vtkglScissor(0, 0, width, height)
            state.vtkglClearColor(0.0, 0.0, 0.0, 1.0)
            for fbo, march in targets:
                fbo.Bind()
                fbo.ActivateDrawBuffer(0)
                state.vtkglClear(GL_COLOR_BUFFER_BIT)
                if march:
                    self._march(ren, window, cam)
                elif actor.count:
                    actor.use_window(window)
                    actor.RenderTranslucentPolygonalGeometry(ren)
        finally:
            state.PopFramebufferBindings()
            state.vtkglViewport(x0, y0, width, height)
            state.vtkglScissor(*scissor)

    @property
    def blending(self):
        """Whether this camera's frame is cross-faded (both methods drawn, the weight strictly between 0 and 1)."""
        return 0.0 < self.weight < 1.0

    def _march(self, ren, window, cam):
        """Draw the light-volume march into the clouds' buffer (radiance, transmittance), blending off."""
        res = self.res
        if res.march is None or res.march._hooks.window is not window:
            res.release_march()
            res.march = MarchActor(window, "radiance")
        scene = self.scene
        width, height = self.buffers.size
        inverse = inverse_projection(cam, width, height)
        res.march.set_view(self.eye, self.volume, scene.render.march_step * float(self.metaballs.radius),
                           scene.optics.kappa, scene=scene, depth=self.buffers.depth_in, clip=cam.GetClippingRange(),
                           inverse=inverse)
        state = window.GetState()
        state.Push()
        try:
            state.vtkglDisable(GL_BLEND)
            state.vtkglDisable(GL_DEPTH_TEST)
            state.vtkglDepthMask(False)
            res.march.RenderOpaqueGeometry(ren)
        finally:
            state.Pop()

    def _sky(self, cam, width, height):
        """The scene's sky along each pixel's ray of this viewport, (height, width, 4) float32, row 0 at the bottom.

        The rays are the camera's own (its composite projection inverted), so
        a tile of an enlarged screenshot or an off-center view gets its sky.
        """
        inverse = inverse_projection(cam, width, height)
        x = (np.arange(width) + 0.5) * (2.0 / width) - 1.0
        y = (np.arange(height) + 0.5) * (2.0 / height) - 1.0
        gx, gy = np.meshgrid(x, y)
        ends = []
        for z in (-1.0, 1.0):
            ndc = np.stack([gx, gy, np.full_like(gx, z), np.ones_like(gx)], axis=-1)
            world = ndc @ inverse.T
            ends.append(world[..., :3] / world[..., 3:4])
        rays = ends[1] - ends[0]
        rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
        sky = background_radiance(self.scene.background, rays, self.scene.sun)
        return np.ascontiguousarray(np.concatenate([sky, np.ones((height, width, 1))], axis=-1), dtype=np.float32)

    def begin_composite(self, program):
        """UpdateShaderEvent of the composite quad: its textures and uniforms, blending off."""
        ren = self._renderer()
        buf = self.buffers
        state = ren.GetRenderWindow().GetState()
        state.Push()
        self.pushed = state
        state.vtkglDisable(GL_BLEND)
        state.vtkglDisable(GL_DEPTH_TEST)
        state.vtkglDepthMask(False)
        blending = self.blending
        textures = {"cavisClouds": buf.clouds, "cavisScene": buf.scene_in, "cavisDepth": buf.depth_in,
                    "cavisSky": buf.sky if buf.sky is not None else buf.clouds,
                    "cavisMarch": buf.march if blending else buf.clouds}
        for name, tex in textures.items():
            tex.Activate()
            program.SetUniformi(name, tex.GetTextureUnit())
        self.active = list(textures.values())
        program.SetUniformf("cavisWeight", float(self.weight) if blending else 0.0)
        program.SetUniformf("cavisExposure", self.exposure)
        program.SetUniformi("cavisFilmic", int(self.scene.render.tone_map == "filmic"))
        program.SetUniformi("cavisUseSky", int(bool(self.sky and buf.sky is not None)))
        program.SetUniform2i("cavisOrigin", [int(v) for v in self.origin])

    def end_composite(self):
        """ProgressEvent (the draw is done): textures released, GL state restored."""
        for tex in self.active:
            tex.Deactivate()
        self.active = []
        if self.pushed is not None:
            self.pushed.Pop()
            self.pushed = None

    def close(self):
        self.closed = True
        self.res.close()


#: the object name of every CloudActor: the props it ignores when it looks for meshes that cut it
_NAME = "cavis clouds"


def _props_reach(renderer, box):
    """Whether a visible opaque prop other than clouds has bounds that reach into ``box`` (lo, hi), or None.

    Only such a prop can cut a billboard inside the box; 2-D props (text) have no bounds.
    """
    if box is None:
        return False
    lo, hi = box
    props = renderer.GetViewProps()
    props.InitTraversal()
    for _ in range(props.GetNumberOfItems()):
        prop = props.GetNextProp()
        if prop is None or not prop.GetVisibility() or prop.GetObjectName() == _NAME:
            continue
        if not prop.HasOpaqueGeometry():  # translucent props write no depth (VTK: and draw after)
            continue
        bounds = prop.GetBounds() if hasattr(prop, "GetBounds") else None
        if bounds is None or bounds[0] > bounds[1]:
            continue
        b = np.asarray(bounds, float).reshape(3, 2)
        if np.all(b[:, 0] <= hi) and np.all(b[:, 1] >= lo):
            return True
    return False


class CloudActor(vtkActor):
    """The clouds of a :class:`~cavis.metaball.MetaballSet` as one prop of a VTK or PyVista scene.

    A :class:`~vtkmodules.vtkRenderingCore.vtkActor`, so a
    :class:`~vtkmodules.vtkRenderingCore.vtkRenderer` or a :class:`pyvista.Plotter` holds it like
    any other. Make it with :func:`~cavis.render.add_clouds`; see :mod:`cavis.render._vtk.clouds` for
    how it draws. Its bounds are those of the metaballs' spheres, so
    ``plotter.reset_camera()`` and VTK's clipping range take the clouds in.

    Attributes
    ----------
    scene : cavis.scene.Scene
        Optics, sun, render options and exposure in use.
    metaballs : cavis.metaball.MetaballSet
        The clouds drawn.
    sun_passes : int
        How many times the light reaching the metaballs was computed, the
        billboards' sun pass and the march's light volume counting one
        each: once per :meth:`update` that changes the metaballs or the sun
        (twice for a frame inside the cross-fade band of "auto", which draws
        both), and not for a camera move, except the first time one takes
        "auto" to a method whose light this set has not had yet.
    """

    def __init__(self, metaballs, scene, *, sky=False):
        super().__init__()
        self._hooks = hooks = _Hooks(scene, metaballs, sky)
        self.SetObjectName(_NAME)
        self._poly, mapper = screen_quad(self, shaders.COMPOSITE_DEC, shaders.COMPOSITE_IMPL)
        self.GetProperty().SetOpacity(0.999)  # the translucent pass, after every opaque prop

        observe_draw(mapper, hooks.begin_composite, hooks.end_composite, before=hooks.before_draw)
        self._set_bounds()

    scene = property(lambda self: self._hooks.scene)
    metaballs = property(lambda self: self._hooks.metaballs)
    sun_passes = property(lambda self: self._hooks.sun_passes)

    def _set_bounds(self):
        box = self._hooks._box()
        # the sky alone: bounds around everything, so no camera's frustum culls it, left out of
        # the bounds that reset_camera and the clipping range use
        set_box(self._poly, *(box or (np.full(3, -SKY_EXTENT), np.full(3, SKY_EXTENT))))
        self.SetUseBounds(box is not None)
        self.SetVisibility(box is not None or bool(self._hooks.sky))

    def update(self, metaballs=None, *, scene=None):
        """Show other clouds, or the same under another sun or other optics.

        Parameters
        ----------
        metaballs : cavis.metaball.MetaballSet, optional
            The new clouds (e.g. the next frame of an animation).
        scene : cavis.scene.Scene, optional
            A new scene: its sun, optics and render options apply from the next render.
        """
        if self._hooks.closed:
            raise CavisError("these clouds were closed; add new ones with add_clouds")
        self._hooks.set(metaballs, scene)
        self._set_bounds()
        self.Modified()

    def close(self):
        """Release the actor's GL objects and its sun pass's window; the actor draws nothing after it.

        Closing the plotter, or removing or replacing the actor, releases
        them too (when the actor is collected).
        """
        self._hooks.close()
        self.SetVisibility(False)


def _keep_compatible(renderer, warn=False):
    """Switch off what the clouds cannot draw with: OIT and depth peeling (they replace the blend).

    Run again at the start of every render of the window, so turning one of
    them on later (``plotter.enable_anti_aliasing("msaa")``,
    ``enable_depth_peeling()``) gives a warning and correct clouds instead
    of a silently wrong image.
    """
    changed = []
    if renderer.GetUseOIT():
        renderer.SetUseOIT(False)
        changed.append("order-independent transparency")
    if renderer.GetUseDepthPeeling():
        renderer.SetUseDepthPeeling(False)
        changed.append("depth peeling")
    if warn and changed:
        warnings.warn(f"cavis clouds: switched off {', '.join(changed)}, which the clouds cannot be drawn with",
                      RuntimeWarning, stacklevel=2)


def add_clouds(plotter, metaballs, scene, *, name=None, sky=False):
    """Add clouds to an existing PyVista plotter (or a ``vtkRenderer``).

    Parameters
    ----------
    plotter : pyvista.Plotter or vtkRenderer
        On or off screen. Its renderer's order-independent transparency and
        depth peeling are switched off; its window's multisampling is kept
        (see :mod:`cavis.render._vtk.clouds`).
    metaballs : cavis.metaball.MetaballSet
    scene : cavis.scene.Scene
        Optics, sun, ``render`` options (sun pass, textures, framebuffer)
        and ``render.exposure``; its camera is not used: the clouds follow
        the plotter's camera.
    name : str, optional
        The actor's name in the plotter (PyVista replaces an actor of the same name).
    sky : bool
        Show the scene's sky (``scene.background``) where no geometry is,
        as ``cavis render`` does, instead of the plotter's background.

    Returns
    -------
    CloudActor
        ``actor.update(metaballs)`` swaps the clouds (for animations).

    Examples
    --------
    >>> import pyvista as pv                                          # doctest: +SKIP
    >>> plotter = pv.Plotter(off_screen=True)                         # doctest: +SKIP
    >>> plotter.add_mesh(pv.Plane(center=(40, 40, 0), i_size=80, j_size=80))  # doctest: +SKIP
    >>> clouds = add_clouds(plotter, balls, scene)                    # doctest: +SKIP
    >>> plotter.show(screenshot="clouds.png")                         # doctest: +SKIP
    """
    renderer = getattr(plotter, "renderer", plotter)
    if not hasattr(renderer, "GetRenderWindow") or renderer.GetRenderWindow() is None:
        raise CavisError("add_clouds needs a pyvista.Plotter or a vtkRenderer that is in a render window")
    window = renderer.GetRenderWindow()
    _keep_compatible(renderer)
    window.AddObserver("StartEvent", lambda _caller, _event: _keep_compatible(renderer, warn=True))
    actor = CloudActor(metaballs, scene, sky=sky)
    actor._hooks.renderer = weakref.ref(renderer)
    if hasattr(plotter, "add_actor"):
        plotter.add_actor(actor, name=name, reset_camera=False, pickable=False)
    else:
        renderer.AddActor(actor)
    return actor
