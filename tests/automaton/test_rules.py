"""The bit-plane rules against the boolean reference, and cases checked by hand."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cavis.automaton import CloudAutomaton

from . import reference
from .states import BITS, clamped, random_state

KEYS = (*BITS, "age")


def assert_same(got, want, where=""):
    for key in KEYS:
        diff = np.argwhere(np.asarray(got[key]) != np.asarray(want[key]))
        assert len(diff) == 0, f"{where} {key} differs at {diff[:5].tolist()}"


def assert_follows_reference(ca, start, t_ext, boundary, steps):
    """From ``start``, every step of ``ca`` equals the boolean reference's."""
    ca.set_state(**start)
    want = clamped(start, t_ext)
    for step in range(steps):
        ca.step()
        want = reference.step(want, t_ext, boundary)
        assert_same(ca.state(), want, f"step {step + 1}")


@settings(max_examples=150, deadline=None)
@given(
    nx=st.sampled_from([1, 2, 63, 64, 65, 130]),
    ny=st.integers(1, 6),
    nz=st.sampled_from([1, 2, 3]),
    boundary=st.sampled_from(["zero", "periodic-xy"]),
    t_ext=st.sampled_from([0, 1, 5]),
    reachable=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_matches_reference(nx, ny, nz, boundary, t_ext, reachable, seed):
    rng = np.random.default_rng(seed)
    shape = (nx, ny, nz)
    start = random_state(rng, shape, t_ext, reachable=reachable)
    assert_follows_reference(CloudAutomaton(shape, t_ext=t_ext, boundary=boundary), start, t_ext, boundary, 12)


@settings(max_examples=40, deadline=None)
@given(
    nz=st.integers(1, 12),
    block_words=st.sampled_from([1, 150, 700]),
    boundary=st.sampled_from(["zero", "periodic-xy"]),
    t_ext=st.sampled_from([0, 3]),
    reachable=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_blocks_match_reference(nz, block_words, boundary, t_ext, reachable, seed):
    """Small z-blocks: block edges must read the old state."""
    rng = np.random.default_rng(seed)
    shape = (70, 5, nz)
    start = random_state(rng, shape, t_ext, reachable=reachable)
    ca = CloudAutomaton(shape, t_ext=t_ext, boundary=boundary, block_words=block_words)
    assert_follows_reference(ca, start, t_ext, boundary, 5)


def test_reachable_states_take_the_fast_lock_path_and_stay_reachable():
    rng = np.random.default_rng(3)
    shape = (65, 6, 7)
    start = random_state(rng, shape, 5, reachable=True)
    ca = CloudAutomaton(shape, t_ext=5, boundary="periodic-xy")
    ca.set_state(**start)
    assert not ca._general  # the invariant holds, so the fast kernel runs
    want = clamped(start, 5)
    for _ in range(30):
        ca.step()
        want = reference.step(want, 5, "periodic-xy")
        state = ca.state()
        locked = state["cld"] & (state["age"] < 5)
        assert not (locked & (state["hum"] | state["act"] | state["ext"])).any()
    assert_same(ca.state(), want)


def test_unreachable_state_takes_the_general_path():
    shape = (5, 5, 5)
    z = np.zeros(shape, bool)
    cld, act = z.copy(), z.copy()
    cld[2, 2, 2] = act[2, 2, 2] = True  # a locked cell about to activate
    ca = CloudAutomaton(shape, t_ext=2)
    ca.set_state(hum=~z, act=act, cld=cld, ext=z)
    assert ca._general
    ca.step()
    s = ca.state()
    assert s["act"][2, 2, 2] and s["hum"][2, 2, 2] and s["cld"][2, 2, 2]  # locked: unchanged
    assert s["act"].sum() == 12  # the 11 neighbors activated, plus the locked cell itself


# ----------------------------------------------------------------------
# by hand
# ----------------------------------------------------------------------
#: f(v)[c] reads v[c + d] for these offsets d
OFFSETS = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1),
           (2, 0, 0), (-2, 0, 0), (0, 2, 0), (0, -2, 0), (0, 0, -2)]  # fmt: skip


def _cells(mask):
    return {tuple(int(i) for i in c) for c in np.argwhere(mask)}


