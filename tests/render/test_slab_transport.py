"""Homogeneous slabs against an exact solution: how far the fast multiple scattering is from the truth (issue 30).

A laterally uniform slab of optical thickness tau, constant albedo and phase
function reflects and transmits exactly what the plane-parallel problem
gives: the transport depends on the optical-depth coordinate alone, so the
slab's vertical profile (the metaballs' soft top and bottom) does not
matter, only its tau. The exact answer is computed here by adding-doubling
(:func:`exact_slab`), independent of cavis, and checked against facts that
do not come from cavis either: energy conservation, reciprocity,
Chandrasekhar's half-space of isotropic scatterers, single scattering where
the albedo is small, and DISORT's published test answers.

The slab of the renders is a filled lattice of :data:`LAYERS` x
:data:`WIDTH` x :data:`WIDTH` cells, D = 2 cells, Henyey-Greenstein g = 0.85,
tau = 1, 4 and 16 by kappa; its center is seen by an orthographic camera from
above, below and 45 degrees off the vertical, under the sun overhead and at
30 degrees. Its width is what makes it plane-parallel. In Mitsuba's every
order (``render.renderer = "mitsuba"``, 4 x 4 pixels) the center of a slab
40 cells wide sends up 11 to 18 % less than the exact answer (its edges lose
the light that travels sideways; 2048 paths a pixel); this one, 160 cells
wide, agrees with it in all 24 cases of albedo 1 and views here: the ratios
are 0.94 to 1.03, within 2.5 standard deviations of Mitsuba's noise (8192
paths a pixel, 0.4 to 3.7 %).

Single scattering is exact in the marchers and is checked tightly. The fast
multiple scattering (:mod:`cavis.render.multiple`) is checked against the
errors it was measured to have, :data:`MULTIPLE_TOLERANCE`: a change to the
model that moves it away from the exact slab fails here, and one that brings
it closer can tighten them. Measured: 0.48 to 2.6 of the exact radiance,
a geometric mean factor of 1.33 over the 24 cases; tau 16: 0.48 to 1.49
(0.97 from above and 1.41 from below with the sun overhead). The model before
the diffusion's outside was decided by the density (EDGE) and the diffused
light's isotropy by the depth toward the sun was dimmer everywhere, 0.05 to
0.94 (a geometric mean factor of 2.47): it counted a slab of small transport
coefficient as outside the cloud through and through, and absorbed its light.
What is left is at tau 1 (reflection up to 2.6 times too bright, a hundredth
of the sun's light) and at the low sun's tau 16 (0.48 to 0.72).
"""

import dataclasses
import functools

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet, field_integral
from cavis.render import make_renderer
from cavis.render.march import TAU_STOP

from .helpers import looking_at

#: Gauss-Legendre cosines per hemisphere of the adding-doubling (32 agree with 48 to 1e-5 at g = 0.85)
NODES = 32
#: the optical thickness of the layer the doubling starts from
THIN = 2.0**-30
#: azimuth samples of the phase function's Fourier modes
AZIMUTHS = 1024


def _hg(cos_theta, g):
    """The Henyey-Greenstein phase function per steradian (written here, not taken from cavis)."""
    base = 1.0 + g * g - 2.0 * g * np.asarray(cos_theta)
    return (1.0 - g * g) / (4.0 * np.pi * base * np.sqrt(base))


