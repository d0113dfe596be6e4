"""Check for a usable OpenGL library before VTK makes a window.

VTK's PyPI wheel carries GLX, EGL and OSMesa back ends and picks one at run
time; with no GL library it segfaults when the first window is made.
:func:`require_gl` looks for the libraries first, chooses the offscreen back
end explicitly (which also silences VTK's "bad X server connection" warning)
and raises :class:`~cavis.errors.GLUnavailableError` with the install command
when none is usable; :func:`check_buffer_size` refuses a buffer beyond :func:`gl_limits`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os

from . import glenums
from .errors import CavisError, GLUnavailableError

INSTALL_HINT = "apt-get install --no-install-recommends libosmesa6"
_ENV = "VTK_DEFAULT_OPENGL_WINDOW"


def _loadable(name):
    """Return True when the shared library ``name`` (e.g. ``"EGL"``) loads."""
    found = ctypes.util.find_library(name)
    if not found:
        return False
    try:
        ctypes.CDLL(found)
    except OSError:
        return False
    return True


def available_backends():
    """List the VTK window classes whose GL library can be loaded here.

    Returns
    -------
    list of str
        A subset of ``vtkXOpenGLRenderWindow`` (only with a ``DISPLAY``),
        ``vtkEGLRenderWindow`` and ``vtkOSOpenGLRenderWindow``, in order of
        preference.
    """
    found = []
    if os.environ.get("DISPLAY") and _loadable("GL") and _loadable("GLX"):
        found.append("vtkXOpenGLRenderWindow")
    if _loadable("EGL") and (_loadable("OpenGL") or _loadable("GL")):
        found.append("vtkEGLRenderWindow")
    if _loadable("OSMesa"):
        found.append("vtkOSOpenGLRenderWindow")
    return found


def require_gl():
    """Make sure a VTK window can be created; choose the offscreen back end.

    Call this before anything creates a ``vtkRenderWindow`` or a PyVista
    ``Plotter``. It is cheap after the first call.

    Returns
    -------
    str
        The VTK window class that will be used.

    Raises
    ------
    GLUnavailableError
        No OpenGL library can be loaded; the message says what to install.
    """
    chosen = os.environ.get(_ENV)
    if chosen == "":
        # an empty value counts as set inside VTK and fails: unset it
        del os.environ[_ENV]
        chosen = None
    backends = available_backends()
    if chosen:
        return chosen
    if not backends:
        raise GLUnavailableError(f"no usable OpenGL library found; install one with: {INSTALL_HINT}")
    if backends[0] != "vtkXOpenGLRenderWindow":
        os.environ[_ENV] = backends[0]
    os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
    return backends[0]


#: the OpenGL limits read by :func:`gl_limits`: name -> GL enum
_GL_LIMITS = {
    "GL_MAX_RENDERBUFFER_SIZE": glenums.GL_MAX_RENDERBUFFER_SIZE,
    "GL_MAX_TEXTURE_SIZE": glenums.GL_MAX_TEXTURE_SIZE,
    "GL_MAX_VIEWPORT_DIMS": glenums.GL_MAX_VIEWPORT_DIMS,
}


@functools.lru_cache(maxsize=1)
def gl_limits():
    """The buffer limits of this machine's OpenGL, read once from a 1 x 1 offscreen context.

    Returns
    -------
    dict
        GL limit name -> int (for ``GL_MAX_VIEWPORT_DIMS`` the smaller of the two).
    """
    import numpy as np

    require_gl()
    from vtkmodules.vtkRenderingCore import vtkRenderWindow
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (the OpenGL window classes)

    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(1, 1)
    window.Initialize()
    try:
        state, out = window.GetState(), {}
        for name, enum in _GL_LIMITS.items():
            values = np.zeros(4, np.int32)
            state.vtkglGetIntegerv(enum, values)
            out[name] = int(values[:2].min() if name == "GL_MAX_VIEWPORT_DIMS" else values[0])
        return out
    finally:
        window.Finalize()


def check_buffer_size(width, height, what="buffer"):
    """Refuse, in one line, a buffer larger than this OpenGL can render into.

    Beyond these limits the framebuffer is incomplete and renders nothing (a
    black image, no error), so the size is checked before any work.

    Raises
    ------
    CavisError
        ``width`` or ``height`` exceeds a limit of :func:`gl_limits`.
    """
    limits = gl_limits()
    name = min(limits, key=limits.get)
    if max(int(width), int(height)) > limits[name]:
        raise CavisError(f"{what} of {int(width)}x{int(height)} pixels: this OpenGL renders at most "
                         f"{limits[name]} pixels a side ({name})")
