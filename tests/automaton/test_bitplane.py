"""Packing: the public word layout, round trips, pad bits, views of the automaton."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cavis.automaton import CloudAutomaton, pack, unpack
from cavis.errors import CavisError


@settings(max_examples=60, deadline=None)
@given(
    nx=st.integers(1, 200),
    ny=st.integers(1, 4),
    nz=st.integers(1, 3),
    seed=st.integers(0, 2**32 - 1),
)
def test_pack_layout_and_round_trip(nx, ny, nz, seed):
    cells = np.random.default_rng(seed).random((nx, ny, nz)) < 0.5
    words = pack(cells)
    nw = -(-nx // 64)
    assert words.shape == (nz, ny, nw) and words.dtype == np.uint64
    # cell x = 64 w + b is bit b of word w, read back one cell at a time
    x = np.arange(64 * nw)
    bits = (words[..., x // 64] >> (x % 64).astype(np.uint64)) & np.uint64(1)  # (nz, ny, 64 nw)
    np.testing.assert_array_equal(bits[..., :nx].transpose(2, 1, 0).astype(bool), cells)
    assert not bits[..., nx:].any()  # pad bits are 0
    np.testing.assert_array_equal(unpack(words, nx), cells)


def test_unpack_ignores_nothing_but_pads():
    words = np.full((1, 1, 2), np.uint64(2**64 - 1))
    cells = unpack(words, 70)
    assert cells.shape == (70, 1, 1) and cells.all()


@pytest.mark.parametrize(
    "bad",
    [np.zeros((3, 3), bool), np.zeros((0, 2, 2), bool), np.zeros((2, 2, 2), np.uint8)],
)
def test_pack_refuses_bad_input(bad):
    with pytest.raises(CavisError):
        pack(bad)


def test_unpack_refuses_wrong_word_count():
    with pytest.raises(CavisError, match="nx = 65"):
        unpack(np.zeros((1, 1, 1), np.uint64), 65)


def test_planes_are_read_only_views_of_the_current_state():
    rng = np.random.default_rng(0)
    shape = (70, 3, 4)
    state = {k: rng.random(shape) < 0.3 for k in ("hum", "act", "cld", "ext")}
    ca = CloudAutomaton(shape)
    ca.set_state(**state)
    planes = ca.planes
    for name, words in planes.items():
        assert words.shape == (4, 3, 2) and not words.flags.writeable
        np.testing.assert_array_equal(words, pack(state[name]))
        with pytest.raises(ValueError):
            words[0, 0, 0] = 1
    ca.step()
    for name, words in ca.planes.items():
        np.testing.assert_array_equal(unpack(words, 70), ca.state()[name])
