"""The nine hard cases of issue 7: numerical stability at the extremes.

Every case renders small scenes (12x12x4 lattices or smaller, 64x48 images)
and checks: finite and non-negative images, no floating-point warnings
(divide, invalid and overflow raise; underflow to 0 is the intended graceful
behavior of deep stacks), identical images from two runs, and either an
error against the ground truth within the bound below (where the billboard
method is meant to hold) or the documented behavior (where it is not).
The billboard renderer is the NumPy one (``exact`` sun pass, no
quantization) unless named; VTK cases are marked ``gl``.

==  ==========================================  =====================================================
#   case                                        bound or behavior tested
==  ==========================================  =====================================================
1   dense cloud, kappa * D = 1e3                not meant to hold (billboards add R*I without
                                                saturating): the background is fully hidden behind
                                                the cloud (transmittance underflows to exactly 0,
                                                no division); the ground truth stays below its
                                                single-scattering maximum omega*max(phase)*E
2   empty lattice / full lattice                empty: both renderers give the background exactly;
                                                full: rel. RMSE vs ground truth <= 0.05
3   sun at the horizon / at the zenith          rel. RMSE <= 0.01 (horizon), <= 0.05 (zenith);
                                                zenith ties: paper sun pass identical across
                                                renderers and runs, exact and slabs passes mirror
                                                symmetric on a symmetric cloud
4   g = 0.99, sun in view behind the cloud      not meant to hold (one phase value per billboard
                                                against a phase peak narrower than a billboard):
                                                finite; rel. RMSE vs ground truth <= 0.25
5   camera inside the cloud / very far away     inside: not meant to hold (billboards around the eye
                                                are drawn whole in front of the near plane): finite,
                                                over-estimates the ground truth (measured rel. RMSE
                                                ~3); far (sub-pixel): rel. RMSE <= 0.01, the image
                                                within 1e-2 of the background
6   8-bit buffer, deep stacks                   :func:`uint8_floor` flags exactly the covered pixels
                                                whose float transmittance is < 1/255; every pixel
                                                where the VTK 8-bit buffer sticks at >= 1/255 while
                                                its float buffer goes below is among them
7   one cell thick; D = 0.5, 2 and 6 cells      rel. RMSE <= 0.02, 0.02, 0.12; for D = 0.5 (isolated
                                                metaballs) <= 0.01 with render.self_shadow = true,
                                                whose half-chord self-shadow is right for a lone ball
8   T_ext >> run length; p exactly 0 and 1      p = 0: no cloud, the image is the background;
                                                p_hum = p_act = 1: every cell clouds over and
                                                (T_ext huge) stays; renders finite
9   NaN / inf in a scene                        CavisError naming the key; ``cavis render`` exits 2
                                                with one stderr line and writes nothing
==  ==========================================  =====================================================

The bounds are measured errors with a margin of about 1.5x (the measured
values are printed by ``pytest -s``).
"""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.gl import available_backends
from cavis.metaball import MetaballSet
from cavis.render.billboard import NumpyBillboardRenderer, uint8_floor
from cavis.render.groundtruth import GroundTruthRenderer
from cavis.render.optics import scene_phase
from cavis.render.sun import sun_irradiance
from cavis.scene import default_scene, load_scene

SHAPE = (12, 12, 4)
CENTRE = (5.5, 5.5, 1.5)


def scene(distance=30.0, direction=(0.0, 1.0, 0.25), **values):
    """A 64x48 scene looking at the small lattice's center from ``distance`` along ``-direction``."""
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    base = {
        "lattice.shape": SHAPE, "lattice.origin": (0.0, 0.0, 0.0),
        "camera.position": tuple(np.asarray(CENTRE) - distance * d), "camera.focal_point": CENTRE,
        "camera.width": 64, "camera.height": 48, "camera.fov": 40.0,
        "render.renderer": "numpy", "render.sun_pass": "exact", "sun.intensity": 5.0,
        "optics.kappa": 1.0,
    }
    base.update(values)
    return default_scene().replace(**base)


def blob(shape=SHAPE, radius=2.0, seed=3, fraction=0.3):
    """A smooth random cloud on the lattice."""
    from scipy import ndimage

    f = ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal(shape), 1.2, mode="constant")
    return MetaballSet.from_lattice(f > np.quantile(f, 1 - fraction), radius)


def strict(fn, *args):
    """Call ``fn`` with warnings as errors and divide/invalid/overflow raising."""
    with warnings.catch_warnings(), np.errstate(divide="raise", invalid="raise", over="raise"):
        warnings.simplefilter("error")
        return fn(*args)


def check(image):
    """Finite and non-negative."""
    assert image.dtype == np.float32
    assert np.all(np.isfinite(image))
    assert image.min() >= 0.0


def billboard(sc, balls):
    """NumPy billboard image, checked, rendered twice (identical)."""
    a = strict(lambda: NumpyBillboardRenderer(sc).render(balls))
    b = strict(lambda: NumpyBillboardRenderer(sc).render(balls))
    check(a)
    np.testing.assert_array_equal(a, b)
    return a


