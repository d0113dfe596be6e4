"""The OpenGL enum values cavis passes to ``vtkOpenGLState`` (drawing state, limits), in one place.

Plain numbers, as ``vtkOpenGLState``'s ``vtkgl*`` methods take them (VTK's
Python wrapping exposes no GL header); the values are those of the OpenGL
specification (``GL/glcorearb.h``).
"""

GL_ZERO = 0
GL_ONE = 1
GL_SRC_COLOR = 0x0300
GL_SRC_ALPHA = 0x0302
GL_DEPTH_BUFFER_BIT = 0x0100
GL_COLOR_BUFFER_BIT = 0x4000
GL_BLEND = 0x0BE2
GL_DEPTH_TEST = 0x0B71
GL_VIEWPORT = 0x0BA2
GL_SCISSOR_BOX = 0x0C10
GL_NEAREST = 0x2600
GL_FLOAT = 0x1406
GL_RGBA32F = 0x8814
GL_SAMPLES = 0x80A9
GL_DRAW_FRAMEBUFFER = 0x8CA9
GL_MAX_RENDERBUFFER_SIZE = 0x84E8
GL_MAX_TEXTURE_SIZE = 0x0D33
GL_MAX_VIEWPORT_DIMS = 0x0D3A
