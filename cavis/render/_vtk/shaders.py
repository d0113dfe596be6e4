"""The GLSL of cavis's VTK actors, spliced into VTK's polydata shaders: the billboards, the march, the clouds' composite.

The billboards' snippets are described here; the screen quad's vertex
shader, the march's fragment shader and the composite of the clouds into a
scene (with the sRGB and filmic curves of :mod:`cavis.render.image`) follow
at the end, each documented where its module uses it.

Each billboard is one triangle of three vertices around the unit disc
(:func:`cavis.render._vtk.actor.corners`), each vertex carrying

``cavisUV`` (vec2)
    the vertex in the billboard's own frame, in units of D. Interpolated
    perspective-correctly, at a pixel center it is the point where that
    pixel's ray meets the billboard plane, so ``s = D * |uv|``.
``cavisQI`` (vec4, flat)
    (q, I_r, I_g, I_b): the center density and the light scattered toward
    the eye (unused by the sun pass).
``cavisIdx`` (vec2, flat)
    (key, texture layer). The key is the billboard's slab (a
    ``cavisDrawKey`` >= 0 culls the other slabs in the vertex shader) or its
    rank in sun order; the layer is the atlas' row of tiles of its quantized q.

Billboard value (one of)
    R and A in closed form, one square root and one exp2 a fragment (float32 rounding of w,
    ~1e-7, is far below anything R shows), or from the atlas ``cavisAtlas`` read by hand
    with ``texelFetch`` (docs/method.md, 'The billboards').
Soft particles (``soft=True``, the clouds inside a scene)
    Lorach's soft particles (NVIDIA, "Soft Particles", 2007), fitted to the metaball: the
    billboard stands for the density along its sphere's chord through the pixel, half length
    ``h = D sqrt(1 - |uv|^2)`` about the billboard plane. Where the scene's depth
    (``cavisSceneDepth``, copied into a texture that is no attachment of the framebuffer
    drawn into) cuts that chord, only the fraction ``f = smoothstep(-h, h, z_scene -
    z_fragment)`` in front of it is kept (linear eye-space depths): R becomes ``f R`` and A
    ``A^f``. ``smoothstep`` is that fraction exactly for a density falling as ``1 - x^2``
    along the chord; ``f = 1`` fragments are written unchanged, ``f = 0`` ones discarded.
    A hard depth test instead drew contour rings where a mesh cuts the billboard planes.
Output (one of)
    ``"view"``: ``(R * I, A)``; ``"sun"``: ``(A, A, A, A)``; ``"sun-ranked"``:
    per channel c, A where the billboard's rank is <= (or <, with
    ``cavisStrict = 1``) the rank stored in channel c of ``cavisReaders`` at
    this pixel, else 1 (:mod:`cavis.render._vtk.sunpass`).

VTK's fragment template discards fragments whose alpha is <= 0, so A is
kept at or above ``cavisMinA = 1e-30`` (A underflows to 0 in float32 once
``kappa R > 103``); the difference, ``1e-30`` times the buffer, is far below
any tolerance.
"""

from __future__ import annotations

from ..image import ACES_FIT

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



QUAD_VERTEX_DEC = """//VTK::Normal::Dec
in vec2 cavisNDC;
"""

#: after VTK's transforms: the vertex's own clip position (the quad fills the viewport)
QUAD_VERTEX_IMPL = """//VTK::CustomEnd::Impl
gl_Position = vec4(cavisNDC, 0.0, 1.0);
"""

#: the transfer functions of IEC 61966-2-1 (as ``colour.cctf_encoding(..., function="sRGB")``)
SRGB = """
vec3 cavisDecode(vec3 c)
{
  return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), c));
}
vec3 cavisEncode(vec3 l)
{
  return mix(l * 12.92, 1.055 * pow(l, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), l));
}
"""

#: the filmic tone curve of :func:`cavis.render.image.tone_map_curve` and its inverse on [0, 1)
FILMIC = """
vec3 cavisTone(vec3 x)
{{
  x = max(x, 0.0);
  return x * ({a} * x + {b}) / (x * ({c} * x + {d}) + {e}) * ({c} / {a});
}}
vec3 cavisUntone(vec3 y)
{{
  vec3 u = min(max(y, 0.0), 0.9999) * ({a} / {c});
  vec3 qa = {a} - {c} * u;
  vec3 qb = {b} - {d} * u;
  return (sqrt(qb * qb + 4.0 * qa * {e} * u) - qb) / (2.0 * qa);
}}
""".format(**dict(zip("abcde", (f"{v:.6f}" for v in ACES_FIT))))

COMPOSITE_DEC = """//VTK::Normal::Dec
uniform sampler2D cavisClouds;
uniform sampler2D cavisScene;
uniform sampler2D cavisDepth;
uniform sampler2D cavisSky;
uniform sampler2D cavisMarch;  // the march inside the cross-fade band (cavisWeight > 0)
uniform float cavisWeight;     // the march's share: 0 draws cavisClouds alone
uniform float cavisExposure;
uniform int cavisUseSky;
uniform int cavisFilmic;
uniform ivec2 cavisOrigin;
""" + SRGB + FILMIC

