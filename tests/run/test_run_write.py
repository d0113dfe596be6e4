"""Run files as written: layout, values, reproducibility, memory, and no file from a failed run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import tracemalloc

import numpy as np
import pytest
import xarray as xr

from cavis.automaton import CloudAutomaton
from cavis.errors import CavisError
from cavis.run import RunWriter, saved_steps, scene_of, write_run
from cavis.run import schema
from cavis.scene import scene_from_toml, scene_from_dict

BITS = ("hum", "act", "cld", "ext")


def small_scene(seed=3, shape=(24, 20, 6)):
    """A scene with moving seeding, an odd geometry and time line (every coordinate is checked)."""
    return scene_from_dict({
        "lattice": {"shape": list(shape), "spacing": 0.5, "origin": [1.0, -2.0, 3.0], "t_ext": 2,
                    "boundary": "periodic-xy"},
        "seeding": {"seed": seed, "control": [{"keyframes": [
            {"step": 0, "position": [4.0, 3.0, 3.5], "radius": 5.0, "p_hum": 0.3, "p_act": 0.02, "p_ext": 0.01},
            {"step": 10, "position": [9.0, 6.0, 4.0], "radius": 5.0, "p_hum": 0.2, "p_act": 0.02, "p_ext": 0.02},
        ]}]},
        "animation": {"steps_per_second": 2.5},
    })


@pytest.mark.parametrize("start, steps, every, want", [
    (0, 12, 5, [0, 5, 10, 12]), (0, 10, 5, [0, 5, 10]), (0, 0, 3, [0]), (0, 7, None, [0, 7]),
    (0, 0, None, [0]), (4, 3, 1, [4, 5, 6, 7]), (0, 3, 10, [0, 3]),
])
def test_saved_steps(start, steps, every, want):
    assert saved_steps(start, steps, every) == want


def test_the_file_holds_the_states_on_the_scenes_coordinates(tmp_path, states_at):
    scene = small_scene()
    ca = CloudAutomaton(scene=scene)
    last = write_run(tmp_path / "r.nc", ca, 12, every=5)
    want = states_at(scene, [0, 5, 10, 12])
    with xr.open_dataset(tmp_path / "r.nc", engine="h5netcdf", decode_times=False) as ds:
        assert ds["step"].values.tolist() == [0, 5, 10, 12] and ds["step"].dtype == np.int64
        assert ds["time"].dtype == np.float64 and ds["time"].dims == ("step",)
        np.testing.assert_array_equal(ds["time"].values, np.array([0, 5, 10, 12]) / 2.5)
        assert ds["time"].attrs["units"] == "seconds since 2000-01-01 00:00:00"
        for name, i in (("x", 0), ("y", 1), ("z", 2)):
            n = scene.lattice.shape[i]
            np.testing.assert_array_equal(ds[name].values, scene.lattice.origin[i] + 0.5 * np.arange(n))
            assert ds[name].attrs["axis"] == name.upper()
        assert ds["z"].attrs["positive"] == "up"
        for name in (*BITS, "age"):
            var = ds[name]
            assert var.dims == ("step", "z", "y", "x")
            assert var.dtype == (np.uint16 if name == "age" else np.uint8)
            enc = var.encoding
            assert enc["chunksizes"] == (1, 6, 20, 24) and enc["zlib"] and enc["shuffle"]
            assert enc["complevel"] == schema.COMPRESSION_LEVEL
            for k, step in enumerate([0, 5, 10, 12]):
                np.testing.assert_array_equal(var.values[k], want[step][name].transpose(2, 1, 0).astype(var.dtype))
        assert list(ds["hum"].attrs["flag_values"]) == [0, 1] and ds["hum"].attrs["flag_meanings"] == "dry humid"
        attrs = ds.attrs
        assert attrs["Conventions"] == "CF-1.11" and attrs["cavis_format"] == schema.FORMAT
        assert attrs["seed"] == 3 and attrs["t_ext"] == 2 and attrs["boundary"] == "periodic-xy"
        assert attrs["spacing"] == 0.5 and list(attrs["origin"]) == [1.0, -2.0, 3.0]
        assert attrs["save_every"] == 5 and attrs["steps_per_second"] == 2.5 and attrs["metaball_radius"] == 2.0
        assert scene_from_toml(attrs["scene"]) == scene and scene_of(ds) == scene
        assert "history" not in attrs  # only the command line writes one
    for name in (*BITS, "age"):  # write_run returns the last state, (nz, ny, nx)
        np.testing.assert_array_equal(last[name], want[12][name].transpose(2, 1, 0))


def test_a_run_repeats_from_its_scene_even_without_a_seed(tmp_path):
    scene = small_scene().replace(**{"seeding.seed": None})
    ca = CloudAutomaton(scene=scene)
    assert isinstance(ca.seed, int) and ca.scene.seeding.seed == ca.seed
    write_run(tmp_path / "a.nc", ca, 6, every=3)
    with xr.open_dataset(tmp_path / "a.nc", engine="h5netcdf") as a:
        again = CloudAutomaton(scene=scene_of(a))
        write_run(tmp_path / "b.nc", again, 6, every=3)
        with xr.open_dataset(tmp_path / "b.nc", engine="h5netcdf") as b:
            xr.testing.assert_identical(a.load(), b.load())


def test_one_scene_and_seed_give_equal_datasets_another_seed_another(tmp_path):
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        write_run(tmp_path / f"{name}.nc", CloudAutomaton(scene=small_scene(seed)), 8, every=4)
    a, b, c = (xr.open_dataset(tmp_path / f"{n}.nc", engine="h5netcdf").load() for n in "abc")
    xr.testing.assert_identical(a, b)
    assert not a["hum"].equals(c["hum"])


def test_the_automatons_scene_gives_the_same_automaton():
    scene = small_scene()
    for ca in (CloudAutomaton(scene=scene, shape=(30, 10, 5), t_ext=1, boundary="zero", seed=8),
               CloudAutomaton((12, 9, 4), t_ext=3, seed=5), CloudAutomaton(scene=scene)):
        eff = ca.scene
        assert eff.lattice.shape == ca.shape and eff.lattice.t_ext == ca.t_ext and eff.seeding.seed == ca.seed
        assert eff.lattice.boundary == ca.boundary
        assert scene_from_toml(schema.global_attrs(eff)["scene"]) == eff
        twin = CloudAutomaton(scene=eff)
        ca.step(7)
        twin.step(7)
        a, b = ca.state(), twin.state()
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])


def test_zyx_state_is_the_transpose():
    ca = CloudAutomaton(scene=small_scene())
    ca.step(5)
    xyz, zyx = ca.state(), ca.state(layout="zyx")
    for name in xyz:
        np.testing.assert_array_equal(zyx[name], xyz[name].transpose(2, 1, 0))
        assert zyx[name].flags.c_contiguous and zyx[name].dtype == xyz[name].dtype
    with pytest.raises(CavisError, match="layout"):
        ca.state(layout="yxz")


def _peak(tmp_path, n, shape=(64, 64, 16)):
    scene = small_scene(shape=shape)
    ca = CloudAutomaton(scene=scene)
    ca.state()  # the first call's allocations
    tracemalloc.start()
    try:
        write_run(tmp_path / f"m{n}.nc", ca, n - 1, every=1)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_does_not_grow_with_the_saved_steps(tmp_path):
    cells = 64 * 64 * 16
    few, many = _peak(tmp_path, 3), _peak(tmp_path, 40)
    assert many < few + 6 * cells  # less than one more state (6 bytes a cell); 37 more states kept would be 37


def test_a_failed_run_leaves_no_file_and_an_old_one_untouched(tmp_path):
    scene = small_scene()
    ca = CloudAutomaton(scene=scene)
    old = tmp_path / "old.nc"
    old.write_bytes(b"an older run")
    for path in (old, tmp_path / "new.nc"):
        with pytest.raises(RuntimeError, match="boom"):
            with RunWriter(path, ca, 3) as out:
                out.write(ca.state(), 0)
                raise RuntimeError("boom")
        with pytest.raises(CavisError, match="1 of 3 states written"):
            with RunWriter(path, ca, 3) as out:
                out.write(ca.state(), 0)

        def fail(done, total):
            if done == 3:
                raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            write_run(path, CloudAutomaton(scene=scene), 6, every=1, progress=fail)
    assert old.read_bytes() == b"an older run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.nc"]


def test_a_killed_writer_leaves_the_old_file_and_the_next_run_sweeps_its_part(tmp_path):
    old = tmp_path / "r.nc"
    old.write_bytes(b"an older run")
    script = textwrap.dedent(f"""
        import os, signal
        from cavis.automaton import CloudAutomaton
        from cavis.run import write_run
        def kill(done, total):
            if done == 3:
                os.kill(os.getpid(), signal.SIGKILL)
        write_run({str(old)!r}, CloudAutomaton((16, 12, 4), seed=1), 6, every=1, progress=kill)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
    assert done.returncode == -signal.SIGKILL, done.stderr
    assert old.read_bytes() == b"an older run"
    assert any(p.name.endswith(".part.nc") for p in tmp_path.iterdir())  # the killed one's temporary
    write_run(old, CloudAutomaton((16, 12, 4), seed=1), 2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc"]


def test_the_writer_refuses_what_does_not_fit(tmp_path):
    ca = CloudAutomaton((6, 5, 4), seed=1)
    state = ca.state()
    with pytest.raises(CavisError, match="n_saved"):
        RunWriter(tmp_path / "r.nc", ca, 0)
    with pytest.raises(CavisError, match="level"):
        RunWriter(tmp_path / "r.nc", ca, 1, level=12)
    with pytest.raises(CavisError, match="outside"):
        RunWriter(tmp_path / "r.nc", ca, 1).write(state, 0)
    cases = [
        (lambda out: (out.write(state, 2), out.write(state, 2)), "steps must increase"),
        (lambda out: out.write(dict(state, hum=state["hum"][:5]), 0), "'hum' has shape"),
        (lambda out: out.write(dict(state, act=state["act"].astype(int)), 0), "boolean"),
        (lambda out: out.write(dict(state, age=state["age"] - 1.5), 0), "integer"),
        (lambda out: out.write(state, 0, layout="zyx"), "expected \\(4, 5, 6\\) \\(zyx\\)"),
        (lambda out: [out.write(state, t) for t in range(3)], "all 2 states are written"),
    ]
    for action, match in cases:
        with pytest.raises(CavisError, match=match):
            with RunWriter(tmp_path / "r.nc", ca, 2) as out:
                action(out)
        assert not (tmp_path / "r.nc").exists()
    with pytest.raises(CavisError, match="suffix|must end|folder|is a"):
        RunWriter(tmp_path, ca, 1).__enter__()
    assert sorted(os.listdir(tmp_path)) == []
