"""open_run: run files lazily, old .npz states and series refused with how to convert them, and every bad file in one line."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import cavis
from cavis.automaton import CloudAutomaton, save_series, save_state
from cavis.errors import CavisError
from cavis.run import open_run, scene_of, state_at, write_run
from cavis.run import schema

from test_run_write import BITS, small_scene


@pytest.fixture
def run_file(tmp_path):
    path = tmp_path / "r.nc"
    write_run(path, CloudAutomaton(scene=small_scene()), 12, every=5)
    return path


def test_open_run_is_lazy_and_chunks_go_to_dask(run_file, states_at):
    want = states_at(small_scene(), [0, 5, 10, 12])
    with open_run(run_file) as ds:
        assert not ds["hum"].variable._in_memory  # read when used
        np.testing.assert_array_equal(ds["cld"][2].values, want[10]["cld"].transpose(2, 1, 0))
    with open_run(run_file, chunks={"step": 1}) as ds:
        import dask.array

        assert isinstance(ds["age"].data, dask.array.Array)
        assert ds["age"].data.chunks == ((1, 1, 1, 1), (6,), (20,), (24,))
        np.testing.assert_array_equal(ds["age"].sum("step").values,
                                      sum(want[t]["age"].astype(np.uint64) for t in want).transpose(2, 1, 0))
    with pytest.raises(CavisError, match="unknown dimension 'time'"):
        open_run(run_file, chunks={"time": 1})
    assert cavis.open_run is open_run


def test_state_at_gives_the_automatons_layout(run_file, states_at):
    want = states_at(small_scene(), [0, 5, 10, 12])
    with open_run(run_file) as ds:
        for got in (state_at(ds, 5), state_at(ds, index=1), state_at(ds, index=-3)):
            for name in (*BITS, "age"):
                np.testing.assert_array_equal(got[name], want[5][name])
                assert got[name].dtype == want[5][name].dtype and got[name].flags.c_contiguous
        np.testing.assert_array_equal(state_at(ds)["cld"], want[12]["cld"])  # default: the last
        with pytest.raises(CavisError, match=r"^step 7 was not saved \(saved: steps 0, 5, 10 and 12\)$"):
            state_at(ds, 7)
        with pytest.raises(CavisError, match="index 4 is out of range: 4 states saved"):
            state_at(ds, index=4)
        with pytest.raises(CavisError, match="not both"):
            state_at(ds, 5, index=1)
        assert scene_of(ds) == small_scene()


def _same_layout(a, b):
    assert a.sizes == b.sizes
    assert set(a.data_vars) == set(b.data_vars) and set(a.coords) == set(b.coords)
    for name in a.variables:
        assert a[name].dims == b[name].dims and a[name].dtype == b[name].dtype, name
        assert a[name].attrs.keys() == b[name].attrs.keys(), name


def test_an_old_series_or_state_is_refused_with_how_to_convert_it(tmp_path, states_at):
    scene = small_scene()
    want = states_at(scene, [0, 5])
    save_series(tmp_path / "s.npz", [0, 5], [want[0], want[5]])
    save_state(tmp_path / "one.npz", want[5])
    for name in ("s.npz", "one.npz"):
        with pytest.raises(CavisError, match=rf"^run '.*{name}' is an .npz state or series, which stores no scene: "
                                             r"convert it .*\(cavis convert OLD.npz --scene SCENE.toml RUN.nc\)$"):
            open_run(tmp_path / name)


def _without_none_attrs(ds):
    ds = ds.copy()
    ds.attrs = {k: v for k, v in ds.attrs.items() if v is not None}
    return ds


def _bad_files(tmp_path, run_file):
    """name -> (path, what the message says)."""
    out = {}
    text = tmp_path / "notes.nc"
    text.write_text("not a run\n")
    out["text"] = (text, "is not a netCDF-4 run file$")
    cut = tmp_path / "cut.nc"
    data = run_file.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    out["truncated"] = (cut, "cannot be read as netCDF-4")
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"t2m": (("lat", "lon"), np.zeros((3, 4)))}).to_netcdf(foreign, engine="h5netcdf")
    out["foreign netCDF"] = (foreign, "is not a cavis run: no variable 'hum'")
    with open_run(run_file) as ds:
        ds = ds.load()
    for name, change, match in (
        ("no age", lambda d: d.drop_vars("age"), "no variable 'age'"),
        ("age as float", lambda d: d.assign(age=d["age"].astype(float)), "'age' is float64, expected uint16"),
        ("transposed", lambda d: d.assign(hum=d["hum"].transpose("step", "x", "y", "z")), "'hum' has dimensions"),
        ("no time", lambda d: d.drop_vars("time"), "no coordinate 'time'"),
        ("no format", lambda d: d.assign_attrs(cavis_format=None).pipe(_without_none_attrs),
         "no attribute 'cavis_format'"),
        ("other format", lambda d: d.assign_attrs(cavis_format="cavis-run-9"), "'cavis-run-9', expected"),
        ("bad scene", lambda d: d.assign_attrs(scene="[lattice\n"), "attribute 'scene' is not valid TOML"),
        ("wrong scene", lambda d: d.assign_attrs(scene=cavis.scene.scene_to_toml(small_scene(shape=(5, 5, 5)))),
         "the scene's lattice.shape is \\[5, 5, 5\\]"),
        ("moved", lambda d: d.assign_coords(x=d["x"] + 1), "'x' is not origin \\+ spacing"),
        ("steps down", lambda d: d.assign_coords(step=d["step"][::-1].values), "steps must increase"),
    ):
        path = tmp_path / (name.replace(" ", "_") + ".nc")
        change(ds).to_netcdf(path, engine="h5netcdf")
        out[name] = (path, match)
    cdf3 = tmp_path / "classic.nc"
    ds.drop_vars("age").to_netcdf(cdf3, engine="scipy")
    out["netCDF-3"] = (cdf3, "is a netCDF-3 file")
    npz = tmp_path / "bad.npz"
    npz.write_bytes(b"PK\x03\x04 and then nothing")
    out["damaged npz"] = (npz, "is an .npz state or series, which stores no scene")  # told apart by its first bytes
    out["empty"] = (tmp_path / "empty.nc", "is not a netCDF-4 run file")
    (tmp_path / "empty.nc").write_bytes(b"")
    out["missing"] = (tmp_path / "nowhere.nc", "no such file")
    out["folder"] = (tmp_path, "is a directory")
    return out


def test_every_bad_file_is_one_line(tmp_path, run_file):
    import re

    for name, (path, match) in _bad_files(tmp_path, run_file).items():
        with pytest.raises(CavisError) as info:
            open_run(path)
        message = str(info.value)
        assert "\n" not in message and re.search(match, message), (name, message)
