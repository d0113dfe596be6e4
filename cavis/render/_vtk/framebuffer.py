"""An offscreen VTK window whose color buffer is read back as floats.

:class:`OffscreenTarget` owns one render window, one renderer and a
``vtkFramebufferPass`` that renders into a texture of the chosen precision:

``"float32"``
    a 32-bit float RGBA texture: blending is exact to float rounding and
    values are never clamped;
``"uint8"``
    an 8-bit normalized RGBA texture, like the window of the paper's day: every blend result
    is rounded to a multiple of 1/255 and clamped to [0, 1] (docs/method.md, 'The view pass').

The window, pass and texture persist across renders; :meth:`~OffscreenTarget.read` downloads
the whole buffer (rows flipped so that row 0 is the top of the image). :class:`DrawTargets`
are float textures a single draw writes several of at once.
"""

from __future__ import annotations

import numpy as np

from ... import interrupt
from ...errors import CavisError
from ...gl import check_buffer_size, require_gl
from ...glenums import GL_FLOAT, GL_RGBA32F
from ...scene import FRAMEBUFFERS


def _download(window, texture, out):
    """Download the RGBA ``texture`` into ``out`` (H, W, 4) float32, GL's rows (bottom-up); returns it flat."""
    from vtkmodules.util.vtkConstants import VTK_FLOAT

    window.MakeCurrent()
    h, w = out.shape[:2]
    flat = out.reshape(-1)
    texture.Download().Download2D(VTK_FLOAT, flat, [w, h], 4, [0, 0])
    return flat


class DrawTargets:
    """``count`` float32 RGBA textures of one size on a framebuffer of their own: a draw's outputs.

    A fragment shader that has more than four values to write writes ``gl_FragData[i]``
    into target i. Bind the targets just before the draw call (a mapper's
    ``UpdateShaderEvent``) and unbind them when it is done: the draw goes to
    them instead of the render pass's buffer, at the viewport the pass set
    (make them the pass's size). Every fragment of the draw must write every target: they are
    never cleared.

    Parameters
    ----------
    window : vtkRenderWindow
        Its context is current (a draw's observers run inside ``Render``).
    width, height, count : int

    Attributes
    ----------
    size : tuple of int
        ``(width, height)``.
    """

    def __init__(self, window, width, height, count):
        from vtkmodules.util.vtkConstants import VTK_FLOAT
        from vtkmodules.vtkRenderingOpenGL2 import vtkOpenGLFramebufferObject, vtkTextureObject

        self.window, self.count, self.size = window, int(count), (int(width), int(height))
        self.textures = []
        for _ in range(self.count):
            tex = vtkTextureObject()
            tex.SetContext(window)
            tex.SetInternalFormat(GL_RGBA32F)
            tex.SetDataType(GL_FLOAT)
            if not tex.Create2D(int(width), int(height), 4, VTK_FLOAT, False):
                raise CavisError(f"cannot make a {width}x{height} float32 draw target")
            self.textures.append(tex)
        self.fbo = vtkOpenGLFramebufferObject()
        self.fbo.SetContext(window)
        state = window.GetState()
        state.PushFramebufferBindings()
        self.fbo.Bind()
        for index, tex in enumerate(self.textures):
            self.fbo.AddColorAttachment(index, tex)
        state.PopFramebufferBindings()
        self.bound = False

    def bind(self):
        """Draw into the targets (the framebuffer that was bound is saved)."""
        self.window.GetState().PushFramebufferBindings()
        self.fbo.Bind()
        self.fbo.ActivateDrawBuffers(self.count)
        self.bound = True

    def unbind(self):
        """Back to the framebuffer that was bound before :meth:`bind` (a no-op when not bound)."""
        if self.bound:
            self.window.GetState().PopFramebufferBindings()
            self.bound = False

    def read(self, index):
        """Target ``index`` as a new (H, W, 4) float32 array, row 0 at the top."""
        tex = self.textures[index]
        out = np.empty((tex.GetHeight(), tex.GetWidth(), 4), np.float32)
        _download(self.window, tex, out)
        return out[::-1]

    def release(self):
        """Free the framebuffer and the textures (while the window lives)."""
        self.fbo.ReleaseGraphicsResources(self.window)
        for tex in self.textures:
            tex.ReleaseGraphicsResources(self.window)
        self.textures = []


