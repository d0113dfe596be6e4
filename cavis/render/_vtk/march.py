"""``VTKMarchRenderer``: the light-volume ray marcher on OpenGL, offscreen.

The model and every convention are those of :class:`cavis.render.march.NumpyMarchRenderer`
(the reference this module is tested against; docs/method.md, 'The light-volume marcher'):
one fragment per pixel marches the pixel's ray through 3D textures,

``cavisVolume``
    (rho, sun depth, W, F) of the frame's :class:`~cavis.render.lightvolume.LightVolume`
    (W and F, the sun's and the sky's factors of multiple scattering, are 0 for single
    scattering; W is 0 and F the sky's first order with ``optics.sky_light``), float32,
    ``GL_LINEAR`` with clamp-to-edge (texel centers at ``(u + 1/2) / P`` for grid
    coordinate u, so texel a is grid point a);
``cavisDiffuse``
    W_d, the isotropic diffused light of multiple scattering (a 2 x 2 x 2 texture of zeros
    without it), filtered as ``cavisVolume``;
``cavisDirection``
    F_J, the diffused light's direction, on the volume's ``direction`` grid (its origin,
    spacing and size are uniforms; zeros without it), filtered as ``cavisVolume``;
``cavisBricks``
    the occupancy bricks, read with ``texelFetch``. In an empty brick the march jumps to the
    first sample past the brick's exit (never beyond: a rounding doubt costs one more look).

The fragment writes ``(S, S_multiple, S_sky, exp(-tau_view))`` and ``(S_diffuse, 0, 0,
exp(-tau_view))`` into two float32 :class:`~cavis.render._vtk.framebuffer.DrawTargets`, blending
off (:data:`OPAQUE` for a ray that stopped; the multiple sums are 0 for single scattering): one
march of each ray gives all five sums. The image is composed on the CPU by
:func:`cavis.render.march.compose` from the per-pixel terms of
:func:`cavis.render.march.pixel_terms`, as for the NumPy march.
The volume is uploaded only when it changes: a camera move re-marches the same textures.

``1 - exp(-delta)`` is its Taylor series to the fourth order below ``delta = 0.1`` (float32
has no ``expm1``; the relative error is below 1e-6 on either side). The hardware's trilinear
filter is exact enough on llvmpipe (float weights: 1e-6 against NumPy in the tests); GPUs
that filter with 8-bit fractional weights may differ by up to about 1e-3.
"""

from __future__ import annotations

import numpy as np

from ...errors import CavisError
from ...gl import check_buffer_size, require_gl
from ..lightvolume import BRICK
from ..march import MAX_SAMPLES, TAU_STOP, _Marcher
from ..multiple import multiple_optics, sky_light
from ..optics import FOUR_PI, phase_table
from ..sun import light_direction, sun_irradiance
from .actor import observe_draw
from .framebuffer import DrawTargets, OffscreenTarget
from . import shaders
from ...glenums import GL_ONE, GL_ZERO
from .quad import screen_quad

#: What the shader writes for the transmittance of a ray that stopped (read back as tau_view = inf).
OPAQUE = 1.0e-30

require_gl()

from vtkmodules.util.vtkConstants import VTK_FLOAT  # noqa: E402
from vtkmodules.vtkRenderingCore import vtkActor  # noqa: E402
from vtkmodules.vtkRenderingOpenGL2 import vtkTextureObject  # noqa: E402


def _texture_3d(window, data, linear):
    """A 3D float texture of ``data`` (Pz, Py, Px, C) float32 C-ordered (x fastest, as GL wants), clamped to its edge."""
    tex = vtkTextureObject()
    tex.SetContext(window)
    mode = vtkTextureObject.Linear if linear else vtkTextureObject.Nearest
    tex.SetMinificationFilter(mode)
    tex.SetMagnificationFilter(mode)
    for wrap in (tex.SetWrapS, tex.SetWrapT, tex.SetWrapR):
        wrap(vtkTextureObject.ClampToEdge)
    pz, py, px, comps = data.shape
    if not tex.Create3DFromRaw(px, py, pz, comps, VTK_FLOAT, data):
        raise CavisError(f"cannot upload a {px}x{py}x{pz} light volume as a 3D texture")
    return tex


def _phase_texture(window, table):
    """A rows x n float texture of the phase tables (rows, n), linear, clamped."""
    data = np.ascontiguousarray(np.stack([table] * 4, axis=-1), dtype=np.float32)
    tex = vtkTextureObject()
    tex.SetContext(window)
    tex.SetMinificationFilter(vtkTextureObject.Linear)
    tex.SetMagnificationFilter(vtkTextureObject.Linear)
    tex.SetWrapS(vtkTextureObject.ClampToEdge)
    tex.SetWrapT(vtkTextureObject.ClampToEdge)
    if not tex.Create2DFromRaw(table.shape[1], table.shape[0], 4, VTK_FLOAT, data):
        raise CavisError("cannot upload the phase table")
    return tex


#: the shader's integer uniforms (every other number is a float)
_INT_UNIFORMS = ("cavisPerspective", "cavisMaxSamples", "cavisMultiple")