def truth(sc, balls):
    """Ground-truth image (step D/8), checked."""
    image = strict(lambda: GroundTruthRenderer(sc).render(balls))
    check(image)
    return image


def rel_rmse(a, b):
    return float(np.sqrt(np.mean((a.astype(float) - b) ** 2)) / np.sqrt(np.mean(b.astype(float) ** 2)))


def assert_close_to_truth(sc, balls, bound):
    image, ref = billboard(sc, balls), truth(sc, balls)
    err = rel_rmse(image, ref)
    print(f"rel. RMSE {err:.4f} (bound {bound})")
    assert err <= bound
    return image, ref


# 1 ------------------------------------------------------------------------
def test_dense_cloud_hides_the_background_without_division():
    balls = blob()
    images = {}
    for color in ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)):
        sc = scene(**{"optics.kappa": 500.0, "background.kind": "constant", "background.color": color})
        images[color] = (billboard(sc, balls), truth(sc, balls))
    core = np.asarray(NumpyBillboardRenderer(scene(**{"optics.kappa": 500.0})).stack(balls)[1]) < 1e-30
    assert core.sum() > 50  # the cloud's core is opaque: transmittance underflows
    for k in (0, 1):  # neither renderer lets the background through there (its weight < 1e-25)
        seen = images[(1.0,) * 3][k][core].astype(float) - images[(0.0,) * 3][k][core]
        assert np.all(np.abs(seen) < 1e-25)
    sc = scene(**{"optics.kappa": 500.0})
    ceiling = sc.optics.albedo * float(scene_phase(sc.optics, np.array([1.0]))[0]) * sun_irradiance(sc.sun).max()
    assert images[(0.0,) * 3][1].max() <= ceiling * (1 + 1e-6)


# 2 ------------------------------------------------------------------------
def test_empty_lattice_is_the_background():
    sc = scene()
    empty = MetaballSet.from_lattice(np.zeros(SHAPE, bool), 2.0)
    assert len(empty) == 0
    np.testing.assert_array_equal(billboard(sc, empty), truth(sc, empty))


def test_full_lattice():
    assert_close_to_truth(scene(**{"optics.kappa": 0.3}), MetaballSet.from_lattice(np.ones(SHAPE, bool), 2.0), 0.05)


# 3 ------------------------------------------------------------------------
@pytest.mark.parametrize("elevation,bound", [(0.0, 0.01), (90.0, 0.05)])
def test_grazing_and_zenith_sun(elevation, bound):
    assert_close_to_truth(scene(**{"sun.elevation": elevation, "optics.kappa": 0.5}), blob(), bound)


def test_zenith_ties_are_stable():
    cld = np.zeros(SHAPE, bool)
    cld[3:9, 3:9, 1:3] = True  # symmetric under x -> 11 - x
    balls = MetaballSet.from_lattice(cld, 2.0)
    ijk = np.rint(balls.centers).astype(int)
    mirror = np.ravel_multi_index(((11 - ijk[:, 0]), ijk[:, 1], ijk[:, 2]), SHAPE)
    partner = np.searchsorted(balls.lattice_index, mirror)
    for sun_pass in ("exact", "slabs", "paper"):
        sc = scene(**{"sun.elevation": 90.0, "render.sun_pass": sun_pass})
        e1 = strict(lambda: NumpyBillboardRenderer(sc).sun_light(balls))
        e2 = strict(lambda: NumpyBillboardRenderer(sc).sun_light(balls))
        np.testing.assert_array_equal(e1, e2)  # ties: the same stable order every time
        if sun_pass != "paper":  # order-free passes keep the cloud's symmetry
            np.testing.assert_allclose(e1, e1[partner], rtol=1e-9, atol=1e-12)
    billboard(scene(**{"sun.elevation": 90.0, "render.sun_pass": "paper"}), balls)


# 4 ------------------------------------------------------------------------
def test_strong_forward_scattering_sun_behind_the_cloud():
    # camera looks along +y and a little up; the sun straight ahead, 12 degrees up
    sc = scene(**{"optics.g": 0.99, "sun.elevation": 12.0, "sun.azimuth": 90.0, "optics.kappa": 0.5})
    image, ref = assert_close_to_truth(sc, blob(), 0.25)
    assert image.max() > 1.0  # the forward peak is there (bright silver lining)


# 5 ------------------------------------------------------------------------
def test_camera_inside_the_cloud():
    cld = np.ones(SHAPE, bool)
    sc = scene(distance=0.0001, direction=(0.0, 1.0, 0.0),
               **{"camera.position": (5.5, 3.0, 1.5), "camera.focal_point": (5.5, 11.0, 1.5), "optics.kappa": 0.2})
    balls = MetaballSet.from_lattice(cld, 2.0)
    image, ref = billboard(sc, balls), truth(sc, balls)
    # not meant to hold: the billboards of the metaballs around the eye are drawn whole in front
    # of the near plane, adding their full chord's light; the image over-estimates, never NaN
    print(f"rel. RMSE {rel_rmse(image, ref):.2f} (not bounded)")
    assert image.mean() > ref.mean()


