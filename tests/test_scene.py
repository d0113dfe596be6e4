"""Scene loading and validation: good files load, every bad value is named."""

import math

import pytest

from cavis.errors import CavisError
from cavis.scene import Scene, default_scene, load_scene, scene_from_dict, scene_to_dict


def test_default_scene_is_the_papers():
    s = default_scene()
    assert s.lattice.shape == (80, 80, 10)
    assert (s.camera.width, s.camera.height) == (400, 300)
    assert s.animation.duration == 15.0
    assert len(s.seeding.control) >= 1


def test_round_trip_through_plain_data():
    s = default_scene()
    assert scene_from_dict(scene_to_dict(s)) == s


def test_static_control_point_becomes_one_keyframe():
    s = scene_from_dict({"seeding": {"control": [{"position": [1, 2, 3], "p_hum": 0.5}]}})
    (cp,) = s.seeding.control
    assert len(cp.keyframes) == 1
    assert cp.keyframes[0].position == (1.0, 2.0, 3.0)
    assert cp.keyframes[0].p_hum == 0.5


def test_keyframes_are_sorted_by_step():
    kfs = [{"step": 10, "p_hum": 0.2}, {"step": 0, "p_hum": 0.1}]
    s = scene_from_dict({"seeding": {"control": [{"keyframes": kfs}]}})
    assert [kf.step for kf in s.seeding.control[0].keyframes] == [0.0, 10.0]


def test_empty_scene_is_the_papers():
    # a scene file starts from the paper's scene (issue 27): Scene() holds the neutral parts of one built in Python
    assert scene_from_dict({}) == default_scene()


@pytest.mark.parametrize(
    "data, words",
    [
        ({"lattice": {"shap": [1, 2, 3]}}, ["lattice", "unknown key", "shap"]),
        ({"latice": {}}, ["unknown key", "latice"]),
        ({"lattice": {"shape": [0, 4, 4]}}, ["lattice.shape", ">= 1"]),
        ({"lattice": {"shape": [-1, 4, 4]}}, ["lattice.shape"]),
        ({"lattice": {"shape": [4, 4]}}, ["lattice.shape", "3 values"]),
        ({"lattice": {"shape": [4.5, 4, 4]}}, ["integer"]),
        ({"lattice": {"boundary": "torus"}}, ["boundary", "torus"]),
        ({"lattice": {"t_ext": -1}}, ["t_ext"]),
        ({"lattice": {"spacing": math.nan}}, ["lattice.spacing", "finite"]),
        ({"optics": {"kappa": math.inf}}, ["optics.kappa", "finite"]),
        ({"optics": {"kappa": "much"}}, ["optics.kappa", "number"]),
        ({"optics": {"g": 1.0}}, ["optics.g"]),
        ({"seeding": {"background": [0, 1.5, 0]}}, ["seeding.background[1]", "[0, 1]"]),
        ({"seeding": {"control": [{"p_act": -0.1}]}}, ["p_act", "[0, 1]"]),
        ({"seeding": {"control": [{"p_hum": math.nan}]}}, ["p_hum", "finite"]),
        ({"seeding": {"control": [{"radius": 0}]}}, ["radius"]),
        ({"seeding": {"control": [{"color": 1}]}}, ["unknown key", "color"]),
        ({"camera": {"position": [0, 0, 0], "focal_point": [0, 0, 0]}}, ["coincide"]),
        ({"camera": {"up": [0, 1, 0], "position": [0, 0, 0], "focal_point": [0, 5, 0]}}, ["parallel"]),
        ({"camera": {"width": 0}}, ["image size"]),
        ({"render": {"sun_pass": "fast"}}, ["sun_pass", "fast"]),
        ({"render": {"framebuffer": "float16"}}, ["framebuffer"]),
        ({"animation": {"fps": 0}}, ["animation.fps"]),
        ({"sun": {"elevation": 120}}, ["sun.elevation"]),
        ({"lattice": 3}, ["lattice", "table"]),
        ({"render": {"self_shadow": 1}}, ["render.self_shadow", "true or false"]),
        ({"optics": {"sky_light": "yes"}}, ["optics.sky_light", "true or false"]),
    ],
)
def test_bad_values_are_named(data, words):
    with pytest.raises(CavisError) as err:
        scene_from_dict(data)
    message = str(err.value)
    assert "\n" not in message
    for word in words:
        assert word in message


def test_python_built_scene_is_validated_too():
    with pytest.raises(CavisError, match="optics.kappa"):
        default_scene().replace(**{"optics.kappa": float("nan")})


