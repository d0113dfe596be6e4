"""GLSL snippets of the billboard actor, spliced into VTK's polydata shaders.

Each billboard is one triangle of three vertices around the unit disc
(:func:`cavis.render._vtk.actor.corners`), each vertex carrying

``cavisUV`` (vec2)
    the vertex in the billboard's own frame, in units of D (a corner of the
    triangle, which encloses the unit disc).
    Interpolated perspective-correctly, at a pixel center it is the point where
    that pixel's ray meets the billboard plane, so ``s = D * |uv|``.
``cavisQI`` (vec4, flat)
    (q, I_r, I_g, I_b): the center density and the light scattered toward
    the eye (unused by the sun pass).
``cavisIdx`` (vec2, flat)
    (key, texture layer). The key is the billboard's slab (the ``"slabs"``
    sun pass draws one per render: a ``cavisDrawKey`` >= 0 culls the other
    billboards in the vertex shader) or its rank in sun order (the ``"paper"``
    sun pass compares it with the rank of the metaball reading each pixel).
    The layer is the row of tiles in the texture atlas of its quantized q.

Billboard value (one of)
    ``R`` from the closed-form chord integral (as
    :func:`cavis.metaball.chord_integral`: ``D w^(5/2) (16/27 + 128 w/315)``
    with ``w = 1 - |uv|^2``; float32 rounding of w, ~1e-7, is far below
    anything R shows, as R falls like w^(5/2) at the rim) and
    ``A = exp(-kappa R)``, one square root and one exp2 a fragment; or R
    and A looked up in the atlas
    ``cavisAtlas``, bilinear on texel centers with clamp-to-edge, done by
    hand with ``texelFetch`` (GL_LINEAR's arithmetic at full float precision
    instead of the hardware's 8-bit weights), R and A filtered separately as
    in :mod:`cavis.render.texture`.
Soft particles (``soft=True``, the clouds inside a scene)
    Lorach's soft particles (NVIDIA, "Soft Particles", 2007), fitted to
    the metaball: the billboard stands for the density along the chord of
    its sphere through the pixel, half length ``h = D sqrt(1 - |uv|^2)``
    centered on the billboard plane. Where the scene's depth
    (``cavisSceneDepth``, the depth drawn so far, copied into a texture
    that is no attachment of the framebuffer drawn into) cuts that chord,
    only the fraction ``f = smoothstep(-h, h, z_scene - z_fragment)`` in
    front of it is kept, both distances linear eye-space depth: R becomes
    ``f R`` and A becomes ``A^f = exp(-kappa f R)`` (the optical depth in
    front of the mesh). ``smoothstep`` is that fraction exactly for a
    density falling as ``1 - x^2`` along the chord; the ``f = 1``
    fragments (not cut, or the sky at depth 1) are written unchanged, and
    ``f = 0`` ones (wholly behind the mesh) are discarded, which is the
    depth test. Replaces the hard depth test, whose cut through each
    billboard plane drew contour rings and streaks where a mesh meets the
    clouds.
Output (one of)
    ``"view"``: ``(R * I, A)``; ``"sun"``: ``(A, A, A, A)``; ``"sun-ranked"``:
    per channel c, A where the billboard's rank is <= (or <, with
    ``cavisStrict = 1``) the rank stored in channel c of ``cavisReaders`` at
    this pixel, else 1 -- four readers of one pixel served by one render.

VTK's fragment template discards fragments whose alpha is <= 0, so A is
kept at or above ``cavisMinA = 1e-30`` (A underflows to 0 in float32 once
``kappa R > 103``); the difference, ``1e-30`` times the buffer, is far below
any tolerance.
"""

from __future__ import annotations

#: Replacement of ``//VTK::Normal::Dec`` in the vertex shader.
VERTEX_DEC = """//VTK::Normal::Dec
in vec2 cavisUV;
in vec4 cavisQI;
in vec2 cavisIdx;
out vec2 cavisUVVS;
flat out vec4 cavisQIVS;
flat out vec2 cavisIdxVS;
uniform float cavisDrawKey;
"""

#: Replacement of ``//VTK::CustomEnd::Impl`` in the vertex shader (after gl_Position is set).
VERTEX_IMPL = """//VTK::CustomEnd::Impl
cavisUVVS = cavisUV;
cavisQIVS = cavisQI;
cavisIdxVS = cavisIdx;
if (cavisDrawKey >= 0.0 && cavisIdx.x != cavisDrawKey)
  {
  gl_Position = vec4(2.0, 2.0, 2.0, 1.0);  // outside the clip volume: culled
  }
"""

#: Declarations of the fragment shader (replaces ``//VTK::Normal::Dec``).
FRAGMENT_DEC = """//VTK::Normal::Dec
in vec2 cavisUVVS;
flat in vec4 cavisQIVS;
flat in vec2 cavisIdxVS;
uniform float cavisKappaLog2;  // -kappa / ln 2: A = exp(-kappa R) = exp2(cavisKappaLog2 R)
uniform float cavisRadius;
uniform float cavisStrict;
uniform int cavisReaderRow;
// VTK's template discards fragments with alpha <= 0: keep A above this floor
const float cavisMinA = 1.0e-30;
"""

