"""The billboard actor: a ``vtkActor`` drawing N oriented triangles with a custom shader.

The building block of the VTK renderer's passes (:class:`cavis.render.vtk_billboard.VTKBillboardRenderer`,
:class:`cavis.render._vtk.sunpass.GPUSunPass`) and of the clouds in a
PyVista scene (:func:`cavis.render.add_clouds`). It sets its blend mode
(:data:`cavis.render._vtk.blending.BLEND_MODES`) for its own draw and
restores the GL state after it (:func:`observe_draw`), so no other prop of
the renderer ever sees the mode.

Per-billboard data reach the shader as float vertex attributes (never 8-bit
colors); the arrays live in NumPy buffers reused from frame to frame, which
grow only when the count does.
"""

from __future__ import annotations

import numpy as np

from ...errors import CavisError
from ...gl import require_gl
from . import shaders
from .blending import apply_blend

require_gl()

from vtkmodules.util.misc import calldata_type  # noqa: E402
from vtkmodules.util.vtkConstants import VTK_OBJECT  # noqa: E402
from vtkmodules.vtkCommonCore import vtkFloatArray, vtkIdTypeArray, vtkPoints  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkDataObject, vtkImageData, vtkPolyData  # noqa: E402
from vtkmodules.vtkRenderingCore import vtkActor, vtkTexture  # noqa: E402
from vtkmodules.vtkRenderingOpenGL2 import vtkOpenGLPolyDataMapper  # noqa: E402

#: corners of the equilateral triangle around the unit disc (its inradius is 1)
_TRIANGLE = np.array([[0.0, 2.0], [-np.sqrt(3.0), -1.0], [np.sqrt(3.0), -1.0]])
#: vertices per billboard
K = len(_TRIANGLE)


def corners(reach=1.0):
    """Corners, in units of D, of each billboard's triangle (docs/method.md, 'The billboards').

    The triangle encloses the disc of radius ``reach * D``: 1 for the closed form,
    ``1 + 2 sqrt(2) / n`` for textures of n x n texels, whose bilinear filter spreads R one
    texel diagonal beyond the rim. On a software rasterizer the cost per primitive outweighs
    the extra fragments.
    """
    return (reach * _TRIANGLE).astype(np.float32)


def _bind(vtk_array, values):
    """Point ``vtk_array`` at the C-contiguous 2-D NumPy array ``values`` (no copy)."""
    vtk_array.SetNumberOfComponents(values.shape[1])
    vtk_array.SetVoidArray(values, values.size, 1)
    vtk_array._cavis_values = values  # keep the memory alive
    vtk_array.Modified()


def _rgba(image):
    """``image`` (rows, cols, channels <= 4) as contiguous float32 RGBA, zero-padded.

    VTK uploads 1- and 2-channel images as 8-bit luminance(-alpha), so every
    float texture is given four channels.
    """
    image = np.asarray(image, dtype=np.float32)
    if image.shape[2] == 4:
        return np.ascontiguousarray(image)
    out = np.zeros(image.shape[:2] + (4,), np.float32)
    out[:, :, : image.shape[2]] = image
    return out


def float_texture(image):
    """A ``vtkTexture`` holding ``image`` (rows, cols, channels) as float32 RGBA, unfiltered, clamped.

    Row 0 of ``image`` is texel row 0 (``texelFetch(t, ivec2(col, row))``).
    """
    image = _rgba(image)
    data = vtkImageData()
    data.SetDimensions(image.shape[1], image.shape[0], 1)
    scalars = vtkFloatArray()
    _bind(scalars, image.reshape(-1, image.shape[2]))
    data.GetPointData().SetScalars(scalars)
    tex = vtkTexture()
    tex.SetInputData(data)
    tex.SetColorModeToDirectScalars()
    tex.InterpolateOff()
    tex.MipmapOff()
    tex.RepeatOff()
    tex.EdgeClampOn()
    return tex


def update_float_texture(tex, image):
    """Replace the texels of a :func:`float_texture` (re-uploaded at the next render)."""
    image = _rgba(image)
    data = tex.GetInput()
    data.SetDimensions(image.shape[1], image.shape[0], 1)
    _bind(data.GetPointData().GetScalars(), image.reshape(-1, image.shape[2]))
    data.Modified()
    tex.Modified()