class _Hooks:
    """What the mapper's observers read (they must not hold the actor; see actor.py)."""

    def __init__(self, window, sums):
        self.window = window
        self.sums = sums  # the sums output: drawn into self.targets
        self.targets = None  # DrawTargets of the sums, made at the first draw (the context current)
        self.volume = None  # the LightVolume to draw
        self.textures = None  # (volume, bricks, diffuse, direction) of self.uploaded
        self.uploaded = None
        self.phase = None  # (table, texture) of the radiance output
        self.depth = None  # the scene's depth texture (radiance output)
        self.uniforms = {}
        self.active = []
        self.blend = None  # the blend function to restore after a draw of the sums

    def before_draw(self):
        """StartEvent: upload the volume if it changed, make the sums' targets (the context is current)."""
        if self.sums:
            size = tuple(int(n) for n in self.uniforms["cavisSize"])
            if self.targets is None or self.targets.size != size:
                self.release_targets()
                self.targets = DrawTargets(self.window, *size, 2)
        if self.volume is not self.uploaded:
            self.release_volume()
            vol = self.volume
            fields, bricks, diffuse, direction = vol.texture_fields
            self.textures = (_texture_3d(self.window, fields, True), _texture_3d(self.window, bricks, False),
                             _texture_3d(self.window, diffuse, True), _texture_3d(self.window, direction, True))
            vol.release_texture_fields()  # the GPU holds them now
            self.uploaded = vol

    def set_phase(self, table):
        """Use the phase table (radiance output), uploaded again only when it changes."""
        if self.phase is not None and np.array_equal(self.phase[0], table):
            return
        self.release_phase()
        self.phase = (np.array(table), _phase_texture(self.window, table))

    def begin_draw(self, program):
        """UpdateShaderEvent: bind the textures, set the uniforms."""
        bound = dict(zip(("cavisVolume", "cavisBricks", "cavisDiffuse", "cavisDirection"), self.textures))
        if self.phase is not None:
            bound.update(cavisPhase=self.phase[1], cavisDepth=self.depth)
        for name, tex in bound.items():
            tex.Activate()
            program.SetUniformi(name, tex.GetTextureUnit())
        self.active = list(bound.values())
        if self.sums:  # every channel is data, written as it is, never blended
            state = self.window.GetState()
            self.blend = [0, 0, 0, 0]
            state.GetBlendFuncState(self.blend)
            state.vtkglBlendFuncSeparate(GL_ONE, GL_ZERO, GL_ONE, GL_ZERO)
            self.targets.bind()
        for name, value in self.uniforms.items():
            if name in _INT_UNIFORMS:
                program.SetUniformi(name, int(value))
            elif name == "cavisInverse":
                for row in range(4):
                    program.SetUniform4f(f"cavisInverse[{row}]", [float(x) for x in value[row]])
            elif np.ndim(value) == 0:
                program.SetUniformf(name, float(value))
            elif len(value) == 2:
                program.SetUniform2f(name, [float(x) for x in value])
            else:
                program.SetUniform3f(name, [float(x) for x in value])

    def end_draw(self):
        """ProgressEvent (the draw is done): textures released, blending as it was."""
        for tex in self.active:
            tex.Deactivate()
        self.active = []
        if self.targets is not None:
            self.targets.unbind()
        if self.blend is not None:
            self.window.GetState().vtkglBlendFuncSeparate(*self.blend)
            self.blend = None

    def release_volume(self):
        if self.textures is not None:
            for tex in self.textures:
                tex.ReleaseGraphicsResources(self.window)
        self.textures, self.uploaded = None, None

    def release_targets(self):
        if self.targets is not None:
            self.targets.release()
        self.targets = None

    def release_phase(self):
        if self.phase is not None:
            self.phase[1].ReleaseGraphicsResources(self.window)
        self.phase = None


