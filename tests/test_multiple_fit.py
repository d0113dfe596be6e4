"""``benchmarks/multiple/fit.py``: the fit of the fast multiple scattering's constants (issues 29 and 30).

The fit must read the training set's references and no other, its objective
must be the documented one (the largest noise-corrected relative RMSE), its
search must return the best point of its grid and the same one every time,
and each constant it sets must reach the renders and be restored after.
The scenes are the smallest training scene's (low-sun, 100 x 75, drawn by
``auto``'s billboards); the first render opens the OpenGL context.
"""

import json
import math

import numpy as np
import pytest
from benchmark_scripts import FOLDER, load_script

from cavis.gl import available_backends

SCENE = "low-sun"
#: auto draws the training scenes with OpenGL (billboards or the march)
needs_gl = pytest.mark.skipif(not available_backends(), reason="no OpenGL library")


@pytest.fixture(scope="module")
def fit():
    load_script("scenes")
    return load_script("fit")


@pytest.fixture(scope="module")
def data(fit):
    return fit.load([SCENE])


@pytest.fixture(scope="module")
def image(fit, data):
    """The scene's image with cavis's constants."""
    return fit.render(data[0].case, data[0].balls)


def _quiet(line):
    pass


@pytest.mark.gl
@needs_gl
def test_the_fit_reads_only_the_training_references(fit, monkeypatch, tmp_path):
    read = []
    real = fit.scenes.read_reference

    def recording(name, folder=fit.scenes.REFERENCES):
        read.append(name)
        return real(name, folder)

    monkeypatch.setattr(fit.scenes, "read_reference", recording)
    training = {c.name for c in fit.scenes.TRAINING}
    assert set(fit.TRAINING_NAMES) == training == {"paper", "back-lit", "solid", "low-sun"}
    assert set(fit.training_references(fit.TRAINING_NAMES)) == training
    for case in fit.scenes.EVALUATION:
        with pytest.raises(ValueError, match="not a training scene"):
            fit.training_references([case.name])
    assert fit.main(["--quick", "--params", "ISOTROPY", "--scenes", SCENE, "--no-bound",
                     "--out", str(tmp_path)]) == 0
    assert read and set(read) <= training
    assert not set(read) & {c.name for c in fit.scenes.EVALUATION}
    out = json.loads((tmp_path / "fit_results.json").read_text(encoding="utf-8"))
    assert out["scenes"] == [SCENE] and set(out["optimum"]["errors"]) == {SCENE}
    assert "Training scenes" in (tmp_path / "fit_results.md").read_text(encoding="utf-8")
    # what the run chose is the best value it tried
    (coordinate,) = out["coordinates"]
    best = min(coordinate["tried"], key=lambda t: fit.rank(t["largest"], t["mean"]))
    assert coordinate["chosen"] == out["optimum"]["values"]["ISOTROPY"] == best["value"]


@pytest.mark.gl
@needs_gl
def test_the_objective_is_the_largest_noise_corrected_relative_rmse(fit, data):
    from cavis.render import make_renderer, setcache

    case = fit.scenes.CASES[SCENE]
    with np.load(FOLDER / "references" / f"{SCENE}.npz") as z:
        a, b = z["images"].astype(np.float64)
    reference = (a + b) / 2
    setcache.clear()
    with make_renderer(case.scene.replace(**{"render.renderer": "auto", "optics.scattering": "multiple"})) as r:
        image = np.asarray(r.render(case.metaballs()), dtype=np.float64)

    def rel(x, y):
        return math.sqrt(np.mean((x - y) ** 2)) / math.sqrt(np.mean(y**2))

    raw = rel(image, reference)
    noise = rel(a, b) / 2
    errors = fit.scene_errors(data, {})
    assert errors[SCENE]["raw"] == pytest.approx(raw, rel=1e-9)
    assert errors[SCENE]["corrected"] == pytest.approx(math.sqrt(raw**2 - noise**2), rel=1e-6)
    # over scenes: the largest, then the mean; maxima that round to one multiple of TIE tie, the mean decides
    assert fit.objective({"x": {"corrected": 0.1}, "y": {"corrected": 0.3}}) == (0.3, pytest.approx(0.2))
    tie = fit.TIE
    assert fit.rank(0.3 + 0.1 * tie, 0.5) > fit.rank(0.3 + 0.3 * tie, 0.4)
    assert fit.rank(0.3, 0.9) < fit.rank(0.3 + 2 * tie, 0.1)