_ANALYTIC_R = """
  float w = max(1.0 - dot(cavisUVVS, cavisUVVS), 0.0);
  float R = (cavisQIVS.x * cavisRadius) * (w * w * sqrt(w)) * (16.0 / 27.0 + (128.0 / 315.0) * w);
"""
_ANALYTIC_A = """  float A = exp2(cavisKappaLog2 * R);
"""
_ANALYTIC = _ANALYTIC_R + _ANALYTIC_A

#: Declarations of the soft particles (appended to :data:`FRAGMENT_DEC` when ``soft``).
SOFT_DEC = """
uniform sampler2D cavisSceneDepth;
uniform vec2 cavisClip;  // the camera's clipping range (near, far)
uniform int cavisParallel;
float cavisEyeDepth(float d)  // window depth -> distance in front of the eye along the view axis
{
  float n = cavisClip.x, f = cavisClip.y;
  if (cavisParallel == 1)
    {
    return n + d * (f - n);
    }
  return 2.0 * n * f / (f + n - (2.0 * d - 1.0) * (f - n));
}
"""

#: the fraction of the chord kept, ``keep``; R scaled by it (A follows: the closed form computes it from R)
_SOFT_KEEP = """
  float sceneDepth = texelFetch(cavisSceneDepth, ivec2(gl_FragCoord.xy), 0).r;
  float h = max(cavisRadius * sqrt(max(1.0 - dot(cavisUVVS, cavisUVVS), 0.0)), 1.0e-6 * cavisRadius);
  float keep = sceneDepth < 1.0  // the sky (nothing drawn) cuts nothing
    ? smoothstep(-h, h, cavisEyeDepth(sceneDepth) - cavisEyeDepth(gl_FragCoord.z)) : 1.0;
  if (keep <= 0.0)
    {
    discard;  // wholly behind the scene
    }
  R *= keep;
"""
#: the atlas gives A: raised to keep
_SOFT_TEXTURED_A = """  A = keep < 1.0 ? pow(max(A, cavisMinA), keep) : A;
"""

_TEXTURED = """
  int n = textureSize(cavisAtlas, 0).x;
  vec2 x = (cavisUVVS * 0.5 + 0.5) * float(n) - 0.5;
  vec2 x0 = floor(x);
  vec2 f = x - x0;
  ivec2 i0 = clamp(ivec2(x0), ivec2(0), ivec2(n - 1));
  ivec2 i1 = clamp(ivec2(x0) + 1, ivec2(0), ivec2(n - 1));
  int row = int(cavisIdxVS.y + 0.5) * n;
  vec2 t00 = texelFetch(cavisAtlas, ivec2(i0.x, row + i0.y), 0).rg;
  vec2 t10 = texelFetch(cavisAtlas, ivec2(i1.x, row + i0.y), 0).rg;
  vec2 t01 = texelFetch(cavisAtlas, ivec2(i0.x, row + i1.y), 0).rg;
  vec2 t11 = texelFetch(cavisAtlas, ivec2(i1.x, row + i1.y), 0).rg;
  vec2 t = (t00 * (1.0 - f.x) + t10 * f.x) * (1.0 - f.y) + (t01 * (1.0 - f.x) + t11 * f.x) * f.y;
  bool inside = max(abs(cavisUVVS.x), abs(cavisUVVS.y)) <= 1.0;  // the square of the textures
  float R = inside ? t.x : 0.0;
  float A = inside ? t.y : 1.0;
"""

_OUTPUTS = {
    "view": """
  gl_FragData[0] = vec4(R * cavisQIVS.yzw, max(A, cavisMinA));
""",
    "sun": """
  gl_FragData[0] = vec4(max(A, cavisMinA));
""",
    "sun-ranked": """
  vec4 ranks = texelFetch(cavisReaders, ivec2(gl_FragCoord.xy) + ivec2(0, cavisReaderRow), 0);
  vec4 keep = vec4(lessThanEqual(vec4(cavisIdxVS.x + cavisStrict), ranks));
  gl_FragData[0] = mix(vec4(1.0), vec4(max(A, cavisMinA)), keep);
""",
}

#: the kinds of output the billboards' fragment shader can write (the keys of its output code)
OUTPUTS = tuple(_OUTPUTS)


def fragment_body(textured, output, soft=False):
    """The replacement of ``//VTK::Light::Impl``: billboard value, soft-particle fade, then output.

    Parameters
    ----------
    textured : bool
        Atlas lookup (True) or closed form (False).
    output : str
        One of :data:`~cavis.render._vtk.shaders.OUTPUTS`.
    soft : bool
        Fade by the scene's depth (``"view"`` only; declarations in :data:`SOFT_DEC`).
    """
    if not soft:
        return (_TEXTURED if textured else _ANALYTIC) + _OUTPUTS[output]
    # the closed form's A = exp2(kappa' keep R) costs nothing more; keep = 1 leaves R (and A) to the bit
    value = _TEXTURED + _SOFT_KEEP + _SOFT_TEXTURED_A if textured else _ANALYTIC_R + _SOFT_KEEP + _ANALYTIC_A
    return value + _OUTPUTS[output]
