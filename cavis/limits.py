"""Bounds on what cavis reads, in one place.

Each bound turns a value that would end in a hang, a huge allocation or an
overflow deep inside the work into a one-line :class:`~cavis.errors.CavisError`
before any work starts: the scene's in :func:`cavis.scene.validate`, the input
files' in :func:`check_input_file` and :mod:`cavis.automaton.io`. A bound that
the scene, the Python constructors and the command line all take has one
function here (:func:`check_shape`, :func:`check_t_ext`), called with the name
the user gave the value. Memory bounds compare an estimate with the whole
memory of this machine (:func:`machine_memory`): what is refused could never
run here (``cavis simulate`` also checks the memory available now).
"""

from __future__ import annotations

import os
import stat

import numpy as np

from .errors import CavisError

#: largest cloud lifetime T_ext: the ``age`` a state reports is a uint16
MAX_T_EXT = 65535
#: largest random seed: TOML's integers and the run file's ``seed`` attribute are int64
MAX_SEED = 2**63 - 1
#: largest scene file in bytes (a scene is a few KiB of TOML)
MAX_SCENE_BYTES = 16 * 2**20
#: largest lattice spacing and ``|origin|`` coordinate in world units: world positions
#: ``origin + spacing * index`` stay far from float overflow in the renderers' squares and products
MAX_COORDINATE = 1e6
#: largest metaball radius in lattice spacings: a metaball overlaps about ``(2 * radius / spacing) ** 3``
#: lattice cells (2 million at this bound), and the density sums and the sun pass grow with that count
MAX_RADIUS_CELLS = 64
#: most frames in an animation
MAX_FRAMES = 10**6
#: most automaton steps an animation may need (warm-up included)
MAX_STEPS = 10**7
#: most paths per pixel of the Mitsuba renderer (a 1280x720 frame at this many is about 10^12 paths)
MAX_SPP = 1 << 20
#: highest scattering order of the Mitsuba renderer: its ``max_depth``, ``max_order + 1``, is an int32
MAX_ORDER = 2**31 - 2
#: largest side in pixels of the image and the sun-view buffer (the usual OpenGL GL_MAX_TEXTURE_SIZE
#: and GL_MAX_RENDERBUFFER_SIZE; the renderers check the limits of the OpenGL at hand)
MAX_IMAGE_SIDE = 16384
#: memory of one image pixel, at least: the float RGB image and background, their float32 and 8-bit copies
IMAGE_BYTES_PER_PIXEL = 64
#: memory of one sun-view pixel, at least: the float32 RGBA buffer, its
#: read-back, the readers' ranks and the latest-writer map
SUN_BYTES_PER_PIXEL = 48
#: memory of one billboard texel per quantization level: R, A and the
#: temporary of ``exp(-kappa R)``, float64
TEXTURE_BYTES_PER_TEXEL = 24


# The bit-plane layout of the automaton's state, for the memory estimates below (the scene checks them
# before the automaton exists; cavis.automaton.bitplane and cavis.automaton.rules use these names)

#: bits per word of a bit-plane
WORD = 64
#: halo columns on each side of y in the bit-planes' internal layout (the rules reach y +- 2)
HALO = 2
#: target words per plane and z-block of the rules; 16 Ki words = 128 KiB keeps a block's
#: ~15 planes of inputs, outputs and scratch within a 2 MiB L2 cache
BLOCK_WORDS = 16384


def words_per_row(nx):
    """Return ``nw = ceil(nx / 64)``, the words holding one row of ``nx`` cells."""
    return (int(nx) + WORD - 1) // WORD


def n_planes(t_ext):
    """Number of planes of one state array: the four bits, plus the lock when ``t_ext > 0``."""
    return 4 if t_ext == 0 else 5


def automaton_bytes(shape, t_ext=0):
    """Memory a :class:`~cavis.automaton.CloudAutomaton` of this size needs, with one unpacked state.

    Parameters
    ----------
    shape : tuple of int
        (nx, ny, nz).
    t_ext : int

    Returns
    -------
    int
        Bytes: two packed states, the T_ext planes of the age ring and the
        z-block scratch, plus 6 bytes a cell for an unpacked state (four
        bools and a uint16 age).
    """
    nx, ny, nz = (int(s) for s in shape)
    words = (words_per_row(nx) + 1) * nz * (ny + 2 * HALO)
    packed = (2 * n_planes(t_ext) + int(t_ext)) * words * 8
    return packed + 11 * min(words, 4 * BLOCK_WORDS) * 8 + 6 * nx * ny * nz


