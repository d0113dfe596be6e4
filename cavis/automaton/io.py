"""Automaton states and series on disk, validated on the way in and out.

State file (``cavis simulate --init/--out``): one ``.npz`` holding boolean
arrays ``hum, act, cld, ext`` of one shape (nx, ny, nz) and optionally an
integer array ``age`` (0 where absent; :func:`~cavis.automaton.save_state` always writes it,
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

:func:`state_seed` derives a random seed from a state's contents, so a run
from a saved state repeats itself when no seed is given.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
import zipfile
import zlib

import numpy as np

from ..atomic import atomic_path
from ..errors import CavisError, one_line
from ..limits import MAX_SEED, check_input_file, check_memory, gib
from .bitplane import pack, unpack, words_per_row

#: the boolean arrays of a state
BITS = ("hum", "act", "cld", "ext")
SERIES_FORMAT = "cavis-series-1"
#: what reading a damaged zip or .npy raises (besides OSError)
_DAMAGED = (zipfile.BadZipFile, zlib.error, EOFError, ValueError, NotImplementedError)


@contextlib.contextmanager
def _reading(path):
    """Turn the errors of reading an unreadable or damaged npz into one line naming ``path``."""
    try:
        yield
    except CavisError:
        raise
    except OSError as exc:
        raise CavisError(f"cannot read {str(path)!r}: {exc.strerror or one_line(exc)}") from None
    except _DAMAGED as exc:
        raise CavisError(f"{str(path)!r} is not a valid .npz file: {one_line(exc)}") from None


def _member_header(path, zf, info):
    """(shape, dtype) of one .npy member, refused if it declares more data than it holds."""
    name = info.filename
    if not name.endswith(".npy"):
        raise CavisError(f"{str(path)!r}: not a NumPy .npz file (member {name!r})")
    with zf.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        reader = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = reader(fh)
        held = info.file_size - fh.tell()
    shape, dtype = tuple(shape), np.dtype(dtype)
    declared = math.prod(shape) * dtype.itemsize
    if not dtype.hasobject and declared > held:
        raise CavisError(
            f"{str(path)!r}: {name[:-4]!r} declares shape {shape} of {dtype} ({gib(declared)}) "
            f"but holds {held} bytes; the file is damaged"
        )
    return shape, dtype


def _read_headers(path):
    """Return {name: (shape, dtype)} of the arrays in an npz, reading no data.

    A path that is not a regular file is refused before it is opened (a FIFO
    would block), and so are members that declare more data than they hold
    or, together, more than this machine's memory: loading allocates the
    declared sizes before it reads.
    """
    check_input_file(path)
    with _reading(path), zipfile.ZipFile(path) as zf:
        headers = {info.filename.removesuffix(".npy"): _member_header(path, zf, info) for info in zf.infolist()}
    need = sum(math.prod(shape) * dtype.itemsize for shape, dtype in headers.values())
    check_memory(need, f"{str(path)!r}: loading its arrays")
    return headers


def _load(path, names):
    """The arrays ``names`` of the npz ``path`` (its headers checked), a damaged file refused in one line."""
    with _reading(path), np.load(path, allow_pickle=False) as npz:
        return {name: npz[name] for name in names}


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
        A missing, unreadable or damaged file, one that is not a regular
        file, missing or unknown keys, wrong dtypes, shapes that differ,
        sizes < 1, and arrays that declare more data than the file holds or
        than this machine's memory.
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
        As :func:`~cavis.automaton.io.inspect_state`, damaged data, and negative ages.
    """
    where = f"state {str(path)!r}"
    headers = _read_headers(path)
    shape = _check_arrays(where, headers)
    state = _load(path, headers)
    if "age" not in state:
        state["age"] = np.zeros(shape, np.uint16)
    elif state["age"].size and state["age"].min() < 0:
        raise CavisError(f"{where}: 'age' must be >= 0")
    return state


def state_seed(state):
    """A random seed derived from the contents of a state (a hash of its arrays).

    One state always gives one seed, whatever file it was read from: the
    bits are hashed as booleans and ``age`` as int64, each with its shape.

    Parameters
    ----------
    state : dict
        Arrays ``hum, act, cld, ext`` and optionally ``age`` (as
        :func:`~cavis.automaton.load_state` returns; a missing ``age`` counts as zeros).

    Returns
    -------
    int
        In [0, :data:`cavis.limits.MAX_SEED`].
    """
    digest = hashlib.blake2b(b"cavis-state-seed-1", digest_size=8)
    shape = np.shape(state["hum"])
    for name in (*BITS, "age"):
        value = state.get(name)
        value = np.zeros(shape, np.int64) if value is None else np.asarray(value)
        value = np.ascontiguousarray(value, bool if name in BITS else np.int64)
        digest.update(f"{name}{value.shape}".encode())
        digest.update(value.tobytes())
    return int.from_bytes(digest.digest(), "little") % (MAX_SEED + 1)


