"""Open runs: netCDF-4 run files (an old ``.npz`` is converted first, :mod:`cavis.run.legacy`).

:func:`~cavis.run.open_run` checks that a file is a cavis run (its variables,
dimensions, coordinates and scene) and refuses anything else in one line;
:func:`~cavis.run.state_at` and :func:`~cavis.run.scene_of` read one saved state and the scene
back in the automaton's terms.
"""

from __future__ import annotations

import contextlib

import numpy as np

from ..automaton.io import BITS
from ..errors import CavisError, one_line
from ..limits import check_input_file
from ..scene import scene_from_toml
from . import schema

_HDF5 = b"\x89HDF\r\n\x1a\n"
#: where an HDF5 file may start its superblock (after a user block)
_HDF5_OFFSETS = (0, 512, 1024, 2048)
_ZIP = b"PK\x03\x04"
_NETCDF3 = b"CDF"


def not_a_run(where):
    """The one-line refusal of an ``.npz`` where a run file is read: how to convert it."""
    return CavisError(f"{where} is an .npz state or series, which stores no scene: convert it to a run file "
                      "with its scene first (cavis convert OLD.npz --scene SCENE.toml RUN.nc)")


def _kind(path):
    """``"hdf5"``, ``"npz"``, ``"netcdf3"`` or None, from the first bytes of ``path``."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(max(_HDF5_OFFSETS) + len(_HDF5))
    except OSError as exc:
        raise CavisError(f"cannot read run {str(path)!r}: {exc.strerror or one_line(exc, 300)}") from None
    if any(head[i : i + len(_HDF5)] == _HDF5 for i in _HDF5_OFFSETS):
        return "hdf5"
    if head.startswith(_ZIP):
        return "npz"
    if head.startswith(_NETCDF3):
        return "netcdf3"
    return None


# --------------------------------------------------------------------------
# the layout
# --------------------------------------------------------------------------
def _check_layout(ds, where):
    """Refuse, in one line, a Dataset that is not a cavis run; return its scene."""
    for name, (dtype, _) in schema.VARIABLES.items():
        if name not in ds.data_vars:
            raise CavisError(f"{where} is not a cavis run: no variable {name!r}")
        var = ds[name]
        if var.dims != schema.DIMS:
            raise CavisError(f"{where}: variable {name!r} has dimensions {var.dims}, expected {schema.DIMS}")
        if var.dtype != dtype:
            raise CavisError(f"{where}: variable {name!r} is {var.dtype}, expected {np.dtype(dtype)}")
    for name, (dims, dtype, _) in schema.COORDS.items():
        if name not in ds.coords:
            raise CavisError(f"{where} is not a cavis run: no coordinate {name!r}")
        var = ds[name]
        if var.dims != dims:
            raise CavisError(f"{where}: coordinate {name!r} has dimensions {var.dims}, expected {dims}")
        if var.dtype.kind != np.dtype(dtype).kind:
            raise CavisError(f"{where}: coordinate {name!r} is {var.dtype}, expected {np.dtype(dtype)}")
    fmt = ds.attrs.get("cavis_format")
    if fmt != schema.FORMAT:
        raise CavisError(
            f"{where}: attribute 'cavis_format' is {fmt!r}, expected {schema.FORMAT!r}"
            if fmt is not None else f"{where} is not a cavis run: no attribute 'cavis_format'"
        )
    steps = ds["step"].values
    if not len(steps):
        raise CavisError(f"{where} holds no states")
    down = np.flatnonzero(steps[1:] <= steps[:-1])
    if len(down):
        raise CavisError(f"{where}: steps must increase, got {steps[down[0] + 1]} after {steps[down[0]]}")
    scene = scene_of(ds, where=where)
    lat = scene.lattice
    sizes = tuple(ds.sizes[name] for name in ("x", "y", "z"))
    if sizes != tuple(lat.shape):
        raise CavisError(f"{where}: its states are {'x'.join(map(str, sizes))} cells (x, y, z), "
                         f"the scene's lattice.shape is {list(lat.shape)}")
    for name in schema.AXES:
        if not np.allclose(ds[name].values, schema.axis_values(lat, name), rtol=1e-12, atol=0):
            raise CavisError(f"{where}: coordinate {name!r} is not origin + spacing * index of the scene's lattice")
    if not np.allclose(schema.seconds(ds["time"].values), schema.times(steps, scene), rtol=1e-12, atol=0):
        raise CavisError(f"{where}: coordinate 'time' is not step / animation.steps_per_second of the scene")
    return scene


def scene_of(ds, *, where="run"):
    """The scene of a run, parsed from its ``scene`` attribute.

    Parameters
    ----------
    ds : xarray.Dataset
        As :func:`~cavis.run.open_run` returns.

    Returns
    -------
    cavis.scene.Scene

    Raises
    ------
    CavisError
        The run has no scene or one that does not parse.
    """
    text = ds.attrs.get("scene")
    if text is None:
        raise CavisError(f"{where} is not a cavis run: no attribute 'scene'")
    return scene_from_toml(text, where=f"{where}: attribute 'scene'")


# --------------------------------------------------------------------------
# netCDF-4
# --------------------------------------------------------------------------
def _outside(h5, name, info):
    """Why the link ``name`` (or the object it names) leads outside the file, or None."""
    import h5py

    if info.type == h5py.h5l.TYPE_EXTERNAL:
        target = h5.id.links.get_val(name)[0].decode(errors="replace")
        return f"'/{name.decode()}' is an external link to {target!r}"
    if info.type == h5py.h5l.TYPE_SOFT:
        return f"'/{name.decode()}' is a soft link (to {h5.id.links.get_val(name).decode(errors='replace')!r})"
    if info.type != h5py.h5l.TYPE_HARD:
        return f"'/{name.decode()}' is a user-defined link"
    obj = h5py.h5o.open(h5.id, name)
    if not isinstance(obj, h5py.h5d.DatasetID):
        return None
    plist = obj.get_create_plist()
    if plist.get_layout() == h5py.h5d.VIRTUAL:
        return f"variable '/{name.decode()}' is a virtual dataset (its data are in other files)"
    if plist.get_external_count():
        target = plist.get_external(0)[0].decode(errors="replace")
        return f"variable '/{name.decode()}' keeps its data in the external file {target!r}"
    return None


def _refuse_outside(h5, where):
    """Refuse, in one line, an HDF5 file whose names or data lead to other files.

    Every link of every group is looked at without being followed: an
    external, soft (netCDF-4 writes none; its target may pass through an
    external link) or user-defined link is refused, and so is a dataset whose
    data live outside the file (external storage, a virtual dataset): reading
    any would make cavis open another file, perhaps a FIFO that never ends.
    """
    def visit(name, info):
        try:
            problem = _outside(h5, name, info)
        except Exception as exc:  # damaged metadata; raised through HDF5's iteration it would be a SystemError
            return f" cannot be read as netCDF-4: '/{name.decode(errors='replace')}': {one_line(exc, 300)}"
        return None if problem is None else f": {problem}; a run reads no other file"

    try:
        problem = h5.id.links.visit(visit, info=True)
    except Exception as exc:  # a damaged group
        problem = f" cannot be read as netCDF-4: {one_line(exc, 300)}"
    if problem is not None:
        raise CavisError(f"{where}{problem}")


def _open_netcdf(path, where, chunks):
    """The run file as a Dataset, read through one h5py File that is closed on every error."""
    import h5netcdf
    import h5py
    import xarray as xr

    with contextlib.ExitStack() as stack:
        try:
            h5 = stack.enter_context(h5py.File(path, "r"))
        except Exception as exc:  # OSError, and others for odd superblocks
            raise CavisError(f"{where} cannot be read as netCDF-4: {one_line(exc, 300)}") from None
        _refuse_outside(h5, where)
        try:
            nc = stack.enter_context(h5netcdf.File(h5, "r", phony_dims="access"))
            store = xr.backends.H5NetCDFStore(nc, mode="r")
            ds = xr.open_dataset(store, chunks=chunks, decode_times=False, decode_timedelta=False)
        except Exception as exc:  # h5py, h5netcdf and xarray raise OSError, ValueError, KeyError, TypeError ...
            raise CavisError(f"{where} cannot be read as netCDF-4: {one_line(exc, 300)}") from None
        ds.encoding["source"] = str(path)
        _check_layout(ds, where)
        ds.set_close(stack.pop_all().close)
    return ds


def check_file(path, *, what=None):
    """Refuse, in one line, a netCDF-4 file that is not a cavis run (its layout and scene; no data read)."""
    where = what or f"run {str(path)!r}"
    _open_netcdf(path, where, None).close()


# --------------------------------------------------------------------------
def open_run(path, *, chunks=None):
    """Open a run as an :class:`xarray.Dataset` (layout: :mod:`cavis.run.schema`).

    Parameters
    ----------
    path : str or os.PathLike
        A netCDF-4 run file (``cavis simulate --out RUN.nc``).
    chunks : dict or str, optional
        Passed to :func:`xarray.open_dataset` (``{"step": 1}``: dask arrays,
        one saved step a chunk). Without it a run file is read lazily, each
        array when it is used.

    Returns
    -------
    xarray.Dataset
        Close it (or use it in ``with``) to release a run file.

    Raises
    ------
    CavisError
        A missing file, not a regular file, not HDF5 (netCDF-4; an old
        ``.npz`` is named as such, to be converted by
        :func:`cavis.run.legacy.convert_npz`), damaged or truncated, not a
        cavis run (a variable, dimension, coordinate or attribute missing or
        of another kind), a scene that does not parse or does not fit the
        states; a run file that would make cavis read another file (links,
        external storage), refused before any of its data is read.
    """
    where = f"run {str(path)!r}"
    check_input_file(path, "run")
    if isinstance(chunks, dict):
        odd = sorted(set(chunks) - set(schema.DIMS))
        if odd:
            raise CavisError(f"chunks: unknown dimension {odd[0]!r} (a run has {', '.join(schema.DIMS)})")
    kind = _kind(path)
    if kind == "hdf5":
        return _open_netcdf(path, where, chunks)
    if kind == "npz":
        raise not_a_run(where)
    if kind == "netcdf3":
        raise CavisError(f"{where} is a netCDF-3 file; a cavis run is netCDF-4 (HDF5)")
    raise CavisError(f"{where} is not a netCDF-4 run file")


def describe_steps(steps):
    """The saved steps, in a few words (``0 to 100 every 10``, ``0, 5, 10 and 12``)."""
    steps = [int(s) for s in steps]
    if len(steps) == 1:
        return f"only step {steps[0]}"
    gaps = set(np.diff(steps).tolist())
    if len(gaps) == 1:
        return f"steps {steps[0]} to {steps[-1]} every {gaps.pop()}"
    if len(steps) <= 8:
        return "steps " + ", ".join(map(str, steps[:-1])) + f" and {steps[-1]}"
    return f"{len(steps)} steps from {steps[0]} to {steps[-1]}"


def step_index(ds, step=None, *, index=None):
    """The position of a saved step among a run's saved steps.

    Parameters
    ----------
    ds : xarray.Dataset
        A run, or a selection of one with a ``step`` dimension.
    step : int, optional
        The automaton step (one that was saved).
    index : int, optional
        Or its position among the saved steps (negative from the end).
        Neither: the last saved state.

    Returns
    -------
    int
        In ``range(ds.sizes["step"])``.

    Raises
    ------
    CavisError
        Both ``step`` and ``index``, a step that was not saved (the message
        lists those that were), an index out of range.
    """
    steps = ds["step"].values
    m = len(steps)
    if step is not None and index is not None:
        raise CavisError("give step or index, not both")
    if step is not None:
        found = np.flatnonzero(steps == step)
        if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or not len(found):
            raise CavisError(f"step {step!r} was not saved (saved: {describe_steps(steps)})")
        return int(found[0])
    i = m - 1 if index is None else index
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not -m <= i < m:
        raise CavisError(f"index {index!r} is out of range: {m} states saved ({describe_steps(steps)})")
    return int(i) % m


def state_at(ds, step=None, *, index=None):
    """One saved state of a run, in the automaton's layout.

    Parameters
    ----------
    ds : xarray.Dataset
        As :func:`~cavis.run.open_run` returns.
    step, index : int, optional
        Which saved state, as :func:`step_index` takes them (neither: the last).

    Returns
    -------
    dict
        Bool ``hum, act, cld, ext`` and uint16 ``age``, shaped (nx, ny, nz)
        (as :meth:`~cavis.automaton.CloudAutomaton.state` returns).

    Raises
    ------
    CavisError
        As :func:`step_index`, and a damaged chunk (:func:`read_variable`).
    """
    out = {}
    part = ds.isel(step=step_index(ds, step, index=index))
    for name in schema.VARIABLES:
        xyz = np.ascontiguousarray(read_variable(part, name, dims=("x", "y", "z")))
        out[name] = xyz != 0 if name in BITS else xyz.astype(np.uint16, copy=False)
    return out


def read_variable(ds, name, *, dims=None):
    """The values of a run's variable, read from its file; a damaged chunk is refused in one line.

    Every read of a run's data in cavis goes through here, so that a chunk
    HDF5 cannot read (a corrupt compressed block, a file cut short) is
    bad input naming the variable and the saved step, not a failure.

    Parameters
    ----------
    ds : xarray.Dataset
        A run (:func:`~cavis.run.open_run`) or a selection of one
        (``run.isel(step=k)``, ``run.sel(step=slice(a, b))``).
    name : str
        The variable (``"cld"``) or coordinate.
    dims : sequence of str, optional
        The order of the dimensions of the result (default the variable's).

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    CavisError
        ``run 'RUN.nc': variable 'cld' at step 12 cannot be read: ...``.
    """
    var = ds[name] if dims is None else ds[name].transpose(*dims)
    try:
        return np.asarray(var.values)
    except OSError as exc:
        raise CavisError(f"{_unreadable(ds, name)} cannot be read, the file is damaged ({one_line(exc, 300)})") \
            from None


def _unreadable(ds, name):
    """``run 'RUN.nc': variable 'cld' at step 12``: where a read of ``ds[name]`` failed (its first bad step)."""
    source = ds.encoding.get("source")
    where = f"run {source!r}" if source else "run"
    var = ds[name]
    if "step" not in ds.coords:
        return f"{where}: variable {name!r}"
    steps = np.atleast_1d(ds["step"].values)
    k = 0
    if "step" in var.dims:
        k = next((k for k in range(len(steps)) if not _readable(var.isel(step=k))), 0)
    return f"{where}: variable {name!r} at step {int(steps[k])}"


def _readable(var):
    try:
        var.values
    except OSError:
        return False
    return True


def check_run(path):
    """Read every chunk of every variable of a run and check its values; return a one-line report.

    ``hum, act, cld, ext`` must be 0 or 1 and ``age`` at most the scene's
    ``lattice.t_ext``, at every saved step (``cavis check RUN.nc``).

    Parameters
    ----------
    path : str or os.PathLike
        A run file.

    Returns
    -------
    str
        ``run 'RUN.nc': OK: ...``, what was read and checked.

    Raises
    ------
    CavisError
        Everything :func:`~cavis.run.open_run` refuses, a chunk that cannot be read and the first value out of
        range, naming the variable, the saved step and the cell.
    """
    where = f"run {str(path)!r}"
    with open_run(path) as ds:
        t_ext = scene_of(ds, where=where).lattice.t_ext
        steps = ds["step"].values
        for k, step in enumerate(steps):
            part = ds.isel(step=k)
            for name in schema.VARIABLES:
                _check_range(read_variable(part, name), f"{where}: variable {name!r} at step {int(step)}",
                             name, t_ext)
        nz, ny, nx = (ds.sizes[d] for d in ("z", "y", "x"))
    return (f"{where}: OK: {len(steps)} saved states ({describe_steps(steps)}) of {nx}x{ny}x{nz} cells read whole; "
            f"hum, act, cld, ext are 0 or 1, age is at most lattice.t_ext = {t_ext}")


def _check_range(zyx, what, name, t_ext):
    """Refuse a flag other than 0 or 1, or an age above ``t_ext``, naming the first such cell."""
    top = 1 if name in BITS else t_ext
    bad = zyx > top
    if bad.any():
        z, y, x = np.unravel_index(np.argmax(bad), bad.shape)
        why = "a flag is 0 or 1" if name in BITS else f"the scene's lattice.t_ext is {t_ext}"
        raise CavisError(f"{what} holds {int(zyx[z, y, x])} at cell (x, y, z) = ({x}, {y}, {z}); {why}")
