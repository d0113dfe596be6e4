"""The plain boolean reference automaton: one bool per cell, slicing and bitwise operators.

Written straight from the rules of docs/method.md ('The transition rules'), with no packing, no tricks and no
``np.where``; the bit-plane kernel is tested against it, and ``benchmarks/ca_reference.py``
times it beside ``cavis bench ca``.
"""

from __future__ import annotations

import numpy as np

#: the 11 neighbors of f: (axis, offset)
NEIGHBOURS = (
    (0, -1), (0, 1), (1, -1), (1, 1), (2, -1), (2, 1),
    (0, -2), (0, 2), (1, -2), (1, 2), (2, -2),
)  # fmt: skip


def _or_shifted(out, v, axis, d, wrap):
    """``out |= u`` with ``u[..i..] = v[..i + d..]`` along ``axis``; outside reads 0 unless ``wrap``."""
    if wrap:
        out |= np.roll(v, -d, axis=axis)
        return
    n = v.shape[axis]
    if abs(d) >= n:
        return
    dst = [slice(None)] * 3
    src = [slice(None)] * 3
    if d > 0:
        dst[axis], src[axis] = slice(0, n - d), slice(d, n)
    else:
        dst[axis], src[axis] = slice(-d, n), slice(0, n + d)
    out[tuple(dst)] |= v[tuple(src)]


def neighbor_or(v, periodic):
    """The 11-neighbor OR f(v) of a boolean lattice (nx, ny, nz)."""
    out = np.zeros_like(v)
    for axis, d in NEIGHBOURS:
        _or_shifted(out, v, axis, d, periodic and axis < 2)
    return out


def step(state, t_ext=0, boundary="zero"):
    """One step of the rules; ``state`` holds bool ``hum, act, cld, ext`` and integer ``age``."""
    hum, act, cld, ext = (state[k] for k in ("hum", "act", "cld", "ext"))
    age = np.asarray(state["age"])
    periodic = boundary == "periodic-xy"
    locked = cld & (age < t_ext)
    free = ~locked
    hum2 = hum & ~act
    act2 = ~act & hum & neighbor_or(act, periodic)
    ext2 = ~ext & cld & neighbor_or(ext, periodic)
    cld2 = ~ext & (cld | act)
    out = {
        "hum": (hum2 & free) | (hum & locked),
        "act": (act2 & free) | (act & locked),
        "ext": (ext2 & free) | (ext & locked),
        "cld": (cld2 & free) | (cld & locked),
    }
    out["age"] = np.minimum(age + 1, t_ext) * (cld & out["cld"])
    return out


def run(state, steps, t_ext=0, boundary="zero"):
    """Apply :func:`step` ``steps`` times."""
    for _ in range(steps):
        state = step(state, t_ext, boundary)
    return state