def _validated(where, state):
    shapes = {}
    for name, value in state.items():
        value = np.asarray(value)
        shapes[name] = (value.shape, value.dtype)
    _check_arrays(where, shapes)
    return {name: np.asarray(value) for name, value in state.items()}


def _write_npz(path, arrays):
    # the archive is built in memory and written in one go: NumPy before 2.1 leaves its
    # ZipFile open when a write fails, and its finalizer later prints a traceback
    image = io.BytesIO()
    np.savez_compressed(image, **arrays)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(image.getbuffer())


def save_state(path, state):
    """Write a state file atomically.

    Parameters
    ----------
    path : str or os.PathLike
    state : dict
        Bool arrays ``hum, act, cld, ext`` and optionally integer ``age``
        (as :meth:`~cavis.automaton.CloudAutomaton.state` returns); ``age`` is written as uint16.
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
    """Pack one state (as :meth:`~cavis.automaton.CloudAutomaton.state` returns) for a series.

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
        States as :meth:`~cavis.automaton.CloudAutomaton.state` returns, all of one shape.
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


def _check_series_headers(where, headers):
    """Validate the keys of a series and the dtypes and dimensions of ``format``, ``shape`` and ``steps``."""
    expected = {"format", "shape", "steps", *BITS, "age"}
    if set(headers) != expected:
        odd = sorted(set(headers) ^ expected)
        raise CavisError(f"{where}: not a cavis series (key {odd[0]!r} missing or unexpected)")
    shape, dtype = headers["format"]
    if dtype.kind != "U" or shape != ():
        raise CavisError(f"{where}: 'format' must be the string {SERIES_FORMAT!r}, got dtype {dtype} and shape {shape}")
    shape, dtype = headers["shape"]
    if shape != (3,):
        raise CavisError(f"{where}: 'shape' must be 3 sizes (nx, ny, nz), got shape {shape}")
    if dtype.kind not in "iu":
        raise CavisError(f"{where}: 'shape' must be integers, got dtype {dtype}")
    shape, dtype = headers["steps"]
    if len(shape) != 1:
        raise CavisError(f"{where}: 'steps' must be 1-dimensional, got shape {shape}")
    if dtype.kind not in "iu":
        raise CavisError(f"{where}: 'steps' must be integers, got dtype {dtype}")


def _check_series_values(where, data):
    """Validate the values of ``format``, ``shape`` and ``steps``; return (nx, ny, nz)."""
    if str(data["format"]) != SERIES_FORMAT:
        raise CavisError(f"{where}: unknown format {str(data['format'])!r}")
    shape = tuple(int(s) for s in data["shape"])
    if min(shape) < 1:
        raise CavisError(f"{where}: 'shape' sizes must be >= 1, got {list(shape)}")
    steps = data["steps"]
    if not len(steps):
        raise CavisError(f"{where} holds no states")
    down = np.flatnonzero(steps[1:] <= steps[:-1])
    if len(down):
        i = down[0]
        raise CavisError(f"{where}: 'steps' must increase, got {steps[i + 1]} after {steps[i]}")
    return shape


def _check_series_planes(where, headers, shape, m):
    """Validate dtypes and shapes of the packed planes from their headers; refuse states beyond this machine's memory."""
    nx, ny, nz = shape
    words = (nz, ny, words_per_row(nx))
    for name in (*BITS, "age"):
        if headers[name][1] != np.uint64:
            raise CavisError(f"{where}: {name!r} must be packed uint64 bit-planes, got dtype {headers[name][1]}")
    for name in BITS:
        if headers[name][0] != (m, *words):
            raise CavisError(f"{where}: {name!r} has shape {headers[name][0]}, expected {(m, *words)}")
    age = headers["age"][0]
    if len(age) != 5 or age[0] != m or age[2:] != words:
        raise CavisError(f"{where}: 'age' has shape {age}, expected {(m, 'nb', *words)}")
    check_memory(6 * m * nx * ny * nz, f"{where}: its {m} states of {nx}x{ny}x{nz} unpacked")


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

    Raises
    ------
    CavisError
        An unreadable or damaged file, missing or unexpected keys, a format,
        shape or steps (at least one, increasing) that is not the series
        format's, planes of another dtype or shape, and states beyond this
        machine's memory. All but damaged data are judged before the planes
        are read.
    """
    where = f"series {str(path)!r}"
    headers = _read_headers(path)
    _check_series_headers(where, headers)
    data = _load(path, ("format", "shape", "steps"))
    shape = _check_series_values(where, data)
    steps = data["steps"]
    m = len(steps)
    _check_series_planes(where, headers, shape, m)
    data = _load(path, (*BITS, "age"))
    nx = shape[0]
    age = data["age"]
    states = []
    for i in range(m):
        s = {name: unpack(data[name][i], nx) for name in BITS}
        a = np.zeros(shape, np.uint16)
        for b in range(age.shape[1]):
            a |= unpack(age[i, b], nx).astype(np.uint16) << b
        s["age"] = a
        states.append(s)
    return steps, states