def _phase_modes(mu, g, modes):
    """The azimuthal Fourier modes of the Henyey-Greenstein phase function between the cosines ``mu``.

    ``Z^m(mu_i, s mu_j) = int_0^{2 pi} p(cos Theta) cos(m phi) dphi`` with
    ``cos Theta = s mu_i mu_j + sin theta_i sin theta_j cos phi``, so that
    ``p = (Z^0 + 2 sum_{m > 0} Z^m cos(m phi)) / (2 pi)`` (the trapezoid
    rule over :data:`AZIMUTHS` angles, which is spectrally accurate for a
    periodic integrand).

    Returns
    -------
    same, opposite : numpy.ndarray
        (modes, K, K) each: s = +1 (both directions in one hemisphere, the
        transmission's) and s = -1 (the reflection's).
    """
    phi = 2.0 * np.pi * np.arange(AZIMUTHS) / AZIMUTHS
    sine = np.sqrt(np.maximum(1.0 - mu * mu, 0.0))
    out = []
    for sign in (1.0, -1.0):
        cos_theta = sign * np.multiply.outer(mu, mu)[..., None] + np.multiply.outer(sine, sine)[..., None] * np.cos(phi)
        z = np.fft.rfft(_hg(cos_theta, g), axis=-1).real * (2.0 * np.pi / AZIMUTHS)
        out.append(np.moveaxis(z[..., :modes], -1, 0))
    return out


@dataclasses.dataclass(frozen=True)
class ExactSlab:
    """The reflection and diffuse transmission of a homogeneous plane-parallel slab, per azimuthal mode.

    With the sun's irradiance E normal to its beam and ``mu0`` its cosine
    to the slab's normal, the radiance leaving the lit face toward cosine
    ``mu`` is ``E mu0 R(mu, mu0, phi) / pi`` and the diffuse radiance
    leaving the other face ``E mu0 T(mu, mu0, phi) / pi`` (the direct beam
    apart), with ``R = sum_m (2 - delta_m0) R^m(mu, mu0) cos(m phi)``, phi
    the azimuth between the light's direction of travel and the sun's (0:
    the light goes on the way the sunlight went).

    Attributes
    ----------
    tau : float
    mu : numpy.ndarray
        (K,) the cosines: :data:`NODES` Gauss-Legendre nodes on (0, 1), then
        the ones asked for, with weight 0.
    weight : numpy.ndarray
        (K,) ``2 mu w``: the quadrature of ``int_0^1 f(mu) 2 mu dmu``.
    reflection, transmission : numpy.ndarray
        (modes, K, K) ``R^m(mu_i, mu_j)`` and ``T^m(mu_i, mu_j)``.
    """

    tau: float
    mu: np.ndarray
    weight: np.ndarray
    reflection: np.ndarray
    transmission: np.ndarray

    def _at(self, mu):
        """The index of the asked cosine ``mu``."""
        return NODES + int(np.flatnonzero(np.isclose(self.mu[NODES:], mu, rtol=0, atol=1e-12))[0])

    def bidirectional(self, mu_view, mu_sun, phi=0.0):
        """``(R, T)`` at the asked cosines and the azimuth ``phi`` (radians)."""
        i, j = self._at(mu_view), self._at(mu_sun)
        m = np.arange(len(self.reflection))
        factor = (2.0 - (m == 0)) * np.cos(m * phi)
        return float(factor @ self.reflection[:, i, j]), float(factor @ self.transmission[:, i, j])

    def radiance(self, mu_view, mu_sun, phi=0.0):
        """(reflected, diffusely transmitted) radiance per unit sun irradiance: ``mu0 R / pi`` and ``mu0 T / pi``."""
        return tuple(mu_sun * k / np.pi for k in self.bidirectional(mu_view, mu_sun, phi))

    def fluxes(self, mu_sun):
        """(plane albedo, diffuse plane transmission): the flux leaving each face over the flux ``mu0 E`` coming in."""
        j = self._at(mu_sun)
        return float(self.weight @ self.reflection[0, :, j]), float(self.weight @ self.transmission[0, :, j])


