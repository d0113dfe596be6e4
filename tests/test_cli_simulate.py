"""``cavis simulate``: round trips, series, and every bad input (one line, exit 2, no file)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cavis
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


# --------------------------------------------------------------------------
# run files (--out RUN.nc)
# --------------------------------------------------------------------------
RUN_SCENE = SCENE.replace('boundary = "periodic-xy"', 'boundary = "periodic-xy"\nspacing = 0.5\norigin = [2.0, -1.0, 4.0]') + """
[animation]
steps_per_second = 3.0
"""


def test_run_file_opens_in_plain_xarray_with_the_scenes_coordinates(tmp_path, capsys, states_at):
    import xarray as xr

    from cavis.scene import load_scene, scene_from_toml

    (tmp_path / "s.toml").write_text(RUN_SCENE)
    code, out, err = _run(capsys, "--scene", tmp_path / "s.toml", "--steps", 12, "--save-every", 5,
                          "--out", tmp_path / "run.nc")  # fmt: skip
    assert code == 0 and err == "" and out.count("\n") == 1 and f"wrote 4 states to {tmp_path / 'run.nc'}" in out
    scene = load_scene(tmp_path / "s.toml")
    lat = scene.lattice
    want = states_at(scene, [0, 5, 10, 12])
    with xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf") as ds:
        assert dict(ds.sizes) == {"step": 4, "z": 6, "y": 20, "x": 24}
        assert ds["step"].values.tolist() == [0, 5, 10, 12]
        assert ds["time"].dtype.kind == "M"  # a CF time: plain xarray decodes it to datetimes
        seconds = (ds["time"].values - np.datetime64("2000-01-01")) / np.timedelta64(1, "s")
        np.testing.assert_allclose(seconds, ds["step"].values / 3.0, rtol=0, atol=1e-9)  # to the nanosecond
        for name, i in (("x", 0), ("y", 1), ("z", 2)):
            np.testing.assert_array_equal(ds[name].values, lat.origin[i] + lat.spacing * np.arange(lat.shape[i]))
        for k, t in enumerate([0, 5, 10, 12]):
            for name in ("hum", "act", "cld", "ext", "age"):
                np.testing.assert_array_equal(ds[name].values[k].transpose(2, 1, 0), want[t][name])
        assert scene_from_toml(ds.attrs["scene"]) == scene
        assert ds.attrs["seed"] == 3 and ds.attrs["initial_state"] == "seeded from the scene"
        assert ds.attrs["history"] == (f"cavis simulate --scene {tmp_path / 's.toml'} --steps 12 --save-every 5 "
                                       f"--out {tmp_path / 'run.nc'}")
        assert ds["cld"].values[-1].any()


def test_run_file_without_save_every_keeps_every_step_and_repeats(tmp_path, capsys):
    from cavis.run import open_run

    (tmp_path / "s.toml").write_text(RUN_SCENE)
    for name in ("a", "b"):
        assert _run(capsys, "--scene", tmp_path / "s.toml", "--steps", 7, "--out", tmp_path / f"{name}.nc")[0] == 0
    assert _run(capsys, "--scene", tmp_path / "s.toml", "--steps", 7, "--seed", 4, "--out", tmp_path / "c.nc")[0] == 0
    a, b, c = (open_run(tmp_path / f"{n}.nc").load() for n in "abc")
    assert a["step"].values.tolist() == list(range(8)) and a.attrs["save_every"] == 1  # what tracking needs
    import xarray as xr

    assert a.attrs.pop("history") != b.attrs.pop("history")  # the command lines name other files
    xr.testing.assert_identical(a, b)
    assert c.attrs["seed"] == 4 and not a["hum"].equals(c["hum"])


def test_run_file_from_an_init_state(tmp_path, capsys):
    from cavis.run import open_run, state_at

    start = _state_file(tmp_path / "in.npz")
    code, out, _ = _run(capsys, "--init", tmp_path / "in.npz", "--steps", 6, "--t-ext", 3, "--save-every", 3,
                        "--boundary", "periodic-xy", "--out", tmp_path / "r.nc")  # fmt: skip
    assert code == 0 and "wrote 3 states" in out
    clamped = dict(start, age=np.minimum(start["age"], 3))
    with open_run(tmp_path / "r.nc") as ds:
        assert ds["step"].values.tolist() == [0, 3, 6]
        assert ds.attrs["initial_state"] == f"the state file {str(tmp_path / 'in.npz')!r}"
        from cavis.automaton import CloudAutomaton

        ca = CloudAutomaton((9, 7, 4), t_ext=3, boundary="periodic-xy")
        ca.set_state(**start)
        for t in (0, 3, 6):
            want = ca.state() if t == 0 else reference.run(clamped, t, 3, "periodic-xy")
            got = state_at(ds, t)
            for key in want:
                np.testing.assert_array_equal(got[key], want[key])


def test_run_file_memory_check_counts_its_states_as_built_in_memory(tmp_path, capsys, monkeypatch):
    from cavis.automaton import estimate_bytes
    from cavis.cli import simulate

    (tmp_path / "s.toml").write_text(RUN_SCENE)
    per_state = 6 * 24 * 20 * 6  # uncompressed: four uint8 flags and a uint16 age a cell
    # room for the automaton, its probability field and 30 states of the run file (built in memory), not for 301
    room = estimate_bytes((24, 20, 6), 2) + 48 * 24 * 20 * 6 + 30 * per_state
    monkeypatch.setattr(simulate, "available_memory", lambda: room)
    args = ["--scene", tmp_path / "s.toml", "--save-every", 1]
    code, _, err = _run(capsys, *args, "--steps", 300, "--out", tmp_path / "r.nc")
    assert code == 2 and err.startswith("cavis: error: lattice 24x20x6 needs about") and err.count("\n") == 1, err
    assert not (tmp_path / "r.nc").exists()
    code, out, _ = _run(capsys, *args, "--steps", 28, "--out", tmp_path / "r.nc")
    assert code == 0 and "wrote 29 states" in out


@pytest.mark.parametrize("argv, match", [
    (["--steps", 2, "--save-every", 1, "--series", "s.npz"], "--series is for an .npz --out"),
    (["--steps", 2, "--seed", 2**63], "--seed: must be in \\[0, 9223372036854775807\\]"),
])
def test_run_file_bad_options(tmp_path, capsys, argv, match):
    import re

    before = set(tmp_path.iterdir())
    code, _, err = _run(capsys, *argv, "--out", tmp_path / "r.nc")
    assert code == 2 and len(err.strip().splitlines()) == 1 and re.search(match, err), err
    assert set(tmp_path.iterdir()) == before


def test_out_suffix_must_be_npz_or_nc(tmp_path, capsys):
    code, _, err = _run(capsys, "--steps", 1, "--out", tmp_path / "r.h5")
    assert code == 2 and "must end in .npz or .nc" in err and not list(tmp_path.iterdir())


def test_a_run_too_large_for_every_step_keeps_fewer_and_says_so(tmp_path, monkeypatch, capsys):
    from cavis.cli import simulate
    from cavis.run import open_run

    (tmp_path / "s.toml").write_text(RUN_SCENE)
    shape = cavis.load_scene(tmp_path / "s.toml").lattice.shape
    per_state = simulate.run_state_bytes(shape)
    assert per_state == 6 * int(np.prod(shape))  # four uint8 flags and a uint16 age a cell
    room = 3 * per_state  # half of it holds 3 states: every step (41) no, every 16th (4) no, every 32nd (3) yes
    monkeypatch.setattr(simulate, "available_memory", lambda: 2 * room)
    monkeypatch.setattr(simulate, "_check_memory", lambda *a, **k: None)  # the automaton's own share aside
    code, out, err = _run(capsys, "--scene", tmp_path / "s.toml", "--steps", 40, "--out", tmp_path / "r.nc")
    assert code == 0, err
    assert err.strip().splitlines() == [
        f"cavis: warning: saving the state every 32 steps (--save-every 32): the run file of every step could need up to "
        f"{41 * per_state / 2**30:.3g} GiB of memory, more than half the {2 * room / 2**30:.3g} GiB available"]
    with open_run(tmp_path / "r.nc") as ds:
        assert ds["step"].values.tolist() == [0, 32, 40] and ds.attrs["save_every"] == 32