COMPOSITE_IMPL = """//VTK::Light::Impl
  ivec2 px = ivec2(gl_FragCoord.xy) - cavisOrigin;  // the viewport's pixel
  vec4 cloud = texelFetch(cavisClouds, px, 0);
  bool open = cavisUseSky == 1 && texelFetch(cavisDepth, px, 0).r >= 1.0;
  bool noCloud = cloud == vec4(0.0, 0.0, 0.0, 1.0);
  if (cavisWeight > 0.0)
    {
    // the cross-fade of render.renderer = "auto": (radiance, transmittance) mixed, which the
    // composite below is linear in, so it is the mix of the two methods' frames
    vec4 marched = texelFetch(cavisMarch, px, 0);
    noCloud = noCloud && marched == vec4(0.0, 0.0, 0.0, 1.0);  // tested on both: the mix of 1s may round
    cloud = mix(cloud, marched, cavisWeight);
    }
  if (!open && noCloud)
    {
    discard;  // no cloud here: the scene stays exactly as drawn
    }
  vec4 below = texelFetch(cavisScene, px, 0);
  vec3 behind = open ? cavisExposure * texelFetch(cavisSky, px, 0).rgb
                     : cavisDecode(below.rgb);
  vec3 lin;
  if (cavisFilmic == 1)
    {
    // the sky is radiance, tone-mapped with the clouds as cavis render does; a prop's pixel is
    // already a picture: taken back through the curve, so that where no cloud is it stays as drawn
    lin = cavisTone((open ? behind : cavisUntone(behind)) * cloud.a + cavisExposure * cloud.rgb);
    }
  else
    {
    lin = clamp(behind * cloud.a + cavisExposure * cloud.rgb, 0.0, 1.0);
    }
  float alpha = open ? 1.0 : 1.0 - (1.0 - below.a) * cloud.a;
  gl_FragData[0] = vec4(cavisEncode(lin), max(alpha, 1.0e-30));
"""

MARCH_DEC = """//VTK::Normal::Dec
uniform sampler3D cavisVolume;
uniform sampler3D cavisBricks;
uniform sampler3D cavisDiffuse;  // W_d (multiple scattering)
uniform sampler3D cavisDirection;  // F_J, its direction, on a grid of its own:
uniform vec3 cavisDirectionOrigin;
uniform float cavisDirectionSpacing;
uniform vec3 cavisDirectionDims;
uniform int cavisMultiple;       // 1: sample cavisDiffuse
uniform vec3 cavisEye;
uniform vec3 cavisForward;
uniform vec3 cavisRight;
uniform vec3 cavisUp;
uniform vec2 cavisHalf;
uniform int cavisPerspective;
uniform float cavisNear;
uniform vec2 cavisSize;
uniform vec3 cavisOrigin;
uniform float cavisSpacing;
uniform vec3 cavisDims;
uniform float cavisStep;
uniform float cavisKappa;
uniform float cavisTauStop;
uniform int cavisMaxSamples;
#ifdef RADIANCE
uniform vec4 cavisInverse[4];  // rows of the inverse of the scene camera's composite projection
uniform sampler2D cavisPhase;  // 4 pi p(theta) at u = sin(theta / 2), u = i / (n - 1)
uniform sampler2D cavisDepth;  // the scene's depth buffer
uniform vec3 cavisLight;       // direction of travel of the sunlight
uniform vec3 cavisSunRGB;      // omega * E_sun / (4 pi)
uniform vec3 cavisSkyRGB;      // omega * E_sky / (4 pi) (multiple scattering, optics.sky_light)
uniform vec2 cavisClip;        // the scene camera's near and far planes
#endif

float cavisOneMinusExp(float x)
{
  return x < 0.1 ? x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0))) : 1.0 - exp(-x);
}

// the ray parameter where the ray o + t d leaves the box [lo, hi] (t >= the entry)
float cavisExit(vec3 o, vec3 d, vec3 lo, vec3 hi)
{
  float t = 3.0e38;
  for (int k = 0; k < 3; ++k)
    {
    if (d[k] > 0.0) t = min(t, (hi[k] - o[k]) / d[k]);
    else if (d[k] < 0.0) t = min(t, (lo[k] - o[k]) / d[k]);
    }
  return t;
}
"""