def observe_draw(mapper, begin, end, before=None):
    """Hook a mapper's draw: ``before()`` at its ``StartEvent`` (nothing drawn yet),
    ``begin(program)`` at ``UpdateShaderEvent`` (its shader bound, just before the draw call)
    and ``end()`` at ``ProgressEvent`` (``RenderPieceFinish``, the draw done).

    The callables must not hold the actor (see ``_Uniforms``).
    """

    @calldata_type(VTK_OBJECT)
    def on_update_shader(_caller, _event, program):
        if program is not None:
            begin(program)

    if before is not None:
        mapper.AddObserver("StartEvent", lambda _caller, _event: before())
    mapper.AddObserver("UpdateShaderEvent", on_update_shader)
    mapper.AddObserver("ProgressEvent", lambda _caller, _event: end())


class _Uniforms:
    """The values the shader reads and the blend mode, shared with the mapper's observers.

    The observers must not hold the actor: VTK may drop and re-create the
    actor's Python wrapper while the C++ actor lives on in a renderer.
    ``window`` is the render window whose GL state the draw changes (set by
    :meth:`BillboardActor.attach`, or by the owner before drawing it by hand).
    """

    __slots__ = ("radius", "kappa", "draw_key", "strict", "reader_row", "mode", "window", "pushed",
                 "depth", "clip", "parallel")

    def __init__(self, radius, kappa, mode):
        self.radius, self.kappa = float(radius), float(kappa)
        self.draw_key, self.strict, self.reader_row = -1, False, 0
        self.mode, self.window, self.pushed = mode, None, None
        # soft particles: the scene's depth (a vtkTextureObject), clipping range and projection
        self.depth, self.clip, self.parallel = None, (0.1, 1000.0), False

    def begin_draw(self, program):
        """Before the draw call: the uniforms, then the blend mode over a saved GL state."""
        self.apply(program)
        if self.window is not None and self.pushed is None:
            self.pushed = self.window.GetState()
            self.pushed.Push()
            apply_blend(self.pushed, self.mode)

    def end_draw(self):
        """After the draw call: the GL state as it was before :meth:`begin_draw`."""
        if self.depth is not None:
            self.depth.Deactivate()
        if self.pushed is not None:
            self.pushed.Pop()
            self.pushed = None

    def apply(self, program):
        """Set the uniforms on a bound ``vtkShaderProgram``."""
        program.SetUniformf("cavisKappaLog2", -self.kappa / np.log(2.0))
        program.SetUniformf("cavisRadius", self.radius)
        program.SetUniformf("cavisDrawKey", float(self.draw_key))
        program.SetUniformf("cavisStrict", 1.0 if self.strict else 0.0)
        program.SetUniformi("cavisReaderRow", int(self.reader_row))
        if self.depth is not None:
            self.depth.Activate()
            program.SetUniformi("cavisSceneDepth", self.depth.GetTextureUnit())
            program.SetUniform2f("cavisClip", [float(v) for v in self.clip])
            program.SetUniformi("cavisParallel", int(bool(self.parallel)))


def _forward(name, doc):
    return property(lambda self: getattr(self._uniforms, name),
                    lambda self, value: setattr(self._uniforms, name, value), doc=doc)


