"""State and series files: round trips and every bad input."""

from __future__ import annotations

import numpy as np
import pytest

from cavis.automaton import load_series, load_state, save_series, save_state
from cavis.errors import CavisError

from .states import random_state


def _state(shape=(5, 4, 3), seed=0):
    return random_state(np.random.default_rng(seed), shape, 5)


def test_state_round_trip(tmp_path):
    state = _state()
    save_state(tmp_path / "s.npz", state)
    back = load_state(tmp_path / "s.npz")
    assert set(back) == {"hum", "act", "cld", "ext", "age"} and back["age"].dtype == np.uint16
    for key in state:
        np.testing.assert_array_equal(back[key], state[key])
    assert [p.name for p in tmp_path.iterdir()] == ["s.npz"]  # no temporary left


def test_age_defaults_to_zero(tmp_path):
    state = _state()
    del state["age"]
    np.savez(tmp_path / "s.npz", **state)
    assert not load_state(tmp_path / "s.npz")["age"].any()


def _bad(state, **change):
    out = dict(state)
    for key, value in change.items():
        if value is None:
            out.pop(key)
        else:
            out[key] = value
    return out


@pytest.mark.parametrize(
    "change, message",
    [
        ({"hum": None}, "missing key 'hum'"),
        ({"humm": np.zeros((5, 4, 3), bool)}, "unknown key 'humm'"),
        ({"act": np.zeros((5, 4, 2), bool)}, "shape"),
        ({"cld": np.zeros((5, 4, 3), np.uint8)}, "boolean"),
        ({"ext": np.zeros((5, 4), bool)}, "3-dimensional"),
        ({"age": np.zeros((5, 4, 3), float)}, "integer"),
        ({"age": -np.ones((5, 4, 3), np.int32)}, ">= 0"),
    ],
)
def test_bad_state_files(tmp_path, change, message):
    np.savez(tmp_path / "s.npz", **_bad(_state(), **change))
    with pytest.raises(CavisError, match=message):
        load_state(tmp_path / "s.npz")


def test_zero_size_refused(tmp_path):
    z = np.zeros((0, 4, 3), bool)
    np.savez(tmp_path / "s.npz", hum=z, act=z, cld=z, ext=z)
    with pytest.raises(CavisError, match="sizes must be >= 1"):
        load_state(tmp_path / "s.npz")


def test_unreadable_files(tmp_path):
    with pytest.raises(CavisError, match="no such file"):
        load_state(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(CavisError, match="not a valid .npz"):
        load_state(tmp_path / "junk.npz")


def test_save_refuses_bad_state_and_leaves_nothing(tmp_path):
    with pytest.raises(CavisError, match="boolean"):
        save_state(tmp_path / "s.npz", _bad(_state(), hum=np.zeros((5, 4, 3), int)))
    assert not list(tmp_path.iterdir())


def test_series_round_trip(tmp_path):
    states = [_state((70, 3, 2), seed) for seed in range(4)]
    save_series(tmp_path / "series.npz", [0, 5, 10, 15], states)
    steps, back = load_series(tmp_path / "series.npz")
    assert steps.tolist() == [0, 5, 10, 15]
    for a, b in zip(states, back):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    with np.load(tmp_path / "series.npz") as npz:  # stored packed
        assert npz["cld"].shape == (4, 2, 3, 2) and npz["cld"].dtype == np.uint64


def test_series_refuses_other_files(tmp_path):
    save_state(tmp_path / "s.npz", _state())
    with pytest.raises(CavisError, match="not a cavis series"):
        load_series(tmp_path / "s.npz")