class OffscreenTarget:
    """One offscreen window rendering into a float or 8-bit color texture.

    Parameters
    ----------
    width, height : int
        Size in pixels.
    framebuffer : {"float32", "uint8"}
        Precision of the color buffer.

    Attributes
    ----------
    window : vtkRenderWindow
    renderer : vtkRenderer
        Order-independent transparency off, no multisampling.
    """

    def __init__(self, width, height, framebuffer="float32"):
        if framebuffer not in FRAMEBUFFERS:
            raise CavisError(f"framebuffer must be one of {', '.join(FRAMEBUFFERS)}, got {framebuffer!r}")
        require_gl()
        from vtkmodules.vtkRenderingCore import vtkRenderer, vtkRenderWindow
        from vtkmodules.vtkRenderingOpenGL2 import (
            vtkFramebufferPass,
            vtkRenderStepsPass,
            vtkTextureObject,
        )

        self.framebuffer = framebuffer
        self.window = vtkRenderWindow()
        self.window.SetOffScreenRendering(1)
        self.window.SetMultiSamples(0)
        self.window.SetAlphaBitPlanes(1)
        self.renderer = vtkRenderer()
        self.renderer.SetUseOIT(False)
        self.renderer.SetUseDepthPeeling(False)
        self.renderer.SetBackgroundAlpha(1.0)
        self.window.AddRenderer(self.renderer)
        self._pass = vtkFramebufferPass()
        fmt = vtkTextureObject.Float32 if framebuffer == "float32" else vtkTextureObject.Fixed8
        self._pass.SetColorFormat(fmt)
        self._steps = vtkRenderStepsPass()
        self._pass.SetDelegatePass(self._steps)
        self.renderer.SetPass(self._pass)
        self._buffer = None
        self.set_size(width, height)

    def set_size(self, width, height):
        """Resize the window (a no-op when the size is unchanged)."""
        width, height = int(width), int(height)
        if width < 1 or height < 1:
            raise CavisError(f"buffer size must be >= 1 pixel, got {width}x{height}")
        check_buffer_size(width, height)
        if self._buffer is None or self._buffer.shape[:2] != (height, width):
            self.window.SetSize(width, height)
            self._buffer = np.empty((height, width, 4), np.float32)

    def set_clear_color(self, rgba):
        """Set the color the buffer is cleared to at the start of a render."""
        self.renderer.SetBackground(*rgba[:3])
        self.renderer.SetBackgroundAlpha(rgba[3])

    def render(self, *, keep=False):
        """Render once.

        Parameters
        ----------
        keep : bool
            Keep the color buffer of the previous render instead of clearing
            it (to draw a sequence of batches into one buffer).
        """
        self.renderer.SetPreserveColorBuffer(bool(keep))
        with interrupt.deferred():  # a stop signal must not land in one of the draw's Python observers
            self.window.Render()

    def read(self):
        """Download the color buffer.

        Returns
        -------
        numpy.ndarray
            (height, width, 4) float32, row 0 at the top. The array is reused
            by the next call: copy it to keep it.
        """
        flat = _download(self.window, self._pass.GetColorTexture(), self._buffer)
        if self.framebuffer == "uint8":
            np.divide(flat, 255.0, out=flat)  # an 8-bit texture downloads as 0 .. 255
        # GL rows run bottom-up; flip the view (no copy)
        return self._buffer[::-1]

    def close(self):
        """Release the GL resources and the window (idempotent)."""
        if self.window is None:
            return
        self.renderer.SetPass(None)
        self._pass.ReleaseGraphicsResources(self.window)
        self.renderer.RemoveAllViewProps()
        self.window.Finalize()
        self.window = None
        self.renderer = None
