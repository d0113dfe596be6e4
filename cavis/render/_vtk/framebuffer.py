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
the whole buffer (rows flipped so that row 0 is the top of the image).
"""

from __future__ import annotations

import numpy as np

from ... import interrupt
from ...errors import CavisError
from ...gl import check_buffer_size, require_gl
from ...scene import FRAMEBUFFERS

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
        from vtkmodules.util.vtkConstants import VTK_FLOAT

        self.window.MakeCurrent()
        pbo = self._pass.GetColorTexture().Download()
        h, w = self._buffer.shape[:2]
        flat = self._buffer.reshape(-1)
        pbo.Download2D(VTK_FLOAT, flat, [w, h], 4, [0, 0])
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