def exact_slab(tau, albedo, g, cosines, modes=1):
    """The exact reflection and transmission of a homogeneous slab with the Henyey-Greenstein phase function.

    Adding-doubling (van de Hulst, "Multiple light scattering", 1980, ch. 4;
    Wiscombe, "On initialization, error and flux conservation in the
    doubling method", JQSRT 16, 637, 1976), one azimuthal Fourier mode at
    a time. A layer of optical thickness :data:`THIN` or less starts with
    its single scattering, ``R^m = omega dtau Z^m(mu, -mu') / (2 mu mu')``
    and ``T^m = omega dtau Z^m(mu, mu') / (2 mu mu')`` (the infinitesimal
    generator, exact to O(dtau)), and two equal layers make one twice as
    thick:

        ``D = (1 - C R C R)^-1``,
        ``R2 = R + (E + T C) R D (E + C T)``,
        ``T2 = E T + T E + T C T + (E + T C) R C R D (E + C T)``,

    with E the direct transmission ``exp(-tau / mu)`` and C the weights
    ``2 mu w`` (diagonal). The kernels keep the weights outside, so the
    cosines asked for, with weight 0, take no part in the slab's own
    integrals and still get their exact values.

    Parameters
    ----------
    tau, albedo, g : float
        Optical thickness, single-scattering albedo, asymmetry (0 is isotropic).
    cosines : sequence of float
        The cosines (in (0, 1]) at which :class:`ExactSlab` answers.
    modes : int
        Azimuthal modes kept: 1 is exact where the sun or the view is vertical.

    Returns
    -------
    ExactSlab
    """
    x, w = np.polynomial.legendre.leggauss(NODES)
    mu = np.concatenate([(x + 1.0) / 2.0, np.asarray(cosines, dtype=float)])
    weight = np.concatenate([mu[:NODES] * w, np.zeros(len(cosines))])
    same, opposite = _phase_modes(mu, g, modes)
    doublings = max(0, int(np.ceil(np.log2(tau / THIN))))
    dtau = tau / 2.0**doublings
    per_cosines = dtau * albedo / (2.0 * np.multiply.outer(mu, mu))
    identity = np.eye(len(mu))
    reflection, transmission = [], []
    for m in range(modes):
        r, t, e = opposite[m] * per_cosines, same[m] * per_cosines, np.exp(-dtau / mu)
        for _ in range(doublings):
            cr = weight[:, None] * r
            d = np.linalg.inv(identity - cr @ cr)
            left = np.diag(e) + t * weight
            right = d @ (np.diag(e) + weight[:, None] * t)
            r, t = (r + left @ r @ right,
                    e[:, None] * t + t * e + t @ (weight[:, None] * t) + left @ r @ cr @ right)
            e = e * e
        reflection.append(r)
        transmission.append(t)
    return ExactSlab(float(tau), mu, weight, np.array(reflection), np.array(transmission))


def _h_function(mu, albedo, nodes=64, iterations=100):
    """Chandrasekhar's H-function of isotropic scattering with the albedo omega.

    ``1/H(mu) = sqrt(1 - omega) + omega/2 int_0^1 mu' H(mu') / (mu + mu') dmu'``,
    the form of Chandrasekhar ("Radiative transfer", 1960, ch. V) that
    converges in tens of iterations also where omega = 1 (its plain
    iteration swings between two values there: each step goes half way), on
    Gauss-Legendre nodes.
    """
    x, w = np.polynomial.legendre.leggauss(nodes)
    x, w = (x + 1.0) / 2.0, w / 2.0
    h = np.ones(nodes)
    for _ in range(iterations):
        h = (h + 1.0 / (np.sqrt(1.0 - albedo) + albedo / 2.0 * (w * x * h / np.add.outer(x, x)).sum(axis=1))) / 2.0
    if albedo == 1.0:
        assert np.sum(w * h) == pytest.approx(2.0, rel=1e-12)  # the conservative H's zeroth moment is 2
    return 1.0 / (np.sqrt(1.0 - albedo) + albedo / 2.0 * np.sum(w * x * h / (np.asarray(mu)[..., None] + x), axis=-1))


def _depth_integral(k, a, b):
    """``int_a^b exp(-k t) dt`` (k of any sign; b - a where k = 0)."""
    if abs(k) * (b - a) < 1e-12:
        return b - a
    return float(np.exp(-k * a) * -np.expm1(-k * (b - a)) / k)


