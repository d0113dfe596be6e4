"""The OpenGL light-volume marcher against its NumPy reference, and "auto".

The OpenGL march must equal the NumPy march to 1e-3 relative RMSE (float32
hardware trilinear filtering against float64) on thin, thick, back-lit,
orthographic and inside-the-cloud views; one renderer fed a history of
different sets (and cameras, through new renderers sharing nothing) must
give each frame what a fresh renderer gives.
"""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet
from cavis.render import make_renderer
from cavis.render import auto
from cavis.render.auto import BLEND, PHASE_PEAK, THICKNESS, AutoRenderer, Estimate, estimate
from cavis.render.march import NumpyMarchRenderer

from .helpers import blob_set, looking_at, paper_set, rel_rmse, scene, single

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


def _vtk(sc):
    from cavis.render.vtk_march import VTKMarchRenderer

    return VTKMarchRenderer(sc)


def _thick(**values):
    return looking_at((7.5, 6.5, 2.5), distance=28.0, direction=(0.2, 1.0, 0.15),
                      **{"optics.kappa": 1.5, "camera.width": 48, "camera.height": 36, **values})


CASES = {
    "thin": (lambda: _thick(**{"optics.kappa": 0.2}), lambda: blob_set(fraction=0.3)),
    "thick": (lambda: _thick(), lambda: blob_set(fraction=0.5)),
    "back-lit": (lambda: _thick(**{"sun.elevation": 12.0, "sun.azimuth": 80.0, "optics.g": 0.9}),
                 lambda: blob_set(fraction=0.4)),
    "orthographic": (lambda: _thick(**{"camera.projection": "orthographic", "camera.parallel_scale": 8.0}),
                     lambda: blob_set(fraction=0.4)),
    "low sun, coarse": (lambda: _thick(**{"sun.elevation": 3.0, "render.march_step": 0.7, "render.volume_samples": 2}),
                        lambda: blob_set(fraction=0.4)),
    "paper": (lambda: scene(60, 45), paper_set),
}


@pytest.mark.parametrize("case", list(CASES))
def test_vtk_march_equals_the_numpy_march(case):
    make_scene, make_set = CASES[case]
    sc, balls = make_scene(), make_set()
    ref = NumpyMarchRenderer(sc).render(balls)
    with _vtk(sc) as r:
        image = r.render(balls)
    err = rel_rmse(image, ref)
    print(f"{case}: rel. RMSE vs NumPy {err:.2e}")
    assert ref.max() > 0 and err <= 1e-3


def test_camera_inside_a_thick_cloud():
    """Finite, bounded by the single-scattering maximum, partly opaque, equal to NumPy, deterministic."""
    balls = MetaballSet.from_lattice(np.ones((12, 12, 4), dtype=bool), 2.0)
    sc = scene(40, 30, **{"optics.kappa": 0.5, "camera.position": (5.5, 3.0, 4.0), "camera.focal_point": (5.5, 11.0, 4.0)})
    numpy = NumpyMarchRenderer(sc)
    vol = numpy.light_volume(balls)
    S, tau = numpy.integrate(vol, balls.radius)
    assert 0.3 < np.isinf(tau).mean() < 1.0  # rays that stop inside hide the sky, the others see it
    ref = numpy.render(balls, vol)
    with _vtk(sc) as r:
        a, b = r.render(balls), r.render(balls)
        S_gl, tau_gl = r.integrate(vol, balls.radius)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.isinf(tau_gl), np.isinf(tau))
    assert np.all(np.isfinite(a)) and a.min() >= 0.0
    assert ref.mean() > 1e-3 and rel_rmse(a, ref) <= 1e-3
    assert S.max() <= 1.0  # sum of T (1 - exp(-delta)) over one ray <= 1 - T_end


@pytest.mark.parametrize("optics", [{"optics.scattering": "multiple"}, {"optics.sky_light": True},
                                    {"optics.scattering": "multiple", "optics.sky_light": True}])
def test_one_draw_gives_each_of_the_five_sums_of_the_numpy_march(optics):
    """S, S_multiple, S_sky, S_diffuse and tau_view, channel by channel (two targets of one draw)."""
    sc = _thick(**{"optics.kappa": 0.6, **optics})
    balls = blob_set(fraction=0.4)
    numpy = NumpyMarchRenderer(sc)
    vol = numpy.light_volume(balls)
    S, tau = numpy.integrate(vol, balls.radius)
    with _vtk(sc) as r:
        S_gl, tau_gl = r.integrate(vol, balls.radius)
        again = r.integrate(vol, balls.radius)
    assert S_gl.shape == S.shape == (36, 48, 4)
    for k in range(4):
        if vol.sky_only and k in (1, 3):  # single scattering and the sky's light: no multiple sums
            assert not S[..., k].any() and not S_gl[..., k].any()
            continue
        assert S[..., k].max() > 1e-3, k
        assert rel_rmse(S_gl[..., k], S[..., k]) <= 1e-4, k
    seen = np.isfinite(tau)
    np.testing.assert_array_equal(np.isfinite(tau_gl), seen)
    np.testing.assert_allclose(tau_gl[seen], tau[seen], rtol=1e-4, atol=1e-5)
    np.testing.assert_array_equal(again[0], S_gl)