def test_load_scene_errors(tmp_path):
    with pytest.raises(CavisError, match="cannot read"):
        load_scene(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[lattice\nshape = 3")
    with pytest.raises(CavisError, match="not valid TOML"):
        load_scene(bad)


def test_each_name_list_has_one_home_that_validation_and_the_cli_read():
    """The scene accepts exactly the names the implementing modules define, and says them when refusing."""
    import pytest as _pytest

    from cavis.automaton.rules import BOUNDARIES
    from cavis.cli import build_parser
    from cavis.errors import CavisError
    from cavis.render import RENDERERS
    from cavis.render._vtk.framebuffer import FRAMEBUFFERS
    from cavis.render.background import BACKGROUNDS
    from cavis.render.optics import PHASES
    from cavis.render.sunpass import SUN_PASSES, SUN_READS
    from cavis.scene import default_scene

    homes = {"lattice.boundary": BOUNDARIES, "render.renderer": tuple(RENDERERS), "render.framebuffer": FRAMEBUFFERS,
             "background.kind": BACKGROUNDS, "optics.phase": PHASES, "render.sun_pass": SUN_PASSES,
             "render.sun_read": SUN_READS}
    base = default_scene()
    for key, names in homes.items():
        for name in names:
            extra = {"render.renderer": "vtk"} if key == "render.framebuffer" and name == "uint8" else {}
            base.replace(**{key: name, **extra})  # accepted
        with _pytest.raises(CavisError, match=", ".join(names)):
            base.replace(**{key: "no-such-name"})
    render = next(a for a in build_parser()._actions if isinstance(getattr(a, "choices", None), dict)).choices["render"]
    choices = {a.dest: tuple(a.choices) for a in render._actions if a.choices}
    assert choices["renderer"] == tuple(RENDERERS) and choices["sun_pass"] == SUN_PASSES


# --------------------------------------------------------------------------
# TOML text: the scene stored in a run file
# --------------------------------------------------------------------------
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cavis.scene import scene_from_toml, scene_to_toml  # noqa: E402


def test_toml_round_trip_of_the_shipped_scenes():
    from pathlib import Path

    example = load_scene(Path(__file__).resolve().parents[1] / "examples" / "scene.toml")
    for s in (default_scene(), example, Scene(), default_scene().replace(**{"seeding.seed": None})):
        text = scene_to_toml(s)
        assert scene_from_toml(text) == s
        assert "shape = [" in text and "\n    " not in text  # arrays of numbers on one line


def _floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


_prob = _floats(0.0, 1.0)
_position = st.tuples(_floats(-1e3, 1e3), _floats(-1e3, 1e3), _floats(-1e3, 1e3))
_keyframe = st.fixed_dictionaries(
    {"step": _floats(0.0, 1e4), "position": _position, "p_hum": _prob, "p_act": _prob, "p_ext": _prob},
    optional={"radius": st.one_of(st.none(), _floats(1e-3, 1e4))},
)


@st.composite
def _scene_data(draw):
    from cavis.automaton.rules import BOUNDARIES
    from cavis.render.optics import PHASES

    spacing = draw(_floats(1e-2, 100.0))
    return {
        "lattice": {"shape": draw(st.lists(st.integers(1, 40), min_size=3, max_size=3)), "spacing": spacing,
                    "origin": draw(_position), "t_ext": draw(st.integers(0, 20)),
                    "boundary": draw(st.sampled_from(BOUNDARIES))},
        "seeding": {"seed": draw(st.one_of(st.just("none"), st.integers(0, 2**63 - 1))),
                    "background": draw(st.tuples(_prob, _prob, _prob)),
                    "control": draw(st.lists(st.one_of(_keyframe, st.fixed_dictionaries(
                        {"keyframes": st.lists(_keyframe, min_size=1, max_size=3)})), max_size=3))},
        "metaball": {"radius": spacing * draw(_floats(1e-2, 64.0))},
        "optics": {"kappa": draw(_floats(0.0, 1e3)), "albedo": draw(_prob), "phase": draw(st.sampled_from(PHASES)),
                   "g": draw(_floats(-0.99, 0.99)), "sky_light": draw(st.booleans())},
        "sun": {"elevation": draw(_floats(0.0, 90.0)), "color": draw(st.one_of(st.just("none"), st.tuples(
            _floats(0.0, 10.0), _floats(0.0, 10.0), _floats(0.0, 10.0))))},
        "camera": {"fov": draw(_floats(1.0, 179.0)), "width": draw(st.integers(1, 2000))},
        "render": {"levels": draw(st.one_of(st.just("none"), st.integers(1, 64))),
                   "self_shadow": draw(st.booleans()), "exposure": draw(_floats(1e-3, 1e3))},
        "animation": {"steps_per_second": draw(_floats(0.1, 100.0)), "warmup_steps": draw(st.integers(0, 1000))},
    }


@settings(max_examples=60, deadline=None)
@given(_scene_data())
def test_toml_round_trip_of_any_scene(data):
    s = scene_from_dict(data)
    assert scene_from_toml(scene_to_toml(s)) == s


def test_toml_errors_are_one_line_and_name_the_source():
    with pytest.raises(CavisError, match=r"^run 'r.nc': attribute 'scene' is not valid TOML: .*line 1"):
        scene_from_toml("[lattice\n", where="run 'r.nc': attribute 'scene'")
    with pytest.raises(CavisError, match="lattice.shape"):
        scene_from_toml("[lattice]\nshape = [0, 1, 1]\n")
    with pytest.raises(CavisError, match="not text"):
        scene_from_toml(b"[lattice]")
    with pytest.raises(CavisError, match=r"seeding.seed: must be <= 9223372036854775807"):
        scene_from_toml("[seeding]\nseed = 9223372036854775808\n")
