"""Automaton states and series on disk, validated on the way in and out.

State file (``cavis simulate --init/--out``): one ``.npz`` holding boolean
arrays ``hum, act, cld, ext`` of one shape (nx, ny, nz) and optionally an
integer array ``age`` (0 where absent; :func:`save_state` always writes it,
as uint16). Nothing else may be in the file.

Series file (``cavis simulate --save-every K``): one compressed ``.npz``:

``format``
    the string ``"cavis-series-1"``;
``shape``
    int64 (3,): (nx, ny, nz);
``steps``
    int64 (m,): the automaton step of each saved state;
``hum``, ``act``, ``cld``, ``ext``
    uint64 (m, nz, ny, nw): the packed bit-planes of each state (layout of
    :mod:`cavis.automaton.bitplane`, ``nw = ceil(nx / 64)``);
``age``
    uint64 (m, nb, nz, ny, nw): bit ``i`` of ``age`` as packed planes,
    ``nb`` the bit length of the largest age in the series (may be 0).

Writes are atomic (:func:`cavis.atomic.atomic_path`): a failed write leaves
no file behind.
"""

from __future__ import annotations

import zipfile

import numpy as np

from ..atomic import atomic_path
from ..errors import CavisError
from .bitplane import pack, unpack, words_per_row

#: the boolean arrays of a state
BITS = ("hum", "act", "cld", "ext")
SERIES_FORMAT = "cavis-series-1"


def _read_headers(path):
    """Return {name: (shape, dtype)} of the arrays in an npz, reading no data."""
    try:
        with zipfile.ZipFile(path) as zf:
            out = {}
            for member in zf.namelist():
                if not member.endswith(".npy"):
                    raise CavisError(f"{str(path)!r}: not a NumPy .npz file (member {member!r})")
                with zf.open(member) as fh:
                    version = np.lib.format.read_magic(fh)
                    reader = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                    shape, _, dtype = reader(fh)
                out[member[:-4]] = (tuple(shape), np.dtype(dtype))
            return out
    except FileNotFoundError:
        raise CavisError(f"cannot read {str(path)!r}: no such file") from None
    except IsADirectoryError:
        raise CavisError(f"cannot read {str(path)!r}: is a directory") from None
    except OSError as exc:
        raise CavisError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    except (zipfile.BadZipFile, ValueError) as exc:
        raise CavisError(f"{str(path)!r} is not a valid .npz file: {exc}") from None


def _check_arrays(where, shapes):
    """Validate names, dtypes and shapes of a state; ``shapes`` maps name -> (shape, dtype)."""
    unknown = sorted(set(shapes) - set(BITS) - {"age"})
    if unknown:
        raise CavisError(f"{where}: unknown key {unknown[0]!r} (expected hum, act, cld, ext and optionally age)")
    for name in BITS:
        if name not in shapes:
            raise CavisError(f"{where}: missing key {name!r} (expected hum, act, cld, ext and optionally age)")
    ref = shapes["hum"][0]
    for name in (*BITS, "age"):
        if name not in shapes:
            continue
        shape, dtype = shapes[name]
        if len(shape) != 3:
            raise CavisError(f"{where}: {name!r} must be 3-dimensional (nx, ny, nz), got shape {shape}")
        if min(shape) < 1:
            raise CavisError(f"{where}: {name!r} has shape {shape}; sizes must be >= 1")
        if shape != ref:
            raise CavisError(f"{where}: {name!r} has shape {shape}, 'hum' has {ref}; all arrays must have one shape")
        if name == "age":
            if dtype.kind not in "iu":
                raise CavisError(f"{where}: 'age' must be an integer array, got dtype {dtype}")
        elif dtype != bool:
            raise CavisError(f"{where}: {name!r} must be a boolean array, got dtype {dtype}")
    return ref


def inspect_state(path):
    """Validate a state file from its headers alone and return its shape.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    tuple of int
        (nx, ny, nz).

    Raises
    ------
    CavisError
        Unreadable file, missing or unknown keys, wrong dtypes, shapes that
        differ or sizes < 1.
    """
    return _check_arrays(f"state {str(path)!r}", _read_headers(path))


def load_state(path):
    """Load and validate a state file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    dict
        Bool arrays ``hum, act, cld, ext`` and integer ``age`` (zeros where
        the file has none), all shaped (nx, ny, nz).

    Raises
    ------
    CavisError
        As :func:`inspect_state`, and negative ages.
    """
    shape = inspect_state(path)
    with np.load(path, allow_pickle=False) as npz:
        state = {name: npz[name] for name in npz.files}
    if "age" not in state:
        state["age"] = np.zeros(shape, np.uint16)
    elif state["age"].size and state["age"].min() < 0:
        raise CavisError(f"state {str(path)!r}: 'age' must be >= 0")
    return state


def _validated(where, state):
    shapes = {}
    for name, value in state.items():
        value = np.asarray(value)
        shapes[name] = (value.shape, value.dtype)
    _check_arrays(where, shapes)
    return {name: np.asarray(value) for name, value in state.items()}


