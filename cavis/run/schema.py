"""The run file's layout: every variable, dimension, coordinate and attribute name, in one place.

A run is an :class:`xarray.Dataset` (netCDF-4 through h5netcdf, CF attributes)
with dimensions :data:`DIMS`, one saved step per chunk: the data variables of
:data:`VARIABLES` (and optionally :data:`DENSITY`), the automaton's (nx, ny, nz)
states stored transposed; the coordinates of :data:`COORDS`; the global
attributes of :data:`GLOBAL_ATTRS`, among them ``scene`` (the effective scene
as TOML) and ``cavis_format`` (:data:`FORMAT`). Each name's meaning:
docs/analysis.md, 'A run is a Dataset'.

Nothing in a run depends on when or where it was written (only ``history``
on the command line that wrote it): one scene and seed give equal files.
"""

from __future__ import annotations

import numpy as np

from .. import __version__
from ..automaton.io import BITS
from ..scene import scene_to_toml

#: value of the ``cavis_format`` attribute of this layout
FORMAT = "cavis-run-1"
#: dimensions of every data variable, in order
DIMS = ("step", "z", "y", "x")
#: the lattice axes of :data:`DIMS`, each with the index of its size in (nx, ny, nz)
AXES = {"x": 0, "y": 1, "z": 2}
#: CF conventions followed
CONVENTIONS = "CF-1.11"
#: zlib level of the data variables: level 1 writes fastest (measured in :mod:`cavis.run.writer`)
COMPRESSION_LEVEL = 1

_FLAGS = np.array([0, 1], np.uint8)

#: data variable -> (dtype, attributes)
VARIABLES = {
    "hum": (np.uint8, {"long_name": "water vapor (hum)", "flag_values": _FLAGS, "flag_meanings": "dry humid"}),
    "act": (np.uint8, {"long_name": "phase transition about to happen (act)", "flag_values": _FLAGS,
                       "flag_meanings": "inactive active"}),
    "cld": (np.uint8, {"long_name": "cloud (cld)", "flag_values": _FLAGS, "flag_meanings": "clear cloud"}),
    "ext": (np.uint8, {"long_name": "cloud about to vanish (ext)", "flag_values": _FLAGS,
                       "flag_meanings": "lasting vanishing"}),
    "age": (np.uint16, {"long_name": "cloud age: steps in a row with cld set, held at T_ext", "units": "1"}),
}
assert tuple(VARIABLES)[:4] == BITS
#: the optional data variable of ``cavis simulate --density``: (dtype, attributes), on :data:`DIMS`
DENSITY = (np.float32, {"long_name": "metaball density rho at the lattice points (docs/method.md, eq. 6)",
                        "units": "1"})

#: the reference date of the ``time`` coordinate: CF time coordinates count from a date, and a run's
#: step 0 is put at this one (the model has no calendar; plain xarray decodes ``time`` to datetimes from it)
TIME_EPOCH = "2000-01-01 00:00:00"
#: the ``units`` of the ``time`` coordinate
TIME_UNITS = f"seconds since {TIME_EPOCH}"

#: coordinate -> (dimensions, dtype, attributes); x, y and z also get ``units`` (:func:`coord_attrs`)
COORDS = {
    "step": (("step",), np.int64, {"long_name": "automaton step"}),
    "time": (("step",), np.float64, {"standard_name": "time", "long_name": "animation time (step / steps_per_second)",
                                     "units": TIME_UNITS, "calendar": "proleptic_gregorian",
                                     "units_metadata": "leap_seconds: none"}),
    "z": (("z",), np.float64, {"standard_name": "height", "long_name": "z: height (origin + spacing * k)",
                               "axis": "Z", "positive": "up"}),
    "y": (("y",), np.float64, {"standard_name": "projection_y_coordinate", "long_name": "y (origin + spacing * j)",
                               "axis": "Y"}),
    "x": (("x",), np.float64, {"standard_name": "projection_x_coordinate", "long_name": "x (origin + spacing * i)",
                               "axis": "X"}),
}
#: the data variables name their non-index coordinate (CF ``coordinates`` attribute)
AUX_COORDS = "time"

