"""The billboard passes' GL blend modes, kept as named data.

Each mode is the four factors of ``glBlendFuncSeparate(src_rgb, dst_rgb,
src_alpha, dst_alpha)``, applied to a fragment that writes
``(color, A)`` where A is the billboard's transmittance ``exp(-kappa R)``:

``"view"`` -- the eye pass, ``buffer.rgb = buffer.rgb * A + R * I`` and
``buffer.a = buffer.a * A``, over a buffer cleared to ``(0, 0, 0, 1)``
(docs/method.md, 'The view pass').

``"sun"`` -- the sunlight pass, ``buffer = buffer * A`` channel by channel
(the fragment writes A, or 1 in the channels of readers the billboard must
not reach), over a buffer cleared to ``(1, 1, 1, 1)``: the transmittance of
everything drawn so far.

Order-independent transparency must be off, or VTK replaces these.
"""

from __future__ import annotations

from ...glenums import GL_BLEND, GL_ONE, GL_SRC_ALPHA, GL_SRC_COLOR, GL_ZERO

#: mode name -> (src_rgb, dst_rgb, src_alpha, dst_alpha)
BLEND_MODES = {
    "view": (GL_ONE, GL_SRC_ALPHA, GL_ZERO, GL_SRC_ALPHA),
    "sun": (GL_ZERO, GL_SRC_COLOR, GL_ZERO, GL_SRC_ALPHA),
}

#: mode name -> RGBA the buffer is cleared to before the first billboard
CLEAR_COLORS = {
    "view": (0.0, 0.0, 0.0, 1.0),
    "sun": (1.0, 1.0, 1.0, 1.0),
}


def apply_blend(state, mode):
    """Set the blend function of ``mode`` (a key of :data:`BLEND_MODES`) on a ``vtkOpenGLState``."""
    state.vtkglEnable(GL_BLEND)
    state.vtkglBlendFuncSeparate(*BLEND_MODES[mode])