MARCH_IMPL = """//VTK::Light::Impl
  vec2 ndc = gl_FragCoord.xy / cavisSize * 2.0 - 1.0;  // pixel centers, y up
#ifdef RADIANCE
  // the scene camera's own ray through this pixel (a tile of an enlarged screenshot, an off-center view)
  vec4 pn = vec4(ndc, -1.0, 1.0), pf = vec4(ndc, 1.0, 1.0);
  vec4 wn = vec4(dot(cavisInverse[0], pn), dot(cavisInverse[1], pn), dot(cavisInverse[2], pn), dot(cavisInverse[3], pn));
  vec4 wf = vec4(dot(cavisInverse[0], pf), dot(cavisInverse[1], pf), dot(cavisInverse[2], pf), dot(cavisInverse[3], pf));
  vec3 o = wn.xyz / wn.w;
  vec3 d = normalize(wf.xyz / wf.w - o);
  float t0 = 0.0;  // from the near plane
#else
  vec3 offset = (ndc.x * cavisHalf.x) * cavisRight + (ndc.y * cavisHalf.y) * cavisUp;
  vec3 o = cavisPerspective == 1 ? cavisEye : cavisEye + offset;
  vec3 d = cavisPerspective == 1 ? normalize(cavisForward + offset) : cavisForward;
  float t0 = cavisNear / dot(d, cavisForward);
#endif
  vec3 lo = cavisOrigin;
  vec3 hi = cavisOrigin + cavisSpacing * (cavisDims - 1.0);
  float t1 = 3.0e38;
  for (int k = 0; k < 3; ++k)
    {
    if (d[k] != 0.0)
      {
      float a = (lo[k] - o[k]) / d[k];
      float b = (hi[k] - o[k]) / d[k];
      t0 = max(t0, min(a, b));
      t1 = min(t1, max(a, b));
      }
    else if (o[k] < lo[k] || o[k] > hi[k])
      {
      t1 = -3.0e38;
      }
    }
#ifdef RADIANCE
  // stop at the opaque geometry drawn so far: its depth, as a distance along the ray
  float zn = 2.0 * texelFetch(cavisDepth, ivec2(gl_FragCoord.xy), 0).r - 1.0;
  float n0 = cavisClip.x, f0 = cavisClip.y;
  float ze = cavisPerspective == 1 ? 2.0 * n0 * f0 / (f0 + n0 - zn * (f0 - n0)) : n0 + 0.5 * (zn + 1.0) * (f0 - n0);
  // the distance along the ray from its near-plane start (o) to the depth ze beyond the eye
  if (zn < 1.0) t1 = min(t1, (ze - n0) / dot(d, cavisForward));
#endif
  // the samples whose midpoints lie in [t0, t1]
  int n = t1 > t0 ? min(int(ceil((t1 - t0) / cavisStep - 0.5)), cavisMaxSamples) : 0;
  ivec3 bricks = textureSize(cavisBricks, 0);
  float brick = cavisSpacing * float(BRICK);
  float S = 0.0;
  float Sm = 0.0;  // the multiple part: W in place of the sun's transmittance
  float Ss = 0.0;  // the sky's light: F in its place
  float Sd = 0.0;  // the isotropic diffused light: W_d in its place
  bool diffuse = cavisMultiple == 1;
  float tau = 0.0;
  for (int k = 0; k < n; ++k)
    {
    if (tau >= cavisTauStop) break;
    float t = t0 + (float(k) + 0.5) * cavisStep;
    vec3 u = (o + t * d - cavisOrigin) / cavisSpacing;
    ivec3 b = clamp(ivec3(floor(u / float(BRICK))), ivec3(0), bricks - 1);
    if (texelFetch(cavisBricks, b, 0).r == 0.0)
      {
      vec3 blo = cavisOrigin + brick * vec3(b);
      float leave = cavisExit(o, d, blo, blo + brick);
      // the last sample inside the brick, a little early rather than late
      k = max(k, int(floor((leave - t0) / cavisStep - 0.5 - 1.0e-3)));
      continue;
      }
    vec4 v = texture(cavisVolume, (u + 0.5) / cavisDims);
    float delta = cavisKappa * v.r * cavisStep;
    float scatters = exp(-tau) * cavisOneMinusExp(delta);
    S += scatters * exp(-cavisKappa * v.g);
    Sm += scatters * v.b;
    Ss += scatters * v.a;
    if (diffuse)  // W_d and its direction F_J: the diffused light toward the eye, -d
      {
      vec3 uf = (o + t * d - cavisDirectionOrigin) / cavisDirectionSpacing;
      vec3 fj = texture(cavisDirection, (uf + 0.5) / cavisDirectionDims).rgb;
      Sd += scatters * max(texture(cavisDiffuse, (u + 0.5) / cavisDims).r - dot(fj, d), 0.0);
      }
    tau += delta;
    }
#ifdef RADIANCE
  int np = textureSize(cavisPhase, 0).x;
  float u = sqrt(clamp(0.5 * (1.0 + dot(d, cavisLight)), 0.0, 1.0));  // sin(theta / 2), cos(theta) = -d . light
  float x = (u * float(np - 1) + 0.5) / float(np);
  float phase = texture(cavisPhase, vec2(x, 0.25)).r;          // row 0: the phase function
  float phaseMultiple = texture(cavisPhase, vec2(x, 0.75)).r;  // row 1: the multiple part's
  gl_FragData[0] = vec4(cavisSunRGB * (phase * S + phaseMultiple * Sm + Sd) + cavisSkyRGB * Ss,
                        tau >= cavisTauStop ? OPAQUE : max(exp(-tau), OPAQUE));
#else
  float transmittance = tau >= cavisTauStop ? OPAQUE : exp(-tau);
  gl_FragData[0] = vec4(S, Sm, Ss, transmittance);  // the sums: five values, two targets
  gl_FragData[1] = vec4(Sd, 0.0, 0.0, transmittance);
#endif
"""