class BillboardActor(vtkActor):
    """Billboards of metaballs drawn by a custom shader.

    Parameters
    ----------
    radius : float
        Effective radius D (world units): billboards are squares of side 2D.
    kappa : float
        Extinction coefficient: ``A = exp(-kappa R)``.
    output : {"view", "sun", "sun-ranked"}
        What the fragments write, and with it the blend mode
        (:func:`cavis.render._vtk.shaders.fragment_body`,
        :data:`cavis.render._vtk.blending.BLEND_MODES`).
    atlas : numpy.ndarray, optional
        (levels * n, n, 2) float: per q level an n x n tile of (R, A) at
        texel centers, tiles stacked along the first axis, row 0 of a tile at
        v = -1. Without it R is computed per fragment from the closed form.

    Attributes
    ----------
    draw_key, strict, reader_row
        See the properties.
    soft : bool
        ``"view"``: soft particles (:data:`cavis.render._vtk.shaders.SOFT_DEC`),
        faded by the depth set with :meth:`set_scene_depth` instead of cut by
        a depth test; off by default (the standalone renderer's billboards,
        which no mesh cuts).

    Examples
    --------
    >>> actor = BillboardActor(radius=2.0, kappa=1.0)        # doctest: +SKIP
    >>> actor.set_billboards(centers, u, v, q, light)         # doctest: +SKIP
    >>> actor.attach(renderer)                                 # doctest: +SKIP
    """

    radius = _forward("radius", "D (world units).")
    kappa = _forward("kappa", "Extinction coefficient.")
    draw_key = _forward("draw_key", "Draw only billboards whose key equals it (negative: all).")
    strict = _forward("strict", "Ranked sun pass: reach readers of rank > the billboard's (else >=).")
    reader_row = _forward("reader_row", "Ranked sun pass: first row of ``cavisReaders`` of this render.")

    def __init__(self, *, radius, kappa, output="view", atlas=None):
        super().__init__()
        if output not in shaders.OUTPUTS:
            raise CavisError(f"billboard output must be one of {', '.join(shaders.OUTPUTS)}, got {output!r}")
        self.output = output
        self._soft = False
        self._uniforms = uniforms = _Uniforms(radius, kappa, "view" if output == "view" else "sun")
        self.count = 0
        self._capacity = 0
        self._topology = None
        self._poly = vtkPolyData()
        self._points = vtkPoints()
        self._coords = vtkFloatArray()
        self._poly.SetPoints(self._points)
        self._cells = vtkCellArray()
        self._poly.SetPolys(self._cells)
        self._offsets = vtkIdTypeArray()
        self._conn = vtkIdTypeArray()
        self._arrays = {}
        for name in ("cavisUV", "cavisQI", "cavisIdx"):
            arr = vtkFloatArray()
            arr.SetName(name)
            self._poly.GetPointData().AddArray(arr)
            self._arrays[name] = arr
        mapper = vtkOpenGLPolyDataMapper()
        mapper.SetInputData(self._poly)
        mapper.ScalarVisibilityOff()
        for name in self._arrays:
            mapper.MapDataArrayToVertexAttribute(name, name, vtkDataObject.FIELD_ASSOCIATION_POINTS, -1)
        self.SetMapper(mapper)
        # translucent pass: depth test against opaque props, no depth writes
        self.GetProperty().SetOpacity(0.999)
        self.GetProperty().LightingOff()
        observe_draw(mapper, uniforms.begin_draw, uniforms.end_draw)
        self.readers = None
        self._atlas = None
        if output == "sun-ranked":
            self.readers = float_texture(np.full((1, 1, 4), -1.0))
            self.GetProperty().SetTexture("cavisReaders", self.readers)
        self.set_atlas(atlas)
        self._allocate(1)

    @property
    def soft(self):
        return self._soft

    @soft.setter
    def soft(self, value):
        value = bool(value)
        if value != self._soft:
            self._soft = value
            self.set_atlas(None if self._atlas is None else self._atlas_array)
        if not value:
            self._uniforms.depth = None

    def set_scene_depth(self, depth, clip, parallel):
        """Soft particles: fade by ``depth`` (a depth ``vtkTextureObject`` of the buffer drawn into,
        not attached to it) seen with the clipping range ``clip`` (near, far) and projection."""
        self._uniforms.depth = depth if self._soft else None
        self._uniforms.clip = (float(clip[0]), float(clip[1]))
        self._uniforms.parallel = bool(parallel)

    def set_atlas(self, atlas):
        """Use the texture ``atlas`` (see the class) for R and A, or the closed form (None)."""
        prop = self.GetProperty()
        if self._atlas is not None:
            prop.RemoveTexture("cavisAtlas")
            self._atlas = None
        if atlas is not None:
            atlas = np.asarray(atlas)
            if atlas.ndim != 3 or atlas.shape[2] != 2 or atlas.shape[0] % atlas.shape[1]:
                raise CavisError(f"atlas must be (levels*n, n, 2), got shape {atlas.shape}")
            self._atlas = float_texture(atlas)
            self._atlas_array = atlas
            prop.SetTexture("cavisAtlas", self._atlas)
        n = None if atlas is None else atlas.shape[1]
        self._corners = corners(1.0 if n is None else 1.0 + 2.0 * np.sqrt(2.0) / n)
        if self._capacity:
            self._uv[:] = np.tile(self._corners, (self._capacity, 1))
            self._topology = None  # re-bind the corners at the next upload
        sp = self.GetShaderProperty()
        sp.ClearAllShaderReplacements()
        sp.AddVertexShaderReplacement("//VTK::Normal::Dec", True, shaders.VERTEX_DEC, False)
        sp.AddVertexShaderReplacement("//VTK::CustomEnd::Impl", True, shaders.VERTEX_IMPL, False)
        soft = self._soft and self.output == "view"
        dec = shaders.FRAGMENT_DEC + (shaders.SOFT_DEC if soft else "")
        sp.AddFragmentShaderReplacement("//VTK::Normal::Dec", True, dec, False)
        body = shaders.fragment_body(atlas is not None, self.output, soft=soft)
        sp.AddFragmentShaderReplacement("//VTK::Light::Impl", True, body, False)

    def _allocate(self, n):
        """Make room for ``n`` billboards (growing by doubling)."""
        if n <= self._capacity:
            return
        cap = max(n, 2 * self._capacity, 64)
        self._pts = np.empty((K * cap, 3), np.float32)
        self._uv = np.tile(self._corners, (cap, 1))
        self._qi = np.zeros((K * cap, 4), np.float32)
        self._idx = np.zeros((K * cap, 2), np.float32)
        self._offsets_np = np.arange(0, K * cap + 1, K, dtype=np.int64).reshape(-1, 1)
        self._conn_np = np.arange(K * cap, dtype=np.int64).reshape(-1, 1)
        self._capacity = cap

    def set_billboards(self, centers, u, v, q, light=None, *, key=None, layer=None):
        """Upload the billboards, drawn in the given order.

        Parameters
        ----------
        centers : (N, 3) array_like
            Billboard centers (world units).
        u, v : (N, 3) or (3,) array_like
            Orthonormal axes of each billboard's plane; corner k sits at
            ``center + D * (x_k u + y_k v)`` with (x_k, y_k) from :func:`~cavis.render._vtk.actor.corners`.
        q : (N,) array_like
            Center densities (closed form; in textured mode q is in the atlas).
        light : (N, 3) array_like, optional
            I, the light scattered toward the eye (view pass); default 0.
        key : (N,) array_like of int, optional
            Slab or sun rank of each billboard (see the class); default 0.
        layer : (N,) array_like of int, optional
            Atlas tile row of each billboard (textured mode); default 0.
        """
        centers = np.asarray(centers, np.float64).reshape(-1, 3)
        n = len(centers)
        self._allocate(n)
        D = self.radius
        u = np.asarray(u, np.float64)
        v = np.asarray(v, np.float64)
        pts = self._pts[: K * n].reshape(n, K, 3)
        for k, (x, y) in enumerate(self._corners.astype(np.float64)):
            pts[:, k] = centers + (D * x) * u + (D * y) * v
        qi = self._qi[: K * n].reshape(n, K, 4)
        qi[:, :, 0] = np.asarray(q, np.float32).reshape(n, 1)
        qi[:, :, 1:] = 0.0 if light is None else np.asarray(light, np.float32).reshape(n, 1, 3)
        idx = self._idx[: K * n].reshape(n, K, 2)
        idx[:, :, 0] = 0.0 if key is None else np.asarray(key, np.float32).reshape(n, 1)
        idx[:, :, 1] = 0.0 if layer is None else np.asarray(layer, np.float32).reshape(n, 1)
        self.count = n
        _bind(self._coords, self._pts[: K * n])
        self._points.SetData(self._coords)
        self._points.Modified()
        _bind(self._arrays["cavisQI"], self._qi[: K * n])
        _bind(self._arrays["cavisIdx"], self._idx[: K * n])
        if self._topology != (n, self._capacity):
            # corners and cells depend only on the count: rebound (and uploaded) when it changes
            _bind(self._arrays["cavisUV"], self._uv[: K * n])
            _bind(self._offsets, self._offsets_np[: n + 1])
            _bind(self._conn, self._conn_np[: K * n])
            self._cells.SetData(self._offsets, self._conn)
            # SetData with the arrays it already holds leaves the cell array's time
            # stamp alone, and the mapper then keeps the index buffer of the previous
            # count: a larger set drew only as many billboards as the last one had
            self._cells.Modified()
            self._topology = (n, self._capacity)
        self._poly.Modified()
        self.SetVisibility(n > 0)

    def attach(self, renderer):
        """Add the actor to a ``vtkRenderer`` of a window, its blend mode hooked into its own draw.

        Order-independent transparency is switched off in that renderer (VTK's
        OIT pass replaces every blend function with its own).

        Parameters
        ----------
        renderer : vtkRenderer
            Already in its render window.
        """
        renderer.SetUseOIT(False)
        renderer.AddActor(self)
        self.use_window(renderer.GetRenderWindow())

    def use_window(self, window):
        """Set the render window whose GL state each draw changes and restores."""
        self._uniforms.window = window
