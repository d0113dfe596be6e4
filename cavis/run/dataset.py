"""A run's :class:`xarray.Dataset` built from its states: the one builder, for :func:`cavis.run.simulate`."""

from __future__ import annotations

import numpy as np

from . import schema


def run_dataset(steps, states, scene, *, save_every=None, history=None, initial_state=None):
    """A run's Dataset from its saved states.

    Parameters
    ----------
    steps : sequence of int
        The saved steps, increasing.
    states : sequence of dict
        One per step: ``hum, act, cld, ext`` and ``age`` shaped (nz, ny, nx),
        the file's layout (``CloudAutomaton.state(layout="zyx")``).
    scene : cavis.scene.Scene
        The effective scene (its lattice gives the coordinates).
    save_every, history, initial_state
        As :func:`cavis.run.schema.global_attrs`.

    Returns
    -------
    xarray.Dataset
        Dimensions ``step, z, y, x``; encoded as a run file's variables are
        (one step a chunk, zlib), so ``to_netcdf`` writes a run file's layout.
    """
    import xarray as xr

    shape = tuple(scene.lattice.shape)
    steps = np.asarray(steps, np.int64)
    data = {}
    for name, (dtype, attrs) in schema.VARIABLES.items():
        data[name] = (schema.DIMS, np.stack([np.asarray(s[name]) for s in states]).astype(dtype, copy=False),
                      dict(attrs))
    coords = {}
    for name, (dims, dtype, _) in schema.COORDS.items():
        if name == "step":
            values = steps
        elif name == "time":
            values = schema.times(steps, scene)
        else:
            values = schema.axis_values(scene.lattice, name)
        coords[name] = (dims, np.asarray(values, dtype), schema.coord_attrs(name, scene.lattice))
    attrs = schema.global_attrs(scene, save_every=save_every, history=history, initial_state=initial_state)
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    for name in schema.VARIABLES:
        ds[name].encoding.update(chunksizes=schema.chunk_shape(shape), zlib=True,
                                 complevel=schema.COMPRESSION_LEVEL, shuffle=True, coordinates=schema.AUX_COORDS)
    return ds