class MarchActor(vtkActor):
    """One screen-filling quad whose fragments march the light volume (see the module).

    Set the volume and the camera with :meth:`set_view`, then render the
    window it is in (or draw it by hand with ``RenderOpaqueGeometry``).

    Parameters
    ----------
    window : vtkRenderWindow
        The window whose context holds its textures.
    output : {"sums", "radiance"}
        ``"sums"``: what the module says the fragment writes (:meth:`sums`). ``"radiance"``: the clouds'
        radiance and transmittance ``(omega E_sun p(theta) S + ..., exp(-tau_view))``
        (with the multiple and sky terms of :mod:`cavis.render.multiple`)
        with the phase from a table (:func:`cavis.render.optics.phase_table`,
        linear in ``sin(theta / 2)``), each ray ending at the depth of the
        scene drawn so far: what :class:`cavis.render._vtk.clouds.CloudActor`
        composites over a PyVista scene.
    """

    def __init__(self, window, output="sums"):
        super().__init__()
        if output not in ("sums", "radiance"):
            raise CavisError(f"march output must be 'sums' or 'radiance', got {output!r}")
        self.output = output
        self._hooks = hooks = _Hooks(window, output == "sums")
        defines = f"#define BRICK {BRICK}\n#define OPAQUE {OPAQUE:.1e}\n"
        if output == "radiance":
            defines += "#define RADIANCE\n"
        self._poly, mapper = screen_quad(self, defines + shaders.MARCH_DEC, shaders.MARCH_IMPL)

        observe_draw(mapper, hooks.begin_draw, hooks.end_draw, before=hooks.before_draw)

    def set_view(self, camera, volume, step, kappa, *, scene=None, depth=None, clip=None, inverse=None):
        """March ``volume`` from the :class:`~cavis.render.camera.EyeCamera` ``camera`` at ``step`` (world units).

        The ``"radiance"`` output also takes the ``scene`` (optics and sun),
        the ``depth`` texture of the geometry drawn so far, the ``clip``
        range (near, far) of the camera that drew it and the ``inverse``
        (4, 4) of its composite projection (row-major): its rays, from its
        near plane, are marched.
        """
        hooks = self._hooks
        hooks.volume = volume
        hx, hy = camera.half_extent
        hooks.uniforms = {
            "cavisEye": camera.position, "cavisForward": camera.forward, "cavisRight": camera.right,
            "cavisUp": camera.up, "cavisHalf": (hx, hy), "cavisPerspective": int(camera.perspective),
            "cavisNear": camera.near, "cavisSize": (camera.width, camera.height),
            "cavisOrigin": volume.origin, "cavisSpacing": volume.spacing,
            "cavisDims": [float(n) for n in volume.shape], "cavisStep": step, "cavisKappa": kappa,
            "cavisTauStop": TAU_STOP, "cavisMaxSamples": int(MAX_SAMPLES),
            "cavisMultiple": int(volume.multiple is not None and not volume.sky_only),
        }
        grid = volume.direction
        hooks.uniforms.update(  # the direction's grid (a 2 x 2 x 2 zero where there is none)
            cavisDirectionOrigin=np.zeros(3) if grid is None else grid.origin,
            cavisDirectionSpacing=1.0 if grid is None else grid.spacing,
            cavisDirectionDims=[2.0] * 3 if grid is None else [float(n) for n in grid.values.shape[:3]])
        if self.output == "radiance":
            hooks.set_phase(np.stack([phase_table(scene.optics), phase_table(multiple_optics(scene.optics))]))
            hooks.depth = depth
            hooks.uniforms.update(cavisLight=light_direction(scene.sun), cavisClip=tuple(clip),
                                  cavisSunRGB=scene.optics.albedo * sun_irradiance(scene.sun) / FOUR_PI,
                                  cavisSkyRGB=sky_light(scene.optics, scene.background, scene.sun),
                                  cavisInverse=np.asarray(inverse, dtype=np.float64))

    def sums(self, target):
        """What the last draw wrote (``"sums"`` output) to ``target`` 0, ``(S, S_multiple, S_sky, T)``,
        or 1, ``(S_diffuse, 0, 0, T)``: a new (H, W, 4) float32 array, row 0 at the top."""
        targets = self._hooks.targets
        if targets is None:
            raise CavisError("the march has not been drawn yet")
        return targets.read(target)

    def release(self):
        """Free the textures and the mapper's buffers (while the window lives)."""
        self._hooks.release_volume()
        self._hooks.release_phase()
        self._hooks.release_targets()
        self.GetMapper().ReleaseGraphicsResources(self._hooks.window)


class VTKMarchRenderer(_Marcher):
    """The light-volume ray marcher on VTK/OpenGL (offscreen); see the module.

    Parameters
    ----------
    scene : cavis.scene.Scene
        As :class:`cavis.render.march.NumpyMarchRenderer`.
    """

    def __init__(self, scene):
        check_buffer_size(scene.camera.width, scene.camera.height, "camera: an image")
        super().__init__(scene)
        self.view = OffscreenTarget(self.camera.width, self.camera.height, "float32")
        self.view.renderer.GetCullers().RemoveAllItems()  # the quad places itself in clip space
        self.actor = MarchActor(self.view.window, "sums")
        self.view.renderer.AddActor(self.actor)

    def integrate(self, volume, radius):
        """The per-pixel sums S and tau_view, (H, W) float32 each, row 0 at the top.

        S is (H, W, 4) where :meth:`cavis.render.NumpyMarchRenderer.integrate`'s
        is. tau_view comes from the float32 transmittance: below about 1e-7 it reads as 0.
        """
        if self.view is None:
            raise CavisError("the VTK march renderer is closed")
        self.actor.set_view(self.camera, volume, self.step * float(radius), self.scene.optics.kappa)
        self.view.render()
        buf = self.actor.sums(0)
        transmittance = buf[:, :, 3].astype(np.float64)
        with np.errstate(divide="ignore"):
            tau = np.where(transmittance > 10 * OPAQUE, -np.log(transmittance), np.inf).astype(np.float32)
        if volume.multiple is None:
            return buf[:, :, 0].copy(), tau
        buf[:, :, 3] = self.actor.sums(1)[:, :, 0]  # 0 where the volume is sky_only
        return buf, tau

    def close(self):
        """Release the textures and the window (idempotent)."""
        if self.view is not None:
            self.view.window.MakeCurrent()
            self.actor.release()
            self.view.close()
            self.view = None