@pytest.mark.gl
@needs_gl
def test_a_search_returns_its_grids_lowest_objective_and_the_same_twice(fit, data):
    start = fit.current()
    grids = {"BLEND": tuple(start["BLEND"] * f for f in (0.5, 1.0, 2.0))}  # a grid must hold the start value
    first = fit.search(data, grids, start, sweeps=1, bound=False, log=_quiet)
    again = fit.search(data, grids, start, sweeps=1, bound=False, log=_quiet)
    objectives = {v: fit.objective(fit.scene_errors(data, {"BLEND": v})) for v in grids["BLEND"]}
    best = min(objectives, key=lambda v: fit.rank(*objectives[v]))
    assert first["optimum"]["values"] == {**start, "BLEND": best}
    assert (first["optimum"]["largest"], first["optimum"]["mean"]) == objectives[best]
    assert [(e["value"], e["largest"], e["mean"]) for e in first["evaluations"]] == \
        [(e["value"], e["largest"], e["mean"]) for e in again["evaluations"]]
    assert first["optimum"] == again["optimum"] and first["moves"] == again["moves"]
    assert len(first["evaluations"]) == 3  # the start point is not rendered twice
    assert fit.current() == start
    with pytest.raises(ValueError, match="does not hold the start value"):
        fit.search(data, {"BLEND": (1.0, 2.0)}, start, log=_quiet)


def test_the_quick_grid_is_the_start_value_and_its_neighbors(fit):
    p = fit.BY_NAME["BLEND"]
    i = p.grid.index(8.0)
    assert fit.quick_grid(p, 8.0) == p.grid[i - 1:i + 2]
    assert fit.quick_grid(p, p.grid[0]) == p.grid[:2]
    for p in fit.PARAMETERS:
        assert p.value() in p.grid  # every search starts from cavis's constants


@pytest.mark.gl
@needs_gl
@pytest.mark.parametrize("name", ["OCTAVES.a", "OCTAVES.b", "OCTAVES.n", "SKY_OCTAVES.a", "SKY_OCTAVES.b",
                                  "SKY_OCTAVES.n", "SIZE_RADIUS", "BLEND", "ISOTROPY", "PHASE_POWER", "BOUNDARY",
                                  "LEAK", "CELL_DEPTH", "EDGE"])
def test_an_injected_constant_changes_the_render_and_is_restored(fit, data, image, name):
    t = data[0]
    before = fit.current()
    p = fit.BY_NAME[name]
    other = next(v for v in reversed(p.grid) if v != p.value())
    with fit.injected({name: other}):
        assert p.value() == other
        assert {k: v for k, v in fit.current().items() if k != name} == {k: v for k, v in before.items() if k != name}
        changed = fit.render(t.case, t.balls)
    assert not np.allclose(changed, image, rtol=1e-3, atol=0.0)
    assert fit.current() == before
    assert np.array_equal(fit.render(t.case, t.balls), image)  # and no cache kept the injected value's fields


def test_an_injection_is_undone_when_its_block_raises(fit):
    before = fit.current()
    with pytest.raises(RuntimeError), fit.injected({"OCTAVES.b": 0.7, "OCTAVES.n": 2, "LEAK": 1.4}):
        assert fit.current()["OCTAVES.n"] == 2 and fit.current()["OCTAVES.b"] == 0.7
        raise RuntimeError
    assert fit.current() == before
