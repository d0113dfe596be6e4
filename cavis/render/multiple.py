"""The fast approximation of multiple scattering (``optics.scattering = "multiple"``).

A second source beside single scattering, in every fast renderer: the diffusion where a cloud is
thick (:func:`cavis.render.diffusion.sun_fluence`, on the grid of :func:`fluence_field`), the
octave sum ``O`` (:func:`meet_again` times :func:`octave_series`) where it is thin, and the sky's
light from above and below (docs/method.md, 'Multiple scattering' and 'Sky light in single
scattering', with every formula; the fit and its errors: docs/guide/renderers.md). The names used
here, per unit of scattering and of sun irradiance: the sun's multiple part
``W = (1 - w) O + w (1 - v) phi``, drawn with the phase p_m of :func:`multiple_phase`, and its
isotropic part ``W_d = w v phi``, with ``w = 1 - exp(-BLEND t)``, ``t = kappa (1 - g omega) s``
and s the :func:`optical_size`, and ``v = 1 - exp(-ISOTROPY t_sun)``, ``t_sun = kappa (1 - g omega) tau``
and tau the depth toward the sun; the direction of the diffused light,
``F_J = 3 g w J`` with J the diffusion's net flux (:func:`flux_weight`), so that a sample sends
``W_d + F_J . omega_e`` toward the eye in the direction omega_e (:func:`diffused_toward`); the sky's
light F (:func:`sky_weight`), of which a sample scatters ``omega E_sky F / (4 pi)`` (:func:`sky_light`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..metaball import chord_integral
from .background import hemisphere_radiance
from .diffusion import fick_flux, sun_fluence
from .grid import density_grid, depth_grid
from .setcache import per_set
from .optics import FOUR_PI, mean_cosine, scene_phase
from .sun import light_direction, sun_irradiance


@dataclasses.dataclass(frozen=True)
class Octaves:
    """The octave sum's parameters.

    Attributes
    ----------
    a : float
        Extinction toward the light kept per octave, in (0, 1).
    b : float
        Scattered light kept per octave, in (0, 1).
    n : int
        Octaves summed (after the single scattering), >= 1.
    """

    a: float
    b: float
    n: int


#: the fitted parameters of the sun's octaves (docs/method.md, 'Multiple scattering')
OCTAVES = Octaves(a=0.75, b=0.825, n=9)

#: those of the sky's
SKY_OCTAVES = Octaves(a=0.7, b=0.75, n=10)

#: width, in metaball radii D, of the Gaussian over which :func:`optical_size` averages the density
SIZE_RADIUS = 0.75

#: how fast the diffusion takes over with the optical size in transport mean free paths (w of the docstring)
BLEND = 24.0

#: how fast the diffused light turns isotropic with the depth toward the sun in transport mean free paths (v of the docstring)
ISOTROPY = 1.0

#: the power to which the multiple part's phase function raises g (n scatterings: g^n; the low orders weigh most)
PHASE_POWER = 3.0

#: the most each sky hemisphere's term of F may be: the maximum principle of transport (:func:`sky_weight`), not a fit
SKY_BOUND = 2.0


def _real(x):
    """``x`` as a float array: float32 stays float32 (the light volume's grids), anything else float64."""
    x = np.asarray(x)
    return x if x.dtype == np.float32 else x.astype(np.float64)


def octave_series(tau, octaves=None):
    """``sum_{i=1}^{N} b^i exp(-a^i tau)`` at optical depths ``tau`` >= 0, in their float type (float32 stays float32).

    ``octaves`` None: :data:`OCTAVES` as it stands when called (a fit sets the module's constants).
    """
    octaves = OCTAVES if octaves is None else octaves
    tau = _real(tau)
    out = np.zeros(tau.shape, tau.dtype)
    term = np.empty_like(out)
    for i in range(1, octaves.n + 1):
        np.multiply(tau, -(octaves.a**i), out=term)
        np.exp(term, out=term)
        term *= octaves.b**i
        out += term
    return out


def meet_again(size, kappa):
    """``1 - exp(-kappa s)``: the chance that light scattered once meets the cloud again (``size`` per unit kappa)."""
    return -np.expm1(np.maximum(_real(size), 0) * -float(kappa))


def _transport_size(size, optics):
    """``kappa (1 - g omega) s``: the optical size in transport mean free paths (g the mean cosine)."""
    transport = float(optics.kappa) * (1.0 - mean_cosine(optics) * float(optics.albedo))
    return np.maximum(_real(size), 0) * transport


def diffusion_share(size, optics):
    """w of the module docstring: the share of the multiple part the diffusion carries, in [0, 1)."""
    return -np.expm1(_transport_size(size, optics) * -BLEND)


def isotropic_share(sun_depth, optics):
    """v of the module docstring: the share of the diffused light that leaves isotropically, in [0, 1).

    It grows with the transport optical depth toward the sun, ``kappa (1 - g omega) tau``
    (``sun_depth`` tau per unit kappa): light that has come that many transport mean free
    paths from the sun has forgotten the sun's direction, however thin the cloud is about it.
    """
    return -np.expm1(_transport_size(sun_depth, optics) * -ISOTROPY)


def weight_factors(size, fluence, optics, sun_depth):
    """The factors of W and W_d that vary slowly, over a metaball.

    Parameters
    ----------
    size : array_like
        Local optical size per unit kappa.
    fluence : array_like
        phi, the diffusion's fluence per unit sun irradiance
        (:func:`cavis.render.diffusion.sun_fluence`).
    optics : cavis.scene.Optics
    sun_depth : array_like
        Optical depth toward the sun per unit kappa (v, :func:`isotropic_share`, grows with it).

    Returns
    -------
    octave, forward, isotropic : numpy.ndarray
        ``(1 - w) (1 - exp(-kappa s))``, ``w (1 - v) phi`` and ``w v phi``
        (the last is W_d), the broadcast shape; float32 where every input is.
    """
    w = diffusion_share(size, optics)
    v = isotropic_share(sun_depth, optics)
    diffused = w * np.maximum(_real(fluence), 0)
    return (1 - w) * meet_again(size, optics.kappa), diffused * (1 - v), diffused * v


def flux_weight(size, flux, optics):
    """``F_J = 3 g w J`` of the module docstring, (..., 3): the direction the diffused light leaves in.

    ``flux`` (..., 3) is the diffusion's net flux J per unit sun irradiance
    (:func:`cavis.render.diffusion.fick_flux`) and ``size`` the local optical size per unit kappa
    (w, the diffusion's share, comes from it); g is the phase function's mean
    cosine, the share of the flux's direction a scattering keeps.
    """
    share = 3.0 * mean_cosine(optics) * diffusion_share(size, optics)
    return np.asarray(share)[..., None] * _real(flux)


def diffused_toward(isotropic, flux, toward):
    """The diffused light a sample sends toward ``toward`` (unit, (..., 3)): ``max(W_d + F_J . omega_e, 0)``.

    ``isotropic`` is W_d and ``flux`` F_J (:func:`flux_weight`); per unit of
    ``omega E_sun / (4 pi)``. The P1 radiance is never negative; W_d is only
    the isotropic share of it, so the sum is held at 0.
    """
    return np.maximum(_real(isotropic) + np.sum(_real(flux) * np.asarray(toward), axis=-1), 0)


def multiple_weight(sun_depth, octave, forward, kappa, octaves=None):
    """W of the module docstring, ``(1 - w) O + w (1 - v) phi``, from its :func:`weight_factors` and the sun depth.

    The sun depth varies fast (across a voxel of a thick cloud), the factors
    slowly: the light volume interpolates them from a coarser grid.

    Parameters
    ----------
    sun_depth : array_like
        Optical depth to the sun per unit kappa.
    octave, forward : array_like
        The first two factors of :func:`weight_factors`.
    kappa : float
    octaves : Octaves, optional
        Default :data:`OCTAVES` as it stands when called.

    Returns
    -------
    numpy.ndarray
        The broadcast shape, float32 where ``sun_depth`` is float32 (the light volume's fields).
    """
    tau = np.maximum(_real(sun_depth), 0) * float(kappa)
    return octave * octave_series(tau, octaves) + forward


def sky_irradiance(background, sun=None):
    """The sky's radiance integrated over the upper and the lower hemisphere (RGB each, W m^-2 per unit radiance).

    :func:`cavis.render.background.hemisphere_radiance`, under the name this model's formulas use.
    """
    return hemisphere_radiance(background, sun)


def sky_light(optics, background, sun=None):
    """``omega E_sky / (4 pi)``: what a sample scatters toward the eye per unit of F (RGB)."""
    return optics.albedo * sum(sky_irradiance(background, sun)) / FOUR_PI


def sky_weight(depth_up, depth_down, meet, kappa, background, octaves=None, sun=None):
    """The sky's light reaching points per unit of its total irradiance E_sky, F (module docstring).

    ``depth_up``, ``depth_down``: optical depths per unit kappa toward the
    zenith and toward the ground; ``meet``, ``1 - exp(-kappa s)``
    (:func:`meet_again`). The colors of the two hemispheres are merged by their
    luminance, so that one color (their sum) carries both. Each hemisphere's
    light arrives once, ``exp(-kappa tau)``, and in ``octaves`` (default
    :data:`SKY_OCTAVES` as it stands when called), ``meet`` times
    :func:`octave_series`; ``meet=None`` keeps the first order alone
    (:func:`sky_first_order`). Each hemisphere's term is at most
    :data:`SKY_BOUND` (the maximum principle: docs/method.md, 'Multiple scattering').

    Returns
    -------
    numpy.ndarray
        The broadcast shape, float32 where the depths are float32; the light
        scattered is ``omega E_sky F / (4 pi)`` with E_sky the sum of
        :func:`sky_irradiance`.
    """
    up, down = sky_irradiance(background, sun)
    lum = np.array([0.2126, 0.7152, 0.0722])
    total = float(lum @ (up + down))
    if total <= 0:
        return np.zeros(np.broadcast(np.asarray(depth_up), np.asarray(0.0 if meet is None else meet)).shape,
                        _real(depth_up).dtype)
    octaves = SKY_OCTAVES if octaves is None else octaves
    out = 0.0
    for depth, share in ((depth_up, float(lum @ up) / total), (depth_down, float(lum @ down) / total)):
        tau = np.maximum(_real(depth), 0) * float(kappa)
        once = np.exp(-tau)
        out = out + share * (once if meet is None else np.minimum(once + meet * octave_series(tau, octaves), SKY_BOUND))
    return out


def sky_first_order(depth_up, depth_down, kappa, background, sun=None):
    """F of the sky's light scattered once (``optics.sky_light`` in single scattering): :func:`sky_weight` without octaves.

    s_up and s_down of its F (docs/method.md) are the hemispheres' shares of the sky's luminance.
    """
    return sky_weight(depth_up, depth_down, None, kappa, background, sun=sun)


def sky_lights(optics):
    """Whether the sky lights the clouds: ``optics.sky_light``, or multiple scattering, which implies it."""
    return optics.scattering == "multiple" or bool(optics.sky_light)


def multiple_optics(optics):
    """The optics of the multiple part: the scene's, the asymmetry g raised to :data:`PHASE_POWER` (sign kept)."""
    return dataclasses.replace(optics, g=float(np.sign(optics.g) * abs(optics.g) ** PHASE_POWER))


def multiple_phase(optics, cos_theta):
    """The multiple part's phase function p_m at ``cos_theta`` (that of :func:`multiple_optics`)."""
    return scene_phase(multiple_optics(optics), cos_theta)


def diffuse_fields(metaballs):
    """The fields of the diffuse light on a grid of 2 points per D: optical size and column depths.

    They vary over a metaball, not a voxel: the grid of
    ``cavis.render.grid.density_grid`` at 2 points per D (for a
    set on a lattice with D = 2 cells, its lattice points). They depend on
    the metaballs alone, so each set computes them once, whichever renderer
    (billboards or march) and camera draw it.

    Returns
    -------
    size, depth_up, depth_down : numpy.ndarray
        Per unit kappa, on the grid.
    origin : numpy.ndarray
    spacing : float
    """
    return _diffuse_grid(metaballs)[1:]


def _diffuse_grid(metaballs):
    """(density, size, depth_up, depth_down, origin, spacing) of :func:`diffuse_fields`, cached per set."""
    def compute():
        density, origin, spacing = density_grid(metaballs, 2)
        size = optical_size(density, spacing, float(metaballs.radius))
        return (density, size, *column_depths(density, spacing), origin, spacing)

    return per_set(metaballs, "diffuse fields", None, compute)


def column_depths(density, spacing):
    """The optical depths per unit kappa toward the zenith and toward the ground, by the trapezoid rule.

    The vertical columns are the grid's z axis, so each is a cumulative sum
    of the density (the grid's outer points have density 0).

    Returns
    -------
    up, down : numpy.ndarray
        float64, the shape of ``density``.
    """
    rho = np.asarray(density, dtype=np.float64)
    up = np.cumsum(rho[..., ::-1], axis=2)[..., ::-1]
    down = np.cumsum(rho, axis=2)
    return spacing * (up - 0.5 * rho), spacing * (down - 0.5 * rho)


def fluence_field(metaballs, scene):
    """The diffusion's fluence phi per unit sun irradiance, on a grid of about 1 point per D.

    The grid of :func:`diffuse_fields` averaged over blocks of 2 x 2 x 2
    points (:func:`coarsen`): the diffusion varies over a transport mean free
    path, several D, and the solve on the coarser grid costs a tenth. It is
    solved (:func:`cavis.render.diffusion.sun_fluence`) once per metaball
    set, sun direction and optics: a camera move reuses it.

    Returns
    -------
    fluence : numpy.ndarray
        (Qx, Qy, Qz) float64.
    origin : numpy.ndarray
    spacing : float
    """
    direction = light_direction(scene.sun)
    opt = scene.optics

    def solve():
        density, _, _, _, origin, spacing = _diffuse_grid(metaballs)
        depth = depth_grid(metaballs, direction, 2, density, origin, spacing)
        fluence = sun_fluence(coarsen(density), 2 * spacing, coarsen(depth), direction, opt, float(metaballs.radius))
        fluence.setflags(write=False)  # shared by every renderer that draws the set
        return fluence, np.asarray(origin, dtype=np.float64) + spacing / 2, 2 * float(spacing)

    # one sun and optics at a time per set: an animation changes the set, not them
    return per_set(metaballs, "fluence", (tuple(np.round(direction, 12)), opt), solve)


def flux_field(metaballs, scene):
    """F_J of the module docstring (:func:`flux_weight`) on the grid of :func:`fluence_field`.

    The net flux J is :func:`cavis.render.diffusion.fick_flux` of the fluence, and w the
    diffusion's share at the grid's optical size (the blocks' means, as for the density).
    It varies over a transport mean free path, as the fluence does: the marchers sample it on
    this grid, the billboards at their centers. Cached as the fluence is, once per set, sun
    direction and optics.

    Returns
    -------
    flux : numpy.ndarray
        (Qx, Qy, Qz, 3) float32, per unit sun irradiance.
    origin : numpy.ndarray
    spacing : float
    """
    direction = light_direction(scene.sun)

    def compute():
        fluence, origin, spacing = fluence_field(metaballs, scene)
        density, size = _diffuse_grid(metaballs)[:2]
        flux = fick_flux(fluence, coarsen(density), spacing, scene.optics, float(metaballs.radius))
        weighted = np.ascontiguousarray(flux_weight(coarsen(size), flux, scene.optics), np.float32)
        weighted.setflags(write=False)
        return weighted, origin, spacing

    return per_set(metaballs, "flux", (tuple(np.round(direction, 12)), scene.optics), compute)


def coarsen(field):
    """The means of ``field`` over blocks of 2 x 2 x 2 points (the last plane repeated where a side is odd).

    Block ``[i, j, k]`` covers points ``2 i .. 2 i + 1`` (and so on): its
    center lies half a spacing beyond point ``2 i``.
    """
    field = np.asarray(field, dtype=np.float64)
    field = np.pad(field, [(0, n % 2) for n in field.shape], mode="edge")
    a, b, c = (n // 2 for n in field.shape)
    return field.reshape(a, 2, b, 2, c, 2).mean(axis=(1, 3, 5))


def center_fields(metaballs, scene):
    """The diffuse light's fields at each metaball's center, interpolated trilinearly (for the billboards).

    Returns
    -------
    size, depth_up, depth_down, fluence : numpy.ndarray
        (N,) float64 each: :func:`diffuse_fields` per unit kappa and
        :func:`fluence_field` per unit sun irradiance.
    flux : numpy.ndarray
        (N, 3) float32, F_J of :func:`flux_field` per unit sun irradiance.
    """
    from scipy.ndimage import map_coordinates

    if len(metaballs) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros((0, 3))
    centers = np.asarray(metaballs.centers, dtype=np.float64)
    fluence, fluence_origin, fluence_spacing = fluence_field(metaballs, scene)
    u = ((centers - fluence_origin) / fluence_spacing).T
    fluence = map_coordinates(fluence, u, order=1, mode="nearest")
    flux = flux_field(metaballs, scene)[0]
    flux = np.stack([map_coordinates(flux[..., k], u, order=1, mode="nearest") for k in range(3)], axis=-1)
    return (*center_depths(metaballs), fluence, flux)


def center_depths(metaballs):
    """:func:`diffuse_fields` at each metaball's center, interpolated trilinearly: (size, depth_up, depth_down), (N,) float64 each.

    What the sky's light needs (no diffusion), per unit kappa.
    """
    from scipy.ndimage import map_coordinates

    if len(metaballs) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    centers = np.asarray(metaballs.centers, dtype=np.float64)
    *grids, origin, spacing = diffuse_fields(metaballs)
    return tuple(map_coordinates(np.asarray(g, dtype=np.float64), ((centers - origin) / spacing).T, order=1,
                                 mode="nearest") for g in grids)


def optical_size(density, spacing, radius):
    """The local optical size per unit kappa, ``s``, on a density grid.

    Parameters
    ----------
    density : numpy.ndarray
        (Px, Py, Pz) rho on a regular grid (outer points 0).
    spacing, radius : float
        The grid's spacing and the metaball radius D (world units).

    Returns
    -------
    numpy.ndarray
        float32, the density averaged over a Gaussian of standard deviation
        ``SIZE_RADIUS * D`` (zero beyond the grid), times that width.
    """
    from scipy.ndimage import gaussian_filter

    width = SIZE_RADIUS * float(radius)
    blurred = gaussian_filter(np.asarray(density, dtype=np.float32), sigma=width / float(spacing),
                              mode="constant", truncate=3.0)
    return (blurred * width).astype(np.float32)


def self_saturation(q, kappa, radius, nodes=8):
    """The share of a uniform source across a metaball that leaves it through its own extinction.

    A billboard draws ``R I`` on a pixel whose ray crosses the metaball with
    optical path ``R = q c(s)`` per unit kappa (:func:`cavis.metaball.chord_integral`),
    as the paper's light, which falls off across a thick metaball, needs.
    Multiple scattering is about as bright all across it, and a uniform source
    sends out ``(1 - exp(-kappa R)) / kappa`` instead. Over the billboard:

        ``int (1 - exp(-kappa q c(s))) s ds / int kappa q c(s) s ds``

    (Gauss-Legendre in s), 1 where the metaball is optically thin.

    Returns
    -------
    numpy.ndarray
        float64, the shape of ``q``, in (0, 1].
    """
    x, w = np.polynomial.legendre.leggauss(nodes)
    s = float(radius) * (x + 1.0) / 2.0
    area = w * s  # the weight of each ring; constants cancel
    path = kappa * np.asarray(q, dtype=np.float64)[..., None] * chord_integral(s, float(radius))
    thick = path.max(axis=-1, initial=0.0) > 1e-8
    out = np.ones(np.shape(q))
    out[thick] = (-np.expm1(-path[thick]) @ area) / (path[thick] @ area)
    return out


def billboard_multiple(metaballs, light, scene, toward):
    """The light beyond single scattering at each metaball: the sun's ``E_sun W`` and diffused light (N, 3), the sky's F (N,).

    The sun's transmittance to a metaball is ``E / E_sun`` (grey: kappa is
    the same in every channel), so the octaves follow from it and the
    metaball's :func:`center_fields` without another pass, as do the
    diffusion's share and F. The diffused light is ``E_sun`` times
    :func:`diffused_toward` the eye, ``toward`` (N, 3) the unit vectors from
    the centers to it. They are sources about uniform across the metaball and
    are drawn as such (:func:`self_saturation`).
    """
    e_sun = sun_irradiance(scene.sun)
    kappa = float(scene.optics.kappa)
    light = np.asarray(light, dtype=np.float64).reshape(-1, 3)
    if kappa <= 0 or len(light) == 0:
        return np.zeros_like(light), np.zeros_like(light), np.zeros(len(light))
    size, depth_up, depth_down, fluence, flux = center_fields(metaballs, scene)
    saturation = self_saturation(metaballs.q, kappa, float(metaballs.radius))
    sun, diffuse = np.zeros_like(light), np.zeros_like(light)
    if e_sun.max() > 0:
        k = int(np.argmax(e_sun))
        sun_depth = -np.log(np.clip(light[:, k] / e_sun[k], 1e-300, 1.0)) / kappa
        octave, forward, isotropic = weight_factors(size, fluence, scene.optics, sun_depth)
        sun = (saturation * multiple_weight(sun_depth, octave, forward, kappa))[:, None] * e_sun
        diffused = diffused_toward(isotropic, flux, toward)
        diffuse = (saturation * diffused)[:, None] * e_sun
    return sun, diffuse, saturation * sky_weight(depth_up, depth_down, meet_again(size, kappa), kappa, scene.background, sun=scene.sun)


def billboard_sky(metaballs, scene):
    """The sky's light scattered once at each metaball, F (N,) of :func:`sky_first_order` (``optics.sky_light``).

    The column depths at the centers (:func:`center_depths`), drawn as a
    source about uniform across the metaball (:func:`self_saturation`), as
    the sky channel of :func:`billboard_multiple` is.
    """
    kappa = float(scene.optics.kappa)
    if kappa <= 0 or len(metaballs) == 0:
        return np.zeros(len(metaballs))
    _, depth_up, depth_down = center_depths(metaballs)
    saturation = self_saturation(metaballs.q, kappa, float(metaballs.radius))
    return saturation * sky_first_order(depth_up, depth_down, kappa, scene.background, sun=scene.sun)
