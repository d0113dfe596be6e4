"""The CloudAutomaton API: defaults from a scene, overrides, states, bad arguments."""

from __future__ import annotations

import numpy as np
import pytest

import cavis
from cavis.automaton import CloudAutomaton, estimate_bytes
from cavis.errors import CavisError
from cavis.scene import default_scene


def test_scene_gives_the_defaults_and_arguments_override_them():
    scene = default_scene()
    ca = cavis.CloudAutomaton(scene=scene)
    assert ca.shape == tuple(scene.lattice.shape) and ca.t_ext == scene.lattice.t_ext
    assert ca.boundary == scene.lattice.boundary and ca.t == 0
    assert ca.state()["hum"].any()  # seeded once at the start
    other = CloudAutomaton((10, 12, 4), t_ext=0, boundary="zero", seed=9, scene=scene)
    assert other.shape == (10, 12, 4) and other.t_ext == 0 and other.boundary == "zero"


def test_without_a_scene_nothing_is_seeded():
    ca = CloudAutomaton((20, 20, 5), t_ext=3, boundary="periodic-xy")
    ca.step(4)
    assert ca.t == 4
    s = ca.state()
    assert not any(s[k].any() for k in ("hum", "act", "cld", "ext")) and s["age"].dtype == np.uint16


def test_ages_above_t_ext_are_held_at_t_ext():
    shape = (3, 3, 3)
    z = np.zeros(shape, bool)
    ca = CloudAutomaton(shape, t_ext=2)
    ca.set_state(hum=z, act=z, cld=~z, ext=z, age=np.full(shape, 9))
    assert (ca.state()["age"] == 2).all()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"shape": (0, 4, 4)}, "sizes >= 1"),
        ({"shape": (4, 4)}, "three sizes"),
        ({"shape": (4, 4, 4), "t_ext": -1}, "t_ext"),
        ({"shape": (4, 4, 4), "t_ext": 1.5}, "t_ext"),
        ({"shape": (4, 4, 4), "boundary": "torus"}, "unknown boundary"),
        ({}, "shape or a scene"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(CavisError, match=message):
        CloudAutomaton(**kwargs)


def test_set_state_refuses_bad_arrays():
    ca = CloudAutomaton((4, 4, 4))
    z = np.zeros((4, 4, 4), bool)
    with pytest.raises(CavisError, match="'act' has shape"):
        ca.set_state(hum=z, act=np.zeros((4, 4, 3), bool), cld=z, ext=z)
    with pytest.raises(CavisError, match="boolean"):
        ca.set_state(hum=z.astype(int), act=z, cld=z, ext=z)
    with pytest.raises(CavisError, match="'age' must be >= 0"):
        ca.set_state(hum=z, act=z, cld=z, ext=z, age=-np.ones((4, 4, 4), int))
    with pytest.raises(CavisError, match="steps"):
        ca.step(-1)


def test_memory_estimate_grows_with_the_lattice():
    small, big = estimate_bytes((80, 80, 10)), estimate_bytes((800, 800, 100))
    assert 6 * 80 * 80 * 10 < small < big and big > 500 * small


def test_example_scene_has_moving_points_and_makes_clouds():
    from pathlib import Path

    from cavis.scene import load_scene

    scene = load_scene(Path(__file__).parents[2] / "examples" / "scene.toml")
    assert any(len(cp.keyframes) > 1 for cp in scene.seeding.control)
    ca = CloudAutomaton(scene=scene)
    ca.step(25)
    assert 0.02 < ca.state()["cld"].any(axis=2).mean() < 0.6


def test_the_effective_scene_and_seed():
    scene = default_scene()
    assert CloudAutomaton(scene=scene).scene == scene  # nothing overridden: the scene itself
    other = CloudAutomaton(scene=scene, shape=(10, 12, 4), t_ext=1, seed=9)
    lat = other.scene.lattice
    assert (lat.shape, lat.t_ext, lat.boundary, lat.origin) == ((10, 12, 4), 1, "periodic-xy", scene.lattice.origin)
    assert other.scene.seeding.seed == other.seed == 9 and other.scene.seeding.control == scene.seeding.control
    plain = CloudAutomaton((5, 6, 7))
    assert isinstance(plain.seed, int) and 0 <= plain.seed < 2**63
    assert plain.scene.seeding.control == () and plain.scene.seeding.background == (0.0, 0.0, 0.0)
    assert CloudAutomaton((5, 6, 7)).seed != plain.seed  # fresh entropy each time


@pytest.mark.parametrize("seed", [-1, 2**63, 1.5, "7"])
def test_bad_seeds(seed):
    with pytest.raises(CavisError, match="seed: must be in"):
        CloudAutomaton((4, 4, 4), seed=seed)
