"""``benchmarks/multiple``: the held-out evaluation of the fast multiple scattering (issue 30).

The training scenes (the fit's) and the evaluation scenes must not overlap,
the evaluation set must cover the kinds the issue asks for, and every cached
Mitsuba reference must be what its file says (both seeds, its spp, its noise)
and be read, never re-rendered. Nothing here renders.
"""

import json
import math

import numpy as np
import pytest
from benchmark_scripts import FOLDER, load_script


@pytest.fixture(scope="module")
def scenes():
    return load_script("scenes")


@pytest.fixture(scope="module")
def make_references(scenes):
    return load_script("make_references")


@pytest.fixture(scope="module")
def references(scenes):
    return {case.name: scenes.read_reference(case.name) for case in scenes.CASES.values()}


def test_names_are_unique_and_the_sets_are_apart(scenes):
    names = [c.name for c in scenes.TRAINING + scenes.EVALUATION]
    assert len(names) == len(set(names))
    assert {c.set for c in scenes.TRAINING} == {"training"}
    assert {c.set for c in scenes.EVALUATION} == {"evaluation"}


def test_no_evaluation_scene_equals_a_training_scene_in_scene_and_state(scenes):
    keys = [c.key() for c in scenes.TRAINING + scenes.EVALUATION]
    assert len(keys) == len(set(keys))
    # and none shares its scene (all but the spp) and its metaballs with a training scene
    train = {(c.key().split('"state"')[0], scenes.state_key(c.metaballs())) for c in scenes.TRAINING}
    for case in scenes.EVALUATION:
        assert (case.key().split('"state"')[0], scenes.state_key(case.metaballs())) not in train, case.name


def test_each_evaluation_scene_differs_from_every_training_scene_in_its_metaballs_or_scene(scenes):
    for case in scenes.EVALUATION:
        balls = scenes.state_key(case.metaballs())
        for fit in scenes.TRAINING:
            same_state = balls == scenes.state_key(fit.metaballs())
            same_scene = case.scene.replace(**{"camera.width": 1, "camera.height": 1}) == \
                fit.scene.replace(**{"camera.width": 1, "camera.height": 1})
            assert not (same_state and same_scene), (case.name, fit.name)


def test_the_training_set_is_the_bench_fit_scenes(scenes):
    from cavis.bench.render import bench_scene, scene_state

    assert [c.name for c in scenes.TRAINING] == ["paper", "back-lit", "solid", "low-sun"]
    for case in scenes.TRAINING:
        w, h = scenes.FIT_SIZE[case.name]
        bench = bench_scene(case.name, quick=True).replace(**{"camera.width": w, "camera.height": h,
                                                               **scenes.REFERENCE})
        assert case.scene == bench
        assert scenes.state_key(case.metaballs()) == scenes.state_key(
            scene_state(bench, case.name.startswith("solid")))


def test_the_evaluation_set_covers_the_kinds_of_issue_30(scenes):
    ev = scenes.EVALUATION
    assert len(ev) >= 8
    assert set(scenes.KINDS) <= {c.kind for c in ev}
    by = {c.kind: c for c in ev}
    assert 0.85 <= by["back-lit"].scene.optics.g <= 0.9
    assert by["low-sun"].scene.sun.elevation <= 10.0
    assert by["dense"].scene.optics.kappa >= 20.0
    for kind in ("solid-front-lit", "solid-back-lit"):
        sc = by[kind].scene
        assert (sc.optics.kappa, sc.metaball.radius, sc.optics.g, sc.optics.albedo, sc.optics.phase) == \
            (1.5, 2.0, 0.6, 1.0, "henyey-greenstein")
    # front-lit: the sun behind the camera; back-lit: ahead of it
    from cavis.render.camera import EyeCamera
    from cavis.render.sun import light_direction

    for kind, sign in (("solid-front-lit", 1), ("solid-back-lit", -1)):
        sc = by[kind].scene
        travel = light_direction(sc.sun)  # the sunlight's direction of travel
        forward = EyeCamera.from_scene(sc.camera).forward
        assert sign * float(np.dot(travel, forward)) > 0.3, kind
    assert by["stratus"].state.kind == "slab" and by["stratus"].state.layers[1] - by["stratus"].state.layers[0] <= 3
    blob = by["cumulus-below"]
    assert blob.state.kind == "ball"
    assert blob.scene.camera.position[2] < blob.scene.lattice.origin[2]  # the camera under the cloud
    assert blob.scene.camera.focal_point[2] > blob.scene.camera.position[2] + 10.0  # looking up


def test_every_scene_renders_the_reference_settings(scenes):
    for case in scenes.CASES.values():
        sc = case.scene
        assert (sc.render.renderer, sc.optics.scattering, sc.render.max_order) == ("mitsuba", "multiple", None)
        assert (sc.camera.width, sc.camera.height) in ((80, 60), (100, 75), (40, 30))


def test_every_scene_has_a_stored_reference(references):
    assert [name for name, ref in references.items() if ref is None] == []


def test_the_references_stay_small(scenes):
    total = sum(p.stat().st_size for p in scenes.REFERENCES.glob("*.npz"))
    assert total < 5 * 2**20