def test_one_renderer_over_a_history_of_sets():
    sc = _thick()
    sets = [blob_set(fraction=0.5), blob_set(fraction=0.1, seed=4), MetaballSet.empty(2.0),
            single(q=0.9, center=(7.0, 6.0, 2.0)), blob_set(fraction=0.5)]
    with _vtk(sc) as r:
        history = [r.render(b) for b in sets]
    for b, image in zip(sets, history):
        with _vtk(sc) as fresh:
            np.testing.assert_array_equal(image, fresh.render(b))
    np.testing.assert_array_equal(history[0], history[-1])


def test_a_moving_camera_matches_fresh_renderers():
    balls = blob_set(fraction=0.4)
    volume = None
    for k, angle in enumerate((0.0, 0.7, 2.0)):
        direction = (np.sin(angle), np.cos(angle), 0.2)
        sc = looking_at((7.5, 6.5, 2.5), distance=28.0, direction=direction,
                        **{"optics.kappa": 1.5, "camera.width": 48, "camera.height": 36})
        ref = NumpyMarchRenderer(sc)
        volume = ref.light_volume(balls) if volume is None else volume  # the volume does not depend on the camera
        with _vtk(sc) as r:
            assert rel_rmse(r.render(balls, volume), ref.render(balls)) <= 1e-3


def test_auto_picks_the_billboards_for_thin_clouds_and_the_march_for_thick_or_back_lit():
    thin, thick = blob_set(fraction=0.3), blob_set(fraction=0.5)
    paper = scene(60, 45, **{"render.renderer": "auto"})
    assert estimate(paper, paper_set()).renderer == "vtk"
    assert estimate(_thick(), thick).thickness > THICKNESS
    assert estimate(_thick(), thick).renderer == "vtk-march"
    back = _thick(**{"optics.kappa": 0.2, "sun.elevation": 12.0, "sun.azimuth": 80.0, "optics.g": 0.9})
    assert estimate(back, thin).thickness < THICKNESS and estimate(back, thin).phase_peak > PHASE_PEAK
    assert estimate(back, thin).renderer == "vtk-march"
    # a history through one "auto" renderer: each frame as the named renderer draws it alone
    sc = _thick(**{"render.renderer": "auto"})
    faint = MetaballSet(thin.centers, thin.q * 0.2, thin.radius)  # thin: q scaled down
    sets = [thick, faint, MetaballSet.empty(2.0), thick]
    with AutoRenderer(sc) as auto:
        images = [(auto.render(b), auto.last.renderer) for b in sets]
    assert [name for _, name in images] == ["vtk-march", "vtk", "vtk", "vtk-march"]
    for b, (image, name) in zip(sets, images):
        with make_renderer(sc.replace(**{"render.renderer": name})) as alone:
            np.testing.assert_array_equal(image, alone.render(b))


def test_the_march_weight_rises_smoothly_across_each_band():
    below, above = THICKNESS * (1 - BLEND), THICKNESS * (1 + BLEND)
    assert Estimate(below, 0.0).march_weight == 0.0 and Estimate(below, 0.0).method == "vtk"
    assert Estimate(above, 0.0).march_weight == 1.0 and Estimate(above, 0.0).method == "vtk-march"
    assert Estimate(THICKNESS, 0.0).march_weight == pytest.approx(0.5)
    assert Estimate(THICKNESS, 0.0).method == "blend"
    ts = np.linspace(below * 0.9, above * 1.1, 101)
    weights = [Estimate(t, 0.0).march_weight for t in ts]
    assert np.all(np.diff(weights) >= 0) and max(np.diff(weights)) < 0.05  # no step in the weight
    # the phase peak has its own band; the larger share wins
    assert Estimate(0.0, PHASE_PEAK).march_weight == pytest.approx(0.5)
    assert Estimate(0.0, PHASE_PEAK * (1 + BLEND)).method == "vtk-march"
    assert Estimate(float("inf"), 0.0).march_weight == 1.0 and Estimate(float("nan"), 0.0).march_weight == 0.0
    # the renderer of the larger share is the one named without the cross-fade
    assert Estimate(THICKNESS * 1.01, 0.0).renderer == "vtk-march" and Estimate(THICKNESS * 0.99, 0.0).renderer == "vtk"