def _activated_by(cells, shape):
    """Cells c with c + d in ``cells`` for some offset d (the ones f turns on)."""
    out = set()
    for c in cells:
        for d in OFFSETS:
            n = tuple(a - b for a, b in zip(c, d))
            if all(0 <= n[i] < shape[i] for i in range(3)):
                out.add(n)
    return out


def test_one_active_cell_in_humid_air_grows_by_the_rules():
    shape = (9, 9, 7)
    z = np.zeros(shape, bool)
    act = z.copy()
    origin = (4, 4, 2)
    act[origin] = True
    ca = CloudAutomaton(shape)
    ca.set_state(hum=~z, act=act, cld=z, ext=z)
    everything = set(itertools.product(*map(range, shape)))

    ca.step()
    s = ca.state()
    act1 = {(3, 4, 2), (5, 4, 2), (2, 4, 2), (6, 4, 2), (4, 3, 2), (4, 5, 2), (4, 2, 2), (4, 6, 2),
            (4, 4, 1), (4, 4, 3), (4, 4, 4)}  # fmt: skip
    assert _cells(s["act"]) == act1
    assert _cells(s["cld"]) == {origin}
    assert _cells(s["hum"]) == everything - {origin}
    assert (4, 4, 0) not in act1  # nothing grows two cells down

    ca.step()
    s = ca.state()
    assert _cells(s["act"]) == _activated_by(act1, shape) - act1 - {origin}
    assert _cells(s["cld"]) == act1 | {origin}
    assert _cells(s["hum"]) == everything - act1 - {origin}
    assert not s["ext"].any() and not s["age"].any()


def test_nothing_grows_downward_by_two_cells():
    shape = (1, 1, 6)
    z = np.zeros(shape, bool)
    act = z.copy()
    act[0, 0, 3] = True
    ca = CloudAutomaton(shape)
    ca.set_state(hum=~z, act=act, cld=z, ext=z)
    ca.step()
    assert ca.state()["act"][0, 0].tolist() == [False, False, True, False, True, True]


def test_an_ext_wave_clears_a_cloud():
    shape = (12, 10, 6)
    z = np.zeros(shape, bool)
    cld, ext = z.copy(), z.copy()
    cld[2:10, 2:8, 1:5] = True
    ext[5, 5, 2] = True
    ca = CloudAutomaton(shape)
    ca.set_state(hum=z, act=z, cld=cld, ext=ext)
    ca.step()
    s = ca.state()
    assert _cells(s["cld"]) == _cells(cld) - {(5, 5, 2)}
    assert _cells(s["ext"]) == _activated_by({(5, 5, 2)}, shape) & _cells(cld)
    for _ in range(20):
        ca.step()
    s = ca.state()
    assert not s["cld"].any() and not s["ext"].any()


def test_locked_cells_do_not_change():
    rng = np.random.default_rng(7)
    shape = (20, 6, 4)
    t_ext = 5
    start = random_state(rng, shape, t_ext)
    start["cld"][:, :3] = True
    start["age"][:, :3] = 0  # locked for the next 5 steps
    ca = CloudAutomaton(shape, t_ext=t_ext)
    ca.set_state(**start)
    for k in range(1, t_ext + 1):
        ca.step()
        s = ca.state()
        for name in BITS:
            np.testing.assert_array_equal(s[name][:, :3], start[name][:, :3])
        assert (s["age"][:, :3] == k).all()
    ca.step()  # unlocked now: active neighbors and ext act again
    s = ca.state()
    changed = any((s[name][:, :3] != start[name][:, :3]).any() for name in BITS)
    assert changed


@pytest.mark.parametrize("boundary", ["zero", "periodic-xy"])
def test_periodic_wraps_x_and_y_but_not_z(boundary):
    shape = (5, 5, 4)
    z = np.zeros(shape, bool)
    act = z.copy()
    act[0, 0, 0] = True
    ca = CloudAutomaton(shape, boundary=boundary)
    ca.set_state(hum=~z, act=act, cld=z, ext=z)
    ca.step()
    a = ca.state()["act"]
    wrapped = [(4, 0, 0), (3, 0, 0), (0, 4, 0), (0, 3, 0)]
    assert all(a[c] == (boundary == "periodic-xy") for c in wrapped)
    assert a[0, 0, 1] and a[0, 0, 2] and not a[0, 0, 3]