#: ``geometry`` attribute: where x, y, z and time come from
GEOMETRY_STORED = "from the scene"

#: every global attribute, in the order written; those of ``SCENE_ATTRS`` only where the scene is known
GLOBAL_ATTRS = ("Conventions", "title", "source", "cavis_version", "cavis_format", "history", "geometry",
                "initial_state", "seed", "t_ext", "boundary", "spacing", "origin", "save_every",
                "steps_per_second", "metaball_radius", "scene")
TITLE = "cavis cloud automaton run"


def length_units(lattice):
    """The CF ``units`` of the world positions x, y, z: one world unit is ``lattice.meters_per_unit`` meters.

    ``"m"`` for 1, else a scaled unit UDUNITS reads (``"100 m"``).
    """
    meters = float(lattice.meters_per_unit)
    return "m" if meters == 1 else f"{meters:.17g} m"


def coord_attrs(name, lattice):
    """The attributes of coordinate ``name`` of a run on ``lattice``: :data:`COORDS`'s, with ``units`` for x, y, z."""
    attrs = dict(COORDS[name][2])
    if name in AXES:
        attrs["units"] = length_units(lattice)
    return attrs


def seconds(values):
    """``time`` values as float seconds since step 0, whether decoded to datetimes (plain xarray) or not.

    Parameters
    ----------
    values : array_like
        Floats (seconds, as :func:`cavis.open_run` reads them) or
        ``datetime64`` (as ``xarray.open_dataset`` decodes the CF time).

    Returns
    -------
    numpy.ndarray of float64
    """
    values = np.asarray(values)
    if np.issubdtype(values.dtype, np.datetime64):
        return (values - np.datetime64(TIME_EPOCH.replace(" ", "T"))) / np.timedelta64(1, "s")
    return values.astype(np.float64)


def chunk_shape(shape):
    """Chunks of a data variable of a lattice (nx, ny, nz): one saved step each."""
    nx, ny, nz = shape
    return (1, nz, ny, nx)


def axis_values(lattice, name):
    """World positions of the lattice points along axis ``name`` (``origin + spacing * index``)."""
    i = AXES[name]
    return lattice.origin[i] + lattice.spacing * np.arange(lattice.shape[i], dtype=np.float64)


def times(steps, scene):
    """Seconds of animation of ``steps``: step / ``animation.steps_per_second``."""
    return np.asarray(steps, np.float64) / scene.animation.steps_per_second


def global_attrs(scene, *, save_every=None, history=None, initial_state=None):
    """The global attributes of a run of ``scene``, in :data:`GLOBAL_ATTRS` order.

    Parameters
    ----------
    scene : cavis.scene.Scene
        The effective scene.
    save_every : int, optional
        K of a run that saved every K-th step (left out where None).
    history : str, optional
        The command line that wrote the file.
    initial_state : str, optional
        Where step 0 came from (``"seeded from the scene"``, a state file).
    """
    lat = scene.lattice
    attrs = {
        "Conventions": CONVENTIONS,
        "title": TITLE,
        "source": f"cavis {__version__}",
        "cavis_version": __version__,
        "cavis_format": FORMAT,
        "history": history,
        "geometry": GEOMETRY_STORED,
        "initial_state": initial_state,
        "seed": np.int64(scene.seeding.seed) if scene.seeding.seed is not None else None,
        "t_ext": np.int64(lat.t_ext),
        "boundary": lat.boundary,
        "spacing": np.float64(lat.spacing),
        "origin": np.asarray(lat.origin, np.float64),
        "save_every": None if save_every is None else np.int64(save_every),
        "steps_per_second": np.float64(scene.animation.steps_per_second),
        "metaball_radius": np.float64(scene.metaball.radius),
        "scene": scene_to_toml(scene),
    }
    assert tuple(attrs) == GLOBAL_ATTRS
    return {name: value for name, value in attrs.items() if value is not None}