def single_scattering(tau, mu_sun, mu_view, cos_theta, g, below, seen=np.inf):
    """The radiance of light scattered once by a homogeneous slab, per unit sun irradiance and albedo.

    A layer at optical depth t from the lit face scatters ``p(Theta)
    exp(-t / mu0) dt / mu`` toward the eye, which sees it through
    ``exp(-t / mu)`` from the lit side and ``exp(-(tau - t) / mu)`` from
    the other.

    Parameters
    ----------
    tau : float
        The slab's optical thickness.
    mu_sun, mu_view : float
        The cosines of the sun's and the view's directions to the normal.
    cos_theta : float
        The cosine of the scattering angle.
    g : float
        The Henyey-Greenstein asymmetry.
    below : bool
        Whether the eye is on the far side (transmission).
    seen : float
        The optical path from the eye within which layers count (a marcher
        stops at ``TAU_STOP``).

    Returns
    -------
    float
    """
    p = float(_hg(cos_theta, g))
    reach = min(tau, mu_view * seen)
    if not below:
        return p / mu_view * _depth_integral(1.0 / mu_sun + 1.0 / mu_view, 0.0, reach)
    return p / mu_view * np.exp(-tau / mu_view) * _depth_integral(1.0 / mu_sun - 1.0 / mu_view, tau - reach, tau)


def test_the_exact_slab_conserves_energy_and_is_reciprocal():
    """Albedo 1: the plane albedo, the diffuse and the direct transmission add up to the light that came in."""
    cosines = (1.0, 0.5, 0.2)
    for tau in (1.0, 4.0, 16.0):
        slab = exact_slab(tau, 1.0, 0.85, cosines, modes=3)
        for mu0 in cosines:
            albedo, diffuse = slab.fluxes(mu0)
            assert albedo + diffuse + np.exp(-tau / mu0) == pytest.approx(1.0, abs=1e-5), (tau, mu0)  # 3.7e-6 measured
        asked = slice(NODES, None)
        for kernel in (slab.reflection, slab.transmission):  # R(mu, mu0) = R(mu0, mu), mode by mode
            np.testing.assert_allclose(kernel[:, asked, asked], kernel[:, asked, asked].transpose(0, 2, 1), rtol=1e-9)
        absorbing = exact_slab(tau, 0.9, 0.85, cosines)
        assert sum(absorbing.fluxes(0.5)) + np.exp(-tau / 0.5) < 1.0  # and light is lost where the albedo is below 1


def test_the_exact_slab_is_chandrasekhars_isotropic_half_space_when_deep():
    """Deep slabs reflect ``R = omega H(mu) H(mu0) / (4 (mu + mu0))`` (Chandrasekhar 1960, in R's normalization)."""
    assert _h_function(1.0, 1.0) == pytest.approx(2.9078, rel=1e-4)  # H(1) = 2.9078 (Chandrasekhar 1960)
    cosines = (1.0, 0.5, 0.1)
    mu, mu0 = np.meshgrid(cosines, cosines, indexing="ij")
    for albedo, tau in ((0.9, 64.0), (0.99, 256.0), (1.0, 4096.0)):
        slab = exact_slab(tau, albedo, 0.0, cosines)
        mine = np.array([[slab.bidirectional(a, b)[0] for b in cosines] for a in cosines])
        half_space = albedo * _h_function(mu, albedo) * _h_function(mu0, albedo) / (4.0 * (mu + mu0))
        if albedo < 1.0:
            np.testing.assert_allclose(mine, half_space, rtol=1e-6)  # 5e-8 measured
        else:  # the conservative slab approaches the half-space from below as 1 / tau: 4.6e-4 at most at tau 4096
            assert np.all(mine < half_space) and np.all(mine > (1 - 1e-3) * half_space)