@pytest.mark.parametrize("name", ["paper", "back-lit", "solid", "low-sun", "thin", "paper-step40", "low-sun-east",
                                  "back-lit-g085", "solid-front-g06", "solid-back-g06", "dense", "stratus",
                                  "cumulus-below"])
def test_a_stored_reference_is_what_it_says(scenes, references, name):
    from cavis.scene import scene_from_toml

    case, ref = scenes.CASES[name], references[name]
    assert ref is not None
    assert ref["key"] == case.key(), "the scene or state changed since the reference was rendered"
    h, w = case.scene.camera.height, case.scene.camera.width
    images = ref["images"]
    assert images.dtype == np.float32 and images.shape == (2, h, w, 3)
    assert ref["seeds"] == tuple(scenes.SEEDS) == (1, 2)
    assert np.all(np.isfinite(images)) and images.min() >= 0.0
    assert not np.array_equal(images[0], images[1])  # two independent estimates
    assert ref["spp"] > 0 and ref["spp"] % ref["chunk_spp"] == 0
    stored = scene_from_toml(ref["scene_toml"])
    assert stored.render.spp == ref["spp"]
    assert stored == case.scene.replace(**{"render.spp": ref["spp"]})
    noise = scenes.noise_of_mean(images[0], images[1])
    assert math.isclose(noise, ref["noise"], rel_tol=1e-9)
    assert ref["flagged"] == (noise > scenes.NOISE_GOAL)
    assert noise <= scenes.NOISE_GOAL or ref["flagged"]
    assert "off" in ref["roulette"] and ref["seconds"] > 0 and ref["cpu_seconds"] > 0
    assert json.loads(ref["state"])["kind"] == case.state.kind


def test_reading_the_references_renders_nothing(scenes, make_references, monkeypatch, capsys):
    import cavis.render.mitsuba as mitsuba

    class Refused:
        def __init__(self, *args, **kwargs):
            raise AssertionError("a stored reference was rendered again")

    monkeypatch.setattr(mitsuba, "MitsubaRenderer", Refused)
    for case in scenes.CASES.values():
        assert scenes.read_reference(case.name)["images"].shape[0] == 2
    assert make_references.main([]) == 0  # every scene stored: each is read and skipped
    out = capsys.readouterr().out
    assert out.count("not rendered") == len(scenes.CASES)
    assert "STALE" not in out


def test_a_missing_reference_reads_as_none(scenes, tmp_path):
    assert scenes.read_reference("paper", tmp_path) is None


def test_the_budget_is_water_filled(make_references):
    shares = make_references.water_fill({"a": 1.0, "b": 10.0, "c": 100.0, "d": 200.0}, 61.0)
    assert shares == {"a": 1.0, "b": 10.0, "c": 25.0, "d": 25.0}
    assert make_references.water_fill({"a": 1.0, "b": 2.0}, 100.0) == {"a": 1.0, "b": 2.0}


def test_the_results_were_made_from_the_stored_references(scenes, references):
    path = FOLDER / "results.json"
    results = json.loads(path.read_text(encoding="utf-8"))
    rows = {r["scene"]: r for r in results["rows"]}
    assert set(rows) == set(scenes.CASES)
    for name, row in rows.items():
        ref = references[name]
        assert row["set"] == scenes.CASES[name].set
        assert math.isclose(row["noise"], ref["noise"], rel_tol=1e-9) and row["spp"] == ref["spp"]
        for v in row["renderers"].values():
            assert math.isclose(v["corrected"], math.sqrt(max(v["raw"] ** 2 - row["noise"] ** 2, 0.0)),
                                rel_tol=1e-9, abs_tol=1e-12)


def test_a_killed_run_keeps_its_reference_every_four_chunks(scenes, make_references, monkeypatch, tmp_path):
    import cavis.render.mitsuba as mitsuba

    made = []

    class Noisy:  # Mitsuba's stand-in: a noisy image a chunk, the 15th one interrupted (a Ctrl-C)
        variant = "stand-in"

        def __init__(self, scene, seed):
            self.shape, self.seed = (scene.camera.height, scene.camera.width, 3), seed

        def render(self, balls):
            if len(made) == 14:
                raise KeyboardInterrupt
            made.append(np.random.default_rng(self.seed).uniform(0.5, 1.5, self.shape))
            return made[-1]

    monkeypatch.setattr(mitsuba, "MitsubaRenderer", Noisy)
    with pytest.raises(KeyboardInterrupt):  # the pilot (1 chunk a seed), then 6 more, then the kill
        make_references.main(["--names", "low-sun", "--folder", str(tmp_path), "--budget-cpu", "1e6"])
    ref = scenes.read_reference("low-sun", tmp_path)
    chunk = ref["spp"] // 4
    assert ref["spp"] == 4 * chunk and ref["flagged"]  # stored at 4 chunks a seed; the 3 after are lost
    seed1, seed2 = (np.mean(made[s:8:2], axis=0) for s in (0, 1))  # the chunks alternate seed 1, seed 2
    np.testing.assert_allclose(ref["images"][0], seed1, rtol=1e-6)
    np.testing.assert_allclose(ref["images"][1], seed2, rtol=1e-6)