def check_shape(shape, name):
    """Return a lattice shape as three ints >= 1; refuse anything else in one line.

    Parameters
    ----------
    shape : sequence
        (nx, ny, nz).
    name : str
        How the message names the value (``"scene: lattice.shape"``, ``"lattice shape"``).

    Raises
    ------
    CavisError
    """
    try:
        values = tuple(int(s) for s in shape)
        exact = all(v == s for v, s in zip(values, shape))
    except (TypeError, ValueError):
        values, exact = (), False
    if len(values) != 3 or not exact or min(values) < 1:
        raise CavisError(f"{name}: must be three sizes >= 1 (nx, ny, nz), got {shape!r}")
    return values


def _integer_in(value, largest, name):
    """``value`` as an int in [0, largest], or a one-line CavisError naming it ``name``."""
    integral = not isinstance(value, bool) and isinstance(value, (int, np.integer))
    if not integral or not 0 <= value <= largest:
        raise CavisError(f"{name}: must be in [0, {largest}] (an integer), got {value!r}")
    return int(value)


def check_steps(steps, name):
    """Return a number of automaton steps as an int in [0, :data:`MAX_STEPS`]; refuse anything else in one line.

    Parameters
    ----------
    steps : int
    name : str
        How the message names the value (``"--steps"``).

    Raises
    ------
    CavisError
    """
    return _integer_in(steps, MAX_STEPS, name)


def check_t_ext(t_ext, name):
    """Return the cloud lifetime T_ext as an int in [0, :data:`MAX_T_EXT`]; refuse anything else in one line.

    Parameters
    ----------
    t_ext : int
    name : str
        How the message names the value (``"scene: lattice.t_ext"``, ``"--t-ext"``).

    Raises
    ------
    CavisError
    """
    return _integer_in(t_ext, MAX_T_EXT, name)


def check_seed(seed, name):
    """Return a random seed as an int in [0, :data:`MAX_SEED`]; refuse anything else in one line.

    Parameters
    ----------
    seed : int
    name : str
        How the message names the value (``"seed"``, ``"--seed"``).

    Raises
    ------
    CavisError
    """
    return _integer_in(seed, MAX_SEED, name)


def machine_memory():
    """Bytes of memory of this machine, in use or available."""
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def available_memory():
    """Bytes of memory available to a new allocation now (``MemAvailable``, else free pages)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def gib(n):
    """``n`` bytes as a short text in GiB (``"37.2 GiB"``)."""
    return f"{n / 2**30:.3g} GiB"


def check_memory(need, what, *, available=False):
    """Refuse, in one line, a need of memory beyond this machine's.

    Parameters
    ----------
    need : int
        Bytes needed.
    what : str
        The start of the message, naming what needs the memory
        (``"scene: lattice.shape: an 80x80x10 lattice"``).
    available : bool
        Compare with :func:`available_memory` (what a run about to start
        can have) instead of :func:`machine_memory` (what a scene could
        ever have here).

    Raises
    ------
    CavisError
        ``need`` exceeds :func:`machine_memory` (or :func:`available_memory`).
    """
    have = available_memory() if available else machine_memory()
    if need > have:
        where = "only {} available now" if available else "more than this machine has in all ({}, in use or available)"
        raise CavisError(f"{what} needs about {gib(need)} of memory, {where.format(gib(have))}")


def check_input_file(path, what=""):
    """Return the size of the input file ``path``; refuse anything but a regular file before it is opened.

    Opening a FIFO waits for a writer and a device may never end, so both
    are refused from ``os.stat`` alone.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        How the message names the file, before its path (``"scene"``).

    Returns
    -------
    int
        Size in bytes.

    Raises
    ------
    CavisError
        ``cannot read [what ]'PATH': REASON`` for a missing file, a folder,
        any other kind of file that is not regular, or a failing ``stat``.
    """
    name = f"{what} {str(path)!r}" if what else repr(str(path))
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise CavisError(f"cannot read {name}: no such file") from None
    except OSError as exc:
        raise CavisError(f"cannot read {name}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise CavisError(f"cannot read {name}: is a directory")
    if not stat.S_ISREG(info.st_mode):
        raise CavisError(f"cannot read {name}: not a regular file")
    return info.st_size