def test_the_exact_slab_scatters_once_where_the_albedo_is_small():
    """Every azimuthal mode: oblique sun and views, against the closed form of single scattering."""
    albedo, g, mu0, mu = 1e-5, 0.85, 0.5, 0.8
    sin0, sin1 = np.sqrt(1 - mu0**2), np.sqrt(1 - mu**2)
    for tau in (0.5, 2.0):
        slab = exact_slab(tau, albedo, g, (mu, mu0), modes=32)
        for phi in (0.0, np.pi / 2, np.pi):
            reflected, transmitted = slab.radiance(mu, mu0, phi)
            up = single_scattering(tau, mu0, mu, -mu * mu0 + sin0 * sin1 * np.cos(phi), g, below=False)
            down = single_scattering(tau, mu0, mu, mu * mu0 + sin0 * sin1 * np.cos(phi), g, below=True)
            assert reflected / albedo == pytest.approx(up, rel=1e-4), (tau, phi)
            assert transmitted / albedo == pytest.approx(down, rel=1e-4), (tau, phi)


def test_the_exact_slab_gives_disorts_published_answers():
    """DISORT's test problems 1E and 3 (DISOTEST.f v2.1, 2000, with their "correct answers").

    Its problems are to be compared with van de Hulst ("Multiple light
    scattering", 1980, vol. 1 table 12 and vol. 2 table 37); with
    ``FBEAM = pi / mu0`` its intensity is R (or T) itself. Problem 1E,
    isotropic, tau 32, omega 1, mu0 0.1: the intensities. Problem 3,
    Henyey-Greenstein g 0.75, omega 1, mu0 1, tau 1 and 8: the fluxes. Its
    answers are DISORT's own, 16 streams: those of the thin problem 1B are
    what 8 nodes per hemisphere give here (to 5e-7), and its intensities of
    problem 3, with delta-M, are 1 % off at the nadir.
    """
    slab = exact_slab(32.0, 1.0, 0.0, (0.1, 0.5, 1.0))
    reflected = [slab.bidirectional(mu, 0.1)[0] for mu in (0.1, 0.5, 1.0)]
    transmitted = [slab.bidirectional(mu, 0.1)[1] for mu in (1.0, 0.5, 0.1)]
    np.testing.assert_allclose(reflected, [1.93321, 1.02732, 0.797199], rtol=2e-5)  # 3e-6 measured
    np.testing.assert_allclose(transmitted, [2.71316e-2, 1.87805e-2, 1.16385e-2], rtol=2e-5)  # 7e-6 measured
    for tau, up, down in ((1.0, 0.247374, 1.73849), (8.0, 1.59096, 1.54958)):  # the diffuse fluxes, per pi of flux in
        fluxes = exact_slab(tau, 1.0, 0.75, (1.0,)).fluxes(1.0)
        np.testing.assert_allclose(np.pi * np.array(fluxes), [up, down], rtol=1e-4)  # 2.3e-5 measured


BLACK = {"background.kind": "constant", "background.color": (0.0, 0.0, 0.0)}

#: the slab's lattice: LAYERS cells deep, WIDTH cells wide, spacing 1, D = RADIUS cells
LAYERS, WIDTH, RADIUS = 12, 160, 2.0
#: the mean column of density through the slab: a filled lattice has q = 1, and each metaball holds the field's integral
COLUMN = LAYERS * field_integral(RADIUS)
G = 0.85
TAUS = (1.0, 4.0, 16.0)
#: the sun's elevations (degrees; azimuth 0, toward +x)
ELEVATIONS = (90.0, 30.0)
#: (tau, sun elevation) of every light the renders take; the slab is conservative (albedo 1)
CASES = tuple((tau, elevation) for elevation in ELEVATIONS for tau in TAUS)
#: the directions the eye looks along: down and up the vertical, and 45 degrees off it in the plane of the sun
#: (from above on the sun's side, from below on the far side, where the light scattered forward goes)
VIEWS = {"above": (0.0, 0.0, -1.0), "below": (0.0, 0.0, 1.0),
         "above, sun side": (-np.sqrt(0.5), 0.0, -np.sqrt(0.5)), "below, far side": (np.sqrt(0.5), 0.0, np.sqrt(0.5))}
