"""Helpers shared by the analysis tests: an independent bit packer, random states."""

from __future__ import annotations

import numpy as np
import pytest

from cavis.gl import available_backends

STATES = ("hum", "act", "cld", "ext")


def _pack_reference(bits):
    """Pack (nx, ny, nz) booleans into (nz, ny, nw) uint64, x = 64 w + b at bit b.

    Written from the layout's description with ``np.packbits`` (independent of
    the automaton's packer).
    """
    nx, ny, nz = bits.shape
    nw = -(-nx // 64)
    padded = np.zeros((64 * nw, ny, nz), dtype=bool)
    padded[:nx] = bits
    octets = np.packbits(np.ascontiguousarray(padded.transpose(2, 1, 0)), axis=-1, bitorder="little")
    return np.ascontiguousarray(octets).view("<u8").astype(np.uint64)


@pytest.fixture(scope="session")
def pack_reference():
    """The independent packer ``bits (nx, ny, nz) -> planes (nz, ny, nw)``."""
    return _pack_reference


@pytest.fixture(autouse=True)
def _skip_without_gl(request):
    if request.node.get_closest_marker("gl") and not available_backends():
        pytest.skip("no OpenGL library for a VTK window")