def _write_npz(path, arrays):
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:  # a file object: numpy adds no ".npz" to the name
            np.savez_compressed(fh, **arrays)


def save_state(path, state):
    """Write a state file atomically.

    Parameters
    ----------
    path : str or os.PathLike
    state : dict
        Bool arrays ``hum, act, cld, ext`` and optionally integer ``age``
        (as :meth:`CloudAutomaton.state` returns); ``age`` is written as uint16.
    """
    state = _validated("state to save", state)
    arrays = {name: state[name] for name in BITS}
    age = state.get("age")
    if age is None:
        age = np.zeros(state["hum"].shape, np.uint16)
    if age.size and (age.min() < 0 or age.max() > np.iinfo(np.uint16).max):
        raise CavisError("state to save: 'age' must be in [0, 65535]")
    arrays["age"] = age.astype(np.uint16)
    _write_npz(path, arrays)


def pack_state(state):
    """Pack one state (as :meth:`CloudAutomaton.state` returns) for a series.

    Returns
    -------
    dict
        uint64 words ``hum, act, cld, ext`` (nz, ny, nw) and ``age`` (nb, nz, ny, nw).
    """
    out = {name: pack(np.asarray(state[name])) for name in BITS}
    age = np.asarray(state.get("age", np.zeros(state["hum"].shape, np.uint16))).astype(np.int64)
    nb = int(age.max()).bit_length() if age.size else 0
    out["age"] = np.stack([pack(((age >> i) & 1).astype(bool)) for i in range(nb)]) if nb else np.zeros((0, *out["hum"].shape), np.uint64)
    return out


def save_packed_series(path, shape, steps, packed):
    """Write a series of packed states (from :func:`pack_state`) atomically."""
    nx, ny, nz = shape
    m = len(packed)
    words = (nz, ny, words_per_row(nx))
    nb = max((p["age"].shape[0] for p in packed), default=0)
    arrays = {
        "format": np.array(SERIES_FORMAT),
        "shape": np.asarray(shape, np.int64),
        "steps": np.asarray(steps, np.int64).reshape(m),
    }
    for name in BITS:
        arrays[name] = np.stack([p[name] for p in packed]) if m else np.zeros((0, *words), np.uint64)
    age = np.zeros((m, nb, *words), np.uint64)
    for i, p in enumerate(packed):
        age[i, : p["age"].shape[0]] = p["age"]
    arrays["age"] = age
    _write_npz(path, arrays)


def save_series(path, steps, states):
    """Write states of several steps into one compressed series file (format above).

    Parameters
    ----------
    path : str or os.PathLike
    steps : sequence of int
        The step of each state.
    states : sequence of dict
        States as :meth:`CloudAutomaton.state` returns, all of one shape.
    """
    states = [_validated(f"series state {i}", s) for i, s in enumerate(states)]
    if len(states) != len(steps):
        raise CavisError(f"series: {len(steps)} steps but {len(states)} states")
    if not states:
        raise CavisError("series: no states to save")
    shape = states[0]["hum"].shape
    for i, s in enumerate(states):
        if s["hum"].shape != shape:
            raise CavisError(f"series: state {i} has shape {s['hum'].shape}, state 0 has {shape}")
    save_packed_series(path, shape, steps, [pack_state(s) for s in states])


def load_series(path):
    """Load a series file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    steps : numpy.ndarray of int64
    states : list of dict
        Bool ``hum, act, cld, ext`` and uint16 ``age``, shaped (nx, ny, nz).
    """
    where = f"series {str(path)!r}"
    headers = _read_headers(path)
    expected = {"format", "shape", "steps", *BITS, "age"}
    if set(headers) != expected:
        odd = sorted(set(headers) ^ expected)
        raise CavisError(f"{where}: not a cavis series (key {odd[0]!r} missing or unexpected)")
    with np.load(path, allow_pickle=False) as npz:
        data = {name: npz[name] for name in npz.files}
    if str(data["format"]) != SERIES_FORMAT:
        raise CavisError(f"{where}: unknown format {str(data['format'])!r}")
    shape = tuple(int(s) for s in data["shape"])
    steps = data["steps"]
    m = len(steps)
    nx = shape[0]
    words = (shape[2], shape[1], words_per_row(nx))
    for name in BITS:
        if data[name].shape != (m, *words) or data[name].dtype != np.uint64:
            raise CavisError(f"{where}: {name!r} has shape {data[name].shape}, expected {(m, *words)}")
    age = data["age"]
    if age.ndim != 5 or age.shape[0] != m or age.shape[2:] != words:
        raise CavisError(f"{where}: 'age' has shape {age.shape}, expected {(m, 'nb', *words)}")
    states = []
    for i in range(m):
        s = {name: unpack(data[name][i], nx) for name in BITS}
        a = np.zeros(shape, np.uint16)
        for b in range(age.shape[1]):
            a |= unpack(age[i, b], nx).astype(np.uint16) << b
        s["age"] = a
        states.append(s)
    return steps, states