#: the center's pixels, PIXELS x PIXELS over 2 x 2 cells (4 rays a cell each way, spread over the density's period)
PIXELS = 8
CENTER = ((WIDTH - 1) / 2, (WIDTH - 1) / 2, (LAYERS - 1) / 2)


def _scene(renderer, scattering, tau, elevation, view):
    """The orthographic eye on the slab's center, the sun at ``elevation``, kappa for the optical thickness ``tau``."""
    return looking_at(CENTER, distance=40.0, direction=VIEWS[view], **BLACK, **{
        "camera.width": PIXELS, "camera.height": PIXELS, "camera.projection": "orthographic",
        "camera.parallel_scale": 1.0, "sun.elevation": elevation, "sun.azimuth": 0.0, "sun.color": (1.0, 1.0, 1.0),
        "sun.intensity": 1.0, "optics.kappa": tau / COLUMN, "optics.albedo": 1.0,
        "optics.phase": "henyey-greenstein", "optics.g": G, "optics.scattering": scattering, "render.renderer": renderer})


def _geometry(elevation, view):
    """(mu0, mu, phi, cos Theta, below) of a view: the cosines, :class:`ExactSlab`'s azimuth, the scattering angle."""
    to_sun = np.array([np.cos(np.radians(elevation)), 0.0, np.sin(np.radians(elevation))])
    to_eye = -np.asarray(VIEWS[view])  # the light's direction of travel to the eye
    across = np.hypot(*to_sun[:2]) * np.hypot(*to_eye[:2])
    cos_phi = 1.0 if across < 1e-12 else float(-to_sun[:2] @ to_eye[:2]) / across
    phi = np.arccos(np.clip(cos_phi, -1.0, 1.0))
    return to_sun[2], abs(to_eye[2]), phi, float(-to_sun @ to_eye), bool(to_eye[2] < 0)


@functools.cache
def exact_radiance(tau, elevation):
    """{view: (every order, single scattering, the same within TAU_STOP of the eye)} per unit sun irradiance."""
    mu0 = np.sin(np.radians(elevation))
    slab = exact_slab(tau, 1.0, G, sorted({mu0, 1.0, np.sqrt(0.5)}), modes=1 if mu0 == 1.0 else 32)
    out = {}
    for view in VIEWS:
        mu_sun, mu, phi, cos_theta, below = _geometry(elevation, view)
        every = slab.radiance(mu, mu_sun, phi)[int(below)]
        once = [single_scattering(tau, mu_sun, mu, cos_theta, G, below, seen) for seen in (np.inf, TAU_STOP)]
        out[view] = (every, *once)
    return out


@pytest.fixture(scope="module")
def rendered():
    """``rendered(renderer, scattering, case, view)``: the center's radiance (PIXELS, PIXELS), each made once.

    Each light has a set of its own, so that its fields (the light volume,
    the diffusion's fluence, the sun pass), which the cache keeps once per
    set (:func:`cavis.render.setcache.per_set`), serve every renderer and
    view; single scattering's light volume holds for every kappa. They go
    with the module.
    """
    sets, images = {}, {}

    def render(renderer, scattering, case, view):
        tau, elevation = case
        key = (renderer, scattering, case, view)
        if key not in images:
            light = (scattering, elevation) if scattering == "single" else (scattering, case)
            if light not in sets:
                sets[light] = MetaballSet.from_lattice(np.ones((WIDTH, WIDTH, LAYERS), bool), RADIUS)
            with make_renderer(_scene(renderer, scattering, tau, elevation, view)) as r:
                images[key] = r.render(sets[light])[..., 0].astype(np.float64)  # grey: one channel
        return images[key]

    return render


GL = [pytest.mark.gl, pytest.mark.skipif(not available_backends(), reason="no OpenGL library")]
#: the views each fast renderer is measured in (the billboards, a third of a second a frame of this slab's 307200
#: metaballs, from above and below only)
MEASURED = {"numpy-march": tuple(VIEWS), "numpy": ("above", "below")}