def test_camera_very_far_away():
    sc = scene(distance=2e4)
    balls = blob()
    image, ref = assert_close_to_truth(sc, balls, 0.01)
    empty = NumpyBillboardRenderer(sc).render(MetaballSet.empty(2.0))
    assert np.abs(image - empty).max() < 1e-2


# 6 ------------------------------------------------------------------------
def test_uint8_floor_detected():
    sc = scene(**{"optics.kappa": 1.0})
    balls = blob(fraction=0.5)
    renderer = NumpyBillboardRenderer(sc)
    report = strict(uint8_floor, renderer, balls)
    count, t = renderer.stack(balls)
    assert report["pixels"].any() and not report["pixels"].all()
    np.testing.assert_array_equal(report["pixels"], (count > 0) & (t < 1 / 255))
    assert "1/255" in report["message"] and str(report["max_depth"]) in report["message"]
    thin = uint8_floor(NumpyBillboardRenderer(scene(**{"optics.kappa": 0.01})), balls)
    assert thin["fraction"] == 0.0


@pytest.mark.gl
@pytest.mark.skipif(not available_backends(), reason="no OpenGL library")
def test_uint8_floor_matches_the_vtk_buffer():
    from cavis.gl import require_gl

    require_gl()
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    balls = blob(fraction=0.5)
    alpha = {}
    for fb in ("uint8", "float32"):
        imgs = []
        for color in ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)):
            sc = scene(**{"optics.kappa": 1.0, "render.renderer": "vtk", "render.framebuffer": fb,
                          "background.kind": "constant", "background.color": color, "sun.intensity": 0.2})
            with VTKBillboardRenderer(sc) as r:
                imgs.append(strict(r.render, balls))
            check(imgs[-1])
        alpha[fb] = (imgs[1] - imgs[0]).mean(axis=2)  # the background's weight
    floored = uint8_floor(NumpyBillboardRenderer(scene(**{"optics.kappa": 1.0})), balls)["pixels"]
    assert floored.any()
    stuck = (alpha["uint8"] >= 1 / 255 - 1e-6) & (alpha["float32"] < 1 / 255 - 1e-4)
    assert stuck.any()
    assert not np.any(stuck & ~floored)  # every stuck pixel is detected


# 7 ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "radius,self_shadow,bound", [(0.5, False, 0.02), (0.5, True, 0.01), (2.0, False, 0.02), (6.0, False, 0.12)]
)
def test_one_cell_thick_and_extreme_radii(radius, self_shadow, bound):
    cld = np.zeros((12, 12, 1), bool)
    cld[2:10, 3:9, 0] = True
    balls = MetaballSet.from_lattice(cld, radius)
    if radius == 0.5:
        np.testing.assert_array_equal(balls.q, 1.0)  # no overlap: each metaball only sees itself
    sc = scene(**{"lattice.shape": (12, 12, 1), "optics.kappa": 1.0 / radius, "render.self_shadow": self_shadow})
    assert_close_to_truth(sc, balls, bound)


# 8 ------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("p", [0.0, 1.0])
def test_long_lifetime_and_certain_probabilities(p):
    from cavis.automaton import CloudAutomaton

    sc = scene(**{"lattice.t_ext": 65535, "seeding.background": (p, p, 0.0)})
    ca = CloudAutomaton(scene=sc)
    cells = []
    for _ in range(6):
        ca.step()
        cells.append(ca.state()["cld"].copy())
    if p == 0.0:
        assert not any(c.any() for c in cells)
    else:
        assert cells[-1].all()
        for a, b in zip(cells, cells[1:]):  # locked for T_ext steps: clouds never vanish
            assert np.all(b[a])
    balls = MetaballSet.from_lattice(cells[-1], 2.0)
    image = billboard(sc, balls)
    if p == 0.0:
        np.testing.assert_array_equal(image, NumpyBillboardRenderer(sc).render(MetaballSet.empty(2.0)))


# 9 ------------------------------------------------------------------------
@pytest.mark.parametrize("text,key", [
    ("[optics]\nkappa = nan\n", "optics.kappa"),
    ("[sun]\nelevation = inf\n", "sun.elevation"),
    ("[camera]\nposition = [0.0, -inf, 2.0]\n", "camera.position"),
    ("[metaball]\nradius = -inf\n", "metaball.radius"),
])
def test_non_finite_scene_rejected_before_work(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CavisError, match=key.replace(".", r"\.")):
        load_scene(path)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "cavis", "render", str(path), "--out", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and ("finite" in lines[0] or "nan" in lines[0] or "inf" in lines[0])
    assert not out.exists()
