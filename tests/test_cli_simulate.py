"""``cavis simulate``: round trips, series, and every bad input (one line, exit 2, no file)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cavis.automaton import load_series, load_state, save_state
from cavis.cli import main

from automaton import reference
from automaton.states import random_state

SCENE = """
[lattice]
shape = [24, 20, 6]
t_ext = 2
boundary = "periodic-xy"
[seeding]
seed = 3
background = [0.0, 0.0, 0.0]
[[seeding.control]]
[[seeding.control.keyframes]]
step = 0
position = [6.0, 6.0, 1.0]
radius = 8.0
p_hum = 0.3
p_act = 0.02
p_ext = 0.01
[[seeding.control.keyframes]]
step = 10
position = [18.0, 14.0, 2.0]
radius = 8.0
p_hum = 0.2
p_act = 0.02
p_ext = 0.02
"""


def _run(capsys, *argv):
    code = main(["simulate", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def _state_file(path, shape=(9, 7, 4), seed=0, **change):
    state = random_state(np.random.default_rng(seed), shape, 3, reachable=True)
    state.update(change)
    np.savez(path, **{k: v for k, v in state.items() if v is not None})
    return state


def test_init_round_trip_matches_the_reference(tmp_path, capsys):
    start = _state_file(tmp_path / "in.npz")
    code, out, err = _run(capsys, "--init", tmp_path / "in.npz", "--steps", 6, "--t-ext", 3,
                          "--boundary", "periodic-xy", "--out", tmp_path / "out.npz")  # fmt: skip
    assert code == 0 and err == "" and "6 steps" in out
    want = reference.run(dict(start, age=np.minimum(start["age"], 3)), 6, 3, "periodic-xy")
    got = load_state(tmp_path / "out.npz")
    for key in want:
        np.testing.assert_array_equal(got[key], want[key])


def test_scene_with_series(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SCENE)
    args = ["--scene", tmp_path / "s.toml", "--steps", 12, "--save-every", 5]
    assert _run(capsys, *args, "--out", tmp_path / "a.npz")[0] == 0
    assert _run(capsys, *args, "--out", tmp_path / "b.npz")[0] == 0
    steps, states = load_series(tmp_path / "a.series.npz")
    assert steps.tolist() == [0, 5, 10]
    a, b = load_state(tmp_path / "a.npz"), load_state(tmp_path / "b.npz")
    for key in a:  # one scene and seed, the same states
        np.testing.assert_array_equal(a[key], b[key])
    assert states[-1]["cld"].any() and a["cld"].shape == (24, 20, 6)
    # a different seed gives other clouds
    assert _run(capsys, *args, "--seed", 99, "--out", tmp_path / "c.npz")[0] == 0
    assert (load_state(tmp_path / "c.npz")["hum"] != a["hum"]).any()


def test_default_scene(tmp_path, capsys):
    code, out, _ = _run(capsys, "--steps", 3, "--out", tmp_path / "d.npz")
    assert code == 0 and "80x80x10" in out
    assert load_state(tmp_path / "d.npz")["hum"].shape == (80, 80, 10)


BAD_SCENES = {
    "unknown key": ("[lattice]\nshape = [4, 4, 4]\ncolor = 1\n", "unknown key 'color'"),
    "zero size": ("[lattice]\nshape = [4, 0, 4]\n", ">= 1"),
    "probability": ("[seeding]\nbackground = [0.0, 1.5, 0.0]\n", r"\[0, 1\]"),
    "nan": ("[seeding]\nbackground = [0.0, nan, 0.0]\n", "finite"),
    "boundary": ('[lattice]\nboundary = "torus"\n', "unknown boundary"),
    "too large": ("[lattice]\nshape = [100000, 100000, 1000]\n", "needs about .* available"),
}


def _expect_refusal(capsys, tmp_path, *argv, match):
    out = tmp_path / "out.npz"
    before = set(tmp_path.iterdir())
    code, stdout, err = _run(capsys, *argv, "--out", out)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cavis: error:"), err
    import re

    assert re.search(match, lines[0]), lines[0]
    assert set(tmp_path.iterdir()) == before  # no output, no temporary


@pytest.mark.parametrize("name", BAD_SCENES)
def test_bad_scenes(tmp_path, capsys, name):
    text, match = BAD_SCENES[name]
    (tmp_path / "s.toml").write_text(text)
    _expect_refusal(capsys, tmp_path, "--scene", tmp_path / "s.toml", "--steps", 2, match=match)


BAD_STATES = {
    "missing key": ({"ext": None}, "missing key 'ext'"),
    "mistyped key": ({"humm": np.zeros((9, 7, 4), bool)}, "unknown key 'humm'"),
    "shapes differ": ({"cld": np.zeros((9, 7, 3), bool)}, "one shape"),
    "not boolean": ({"act": np.zeros((9, 7, 4), np.int8)}, "boolean"),
    "negative age": ({"age": -np.ones((9, 7, 4), int)}, ">= 0"),
}


@pytest.mark.parametrize("name", BAD_STATES)
def test_bad_states(tmp_path, capsys, name):
    change, match = BAD_STATES[name]
    _state_file(tmp_path / "in.npz", **change)
    _expect_refusal(capsys, tmp_path, "--init", tmp_path / "in.npz", "--steps", 2, match=match)


def test_zero_size_state(tmp_path, capsys):
    z = np.zeros((3, 0, 2), bool)
    np.savez(tmp_path / "in.npz", hum=z, act=z, cld=z, ext=z)
    _expect_refusal(capsys, tmp_path, "--init", tmp_path / "in.npz", "--steps", 1, match="sizes must be >= 1")


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--steps", -1], "--steps must be >= 0"),
        (["--steps", "many"], "--steps must be an integer"),
        ([], "--steps N is required"),
        (["--steps", 1, "--boundary", "torus"], "unknown boundary 'torus'"),
        (["--steps", 1, "--t-ext", -2], "--t-ext must be >= 0"),
        (["--steps", 1, "--save-every", 0], "--save-every must be >= 1"),
        (["--steps", 1, "--init", "nowhere.npz"], "no such file"),
        (["--steps", 1, "--scene", "nowhere.toml"], "cannot read scene"),
    ],
)
def test_bad_options(tmp_path, capsys, argv, match):
    _expect_refusal(capsys, tmp_path, *argv, match=match)


def test_init_and_scene_shapes_must_agree(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SCENE)
    _state_file(tmp_path / "in.npz")
    _expect_refusal(capsys, tmp_path, "--init", tmp_path / "in.npz", "--scene", tmp_path / "s.toml",
                    "--steps", 1, match="lattice.shape")  # fmt: skip


def test_console_script(tmp_path):
    start = random_state(np.random.default_rng(1), (66, 5, 3), 0)
    save_state(tmp_path / "in.npz", start)
    cavis = Path(sys.executable).with_name("cavis")
    done = subprocess.run(
        [str(cavis), "simulate", "--init", str(tmp_path / "in.npz"), "--steps", "4", "--out", str(tmp_path / "out.npz")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    want = reference.run(dict(start, age=np.zeros((66, 5, 3), int)), 4)
    got = load_state(tmp_path / "out.npz")
    for key in ("hum", "act", "cld", "ext"):
        np.testing.assert_array_equal(got[key], want[key])
    bad = subprocess.run([str(cavis), "simulate", "--steps", "x", "--out", str(tmp_path / "o.npz")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