#: (tau, sun elevation, view) -> the largest factor by which the fast multiple scattering may be off the exact
#: slab, ``max(model / exact, exact / model)``: the factor measured, the larger of numpy-march's and numpy's
#: (billboards), times 1.03. Measured with the model's parameters OCTAVES (a 0.75, b 0.825, n 9), BLEND 24,
#: ISOTROPY 1 (by the depth toward the sun), PHASE_POWER 3, SIZE_RADIUS 0.75, the diffusion's BOUNDARY 2, LEAK 0.65,
#: CELL_DEPTH 1.3 and EDGE 0.3 (outside the cloud by its density), and the diffused light's direction along Fick's
#: flux. The measured ratios model / exact (march, then billboards) are in the comments: 0.48-2.6, a geometric mean
#: factor of 1.33 (the model before, with the outside by the transport coefficient: 0.05-0.94, 2.47).
MULTIPLE_TOLERANCE = {
    (1.0, 90.0, "above"): 2.68,  # 2.578 and 2.599
    (1.0, 90.0, "below"): 1.09,  # 0.949 and 0.961
    (1.0, 90.0, "above, sun side"): 1.47,  # 1.420
    (1.0, 90.0, "below, far side"): 1.07,  # 0.963
    (4.0, 90.0, "above"): 1.95,  # 1.855 and 1.891
    (4.0, 90.0, "below"): 1.30,  # 1.214 and 1.254
    (4.0, 90.0, "above, sun side"): 1.09,  # 1.050
    (4.0, 90.0, "below, far side"): 1.13,  # 1.094
    (16.0, 90.0, "above"): 1.10,  # 0.972 and 1.060
    (16.0, 90.0, "below"): 1.54,  # 1.412 and 1.486
    (16.0, 90.0, "above, sun side"): 1.40,  # 0.741
    (16.0, 90.0, "below, far side"): 1.10,  # 0.938
    (1.0, 30.0, "above"): 1.55,  # 1.490 and 1.505
    (1.0, 30.0, "below"): 1.31,  # 0.789 and 0.800
    (1.0, 30.0, "above, sun side"): 1.41,  # 1.368
    (1.0, 30.0, "below, far side"): 1.45,  # 0.713
    (4.0, 30.0, "above"): 1.23,  # 1.170 and 1.193
    (4.0, 30.0, "below"): 1.07,  # 0.970 and 0.989
    (4.0, 30.0, "above, sun side"): 1.14,  # 0.907
    (4.0, 30.0, "below, far side"): 1.29,  # 0.803
    (16.0, 30.0, "above"): 1.71,  # 0.603 and 0.602
    (16.0, 30.0, "below"): 1.52,  # 0.681 and 0.713
    (16.0, 30.0, "above, sun side"): 2.14,  # 0.483
    (16.0, 30.0, "below, far side"): 1.44,  # 0.717
}


def test_the_slab_has_the_optical_thickness_asked():
    """The columns under the pixels hold the mean column COLUMN (to 0.1 %), the metaballs' soft top and bottom included."""
    balls = MetaballSet.from_lattice(np.ones((24, 24, LAYERS), bool), RADIUS)  # a narrower slab's center: the same columns
    offsets = (np.arange(PIXELS) + 0.5) / PIXELS * 2.0 - 1.0  # the pixels' centers about CENTER, 2 cells across
    z = np.linspace(-RADIUS, LAYERS - 1 + RADIUS, 801)
    x, y, zz = np.meshgrid(11.5 + offsets, 11.5 + offsets, z, indexing="ij")
    rho = balls.density(np.stack([x, y, zz], axis=-1).reshape(-1, 3)).reshape(zz.shape)
    columns = np.trapezoid(rho, z, axis=-1)
    assert columns.mean() == pytest.approx(COLUMN, rel=1e-3)
    assert columns.std() < 0.01 * COLUMN  # the lattice's period: they spread by 0.65 % (rms), 1.8 % from least to most
    assert rho[..., 0].max() == 0.0 and rho[..., -1].max() == 0.0  # nothing beyond D of the lattice