def _crossing_animation():
    """Frames of the paper scene with kappa 0.6 (issue 27's case, smaller), whose thickness wanders through 0.5."""
    import cavis
    from cavis.pipeline import FrameSource, Timeline, simulate_cld

    sc = cavis.default_scene().replace(**{"optics.kappa": 0.6, "render.renderer": "auto",
                                          "camera.width": 100, "camera.height": 75})
    timeline = Timeline.from_scene(sc, 96)
    source = FrameSource(sc, simulate_cld(sc, timeline.last_step), timeline)
    sets = [source.metaballs(f) for f in range(30, 90)]
    weights = [estimate(sc, b).march_weight for b in sets]
    assert min(weights) == 0.0 and max(weights) == 1.0  # through the whole band
    return sc, sets


def _pop(frames, exposure):
    """The largest mean change between consecutive 8-bit frames, against the median change."""
    from cavis.render.image import to_srgb8

    codes = np.stack([to_srgb8(f, exposure) for f in frames]).astype(np.float64)
    change = np.abs(np.diff(codes, axis=0)).mean(axis=(1, 2, 3))
    return change.max() / np.median(change)


@pytest.mark.slow
def test_auto_cross_fades_where_the_thickness_crosses_its_threshold_slowly(monkeypatch):
    """No jump (issue 27's goal: at most 3x the median change), and each frame independent of the history."""
    sc, sets = _crossing_animation()
    with AutoRenderer(sc) as one:  # one long-lived renderer through the whole animation
        frames, methods = [], []
        for b in sets:
            frames.append(one.render(b))
            methods.append(one.last.method)
    assert set(methods) == {"vtk", "blend", "vtk-march"}
    assert _pop(frames, sc.render.exposure) <= 3.0
    # each frame is the fresh renderers' frames mixed by its weight
    with make_renderer(sc.replace(**{"render.renderer": "vtk"})) as billboards, \
            make_renderer(sc.replace(**{"render.renderer": "vtk-march"})) as march:
        for b, image in zip(sets, frames):
            w = estimate(sc, b).march_weight
            expected = ((1 - w) * billboards.render(b).astype(np.float64) + w * march.render(b)).astype(np.float32)
            np.testing.assert_array_equal(image, expected)
    # the same frames with a switch at the threshold (the cross-fade off) jumps: the test can fail
    monkeypatch.setattr(auto, "BLEND", 1e-9)
    with AutoRenderer(sc) as switching:
        assert _pop([switching.render(b) for b in sets], sc.render.exposure) > 3.0


@pytest.mark.slow
def test_a_thick_animation_through_cavis_render(tmp_path):
    """`cavis render` of a thick scene: "auto" marches, and each frame equals a fresh renderer's of that frame."""
    import subprocess
    import sys

    from cavis.pipeline import FrameSource, Timeline, frame_path, simulate_cld
    from cavis.render.image import to_srgb8
    from cavis.scene import scene_from_dict, scene_to_toml

    sc = scene_from_dict({
        "lattice": {"shape": [20, 20, 6], "t_ext": 3, "boundary": "periodic-xy"},
        "seeding": {"seed": 7, "control": [{"position": [10, 10, 2], "radius": 9, "p_hum": 0.4, "p_act": 0.02,
                                             "p_ext": 0.001}]},
        "camera": {"position": [10, -24, 4], "focal_point": [10, 10, 3], "width": 48, "height": 36},
        "optics": {"kappa": 2.0},
        "animation": {"duration": 0.5, "fps": 8, "steps_per_second": 6, "warmup_steps": 10},
    })
    path = tmp_path / "thick.toml"
    path.write_text(scene_to_toml(sc))
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "cavis", "render", str(path), "--out", str(out), "--video", "none"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    timeline = Timeline.from_scene(sc)
    assert f"frames ({timeline.n_frames} vtk-march)" in proc.stderr  # the progress bar says which method runs
    source = FrameSource(sc, simulate_cld(sc, timeline.last_step), timeline)
    import json

    import imageio.v3 as iio

    manifest = (out / "cavis-render.json").read_text()
    recorded = json.loads(manifest)["frames"]
    assert len(recorded) == timeline.n_frames
    again = subprocess.run([sys.executable, "-m", "cavis", "render", str(path), "--out", str(out), "--video", "none",
                            "--no-progress"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "0 rendered" in again.stdout, again.stdout + again.stderr
    assert (out / "cavis-render.json").read_text() == manifest  # a run with nothing to do keeps the record
    for frame in range(timeline.n_frames):
        balls = source.metaballs(frame)
        assert estimate(sc, balls).renderer == "vtk-march"
        assert recorded[frame] == {"method": "vtk-march", "march_weight": 1.0}
        with _vtk(sc) as fresh:
            expected = to_srgb8(fresh.render(balls), sc.render.exposure)
        np.testing.assert_array_equal(iio.imread(frame_path(out, frame))[..., :3], expected)


def test_bad_march_settings_are_bad_input(tmp_path):
    import subprocess
    import sys

    path = tmp_path / "bad.toml"
    path.write_text('[render]\nrenderer = "vtk-march"\nmarch_step = 0.0\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "cavis", "render", str(path), "--out", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "render.march_step" in lines[0]
    assert not out.exists()