def test_single_scattering_of_the_march_is_the_exact_slabs(rendered):
    """The light scattered once in every case and view, as far as the march goes (TAU_STOP beyond the eye).

    Where the slab is deeper than TAU_STOP along the view the march stops at
    the first sample past it: what it sees lies between the exact light of
    the layers within TAU_STOP and within TAU_STOP plus one step's optical depth.
    """
    depth_per_step = 6.67 * 0.25 * RADIUS / COLUMN  # per unit tau: rho peaks at 6.667 and a step is render.march_step D
    for case in CASES:
        tau, elevation = case
        exact = exact_radiance(*case)
        for view in VIEWS:
            image = rendered("numpy-march", "single", case, view).mean()
            mu_sun, mu, _, cos_theta, below = _geometry(elevation, view)
            farthest = single_scattering(tau, mu_sun, mu, cos_theta, G, below, TAU_STOP + tau * depth_per_step)
            # 0.8 % measured at most, at tau 16 (where a step of the march crosses 0.67 of optical depth)
            assert (1 - 0.012) * exact[view][2] <= image <= (1 + 0.012) * farthest, (case, view)


@pytest.mark.slow
def test_every_order_is_brighter_than_the_first_in_every_pixel(rendered):
    """The march's multiple scattering adds the orders beyond the first to its single scattering, never takes light."""
    for case in CASES:
        for view in VIEWS:
            every, once = (rendered("numpy-march", scattering, case, view) for scattering in ("multiple", "single"))
            assert np.all(every >= once), (case, view)


@pytest.mark.slow
@pytest.mark.parametrize("renderer", MEASURED)
def test_multiple_scattering_is_no_farther_from_the_exact_slab_than_measured(renderer, rendered):
    """The fast multiple scattering against the exact slab: in every case off by no more than the factor measured."""
    for case in CASES:
        exact = exact_radiance(*case)
        for view in MEASURED[renderer]:
            ratio = rendered(renderer, "multiple", case, view).mean() / exact[view][0]
            assert max(ratio, 1.0 / ratio) <= MULTIPLE_TOLERANCE[(*case, view)], (renderer, case, view, ratio)


@pytest.mark.parametrize("renderer", MEASURED)
def test_a_thicker_slab_reflects_more_and_a_thick_one_transmits_less(renderer, rendered):
    """The exact slab and any model of it: reflection grows with tau in every view, transmission falls from tau 4 to 16.

    Reflection must grow: a slab is a thinner one with more slab below it.
    The diffuse light transmitted toward one direction need not fall at
    first (the exact slab's nadir under the 30 degree sun brightens from tau
    1 to 4, as more of the light turns toward the vertical, where the model
    dims), but falls once the slab is thick.
    """
    for elevation in ELEVATIONS:
        for view in MEASURED[renderer]:
            lit = [(tau, elevation) for tau in TAUS]
            exact = [exact_radiance(*case)[view][0] for case in lit]
            model = [rendered(renderer, "multiple", case, view).mean() for case in lit]
            for values in (exact, model):
                if view.startswith("above"):
                    assert values[0] < values[1] < values[2], (view, values)
                else:
                    assert values[1] > values[2], (view, values)


@pytest.mark.parametrize("pair", [pytest.param(("vtk-march", "numpy-march"), marks=GL),
                                  pytest.param(("vtk", "numpy"), marks=GL)])
def test_the_opengl_renderers_draw_the_slab_as_their_numpy_references(pair, rendered):
    """So that the measurements of the NumPy renderers hold for them (one case: tau 16, the 30 degree sun, from below).

    There the light is all multiple scattering (single scattering sends 1e-10 of it).
    """
    case = (16.0, 30.0)
    opengl, reference = (rendered(name, "multiple", case, "below") for name in pair)
    np.testing.assert_allclose(opengl, reference, rtol=1e-4)
