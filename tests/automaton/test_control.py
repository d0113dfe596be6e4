"""Probability fields: reproduction at control points, no overshoot, background, keyframes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cavis.automaton.control import check_control, controls_at, evaluate
from cavis.errors import CavisError
from cavis.scene import ControlPoint, Keyframe

SHAPE = (14, 11, 6)


def _point(position, p, radius):
    return ControlPoint((Keyframe(position=tuple(position), p_hum=p[0], p_act=p[1], p_ext=p[2], radius=radius),))


@settings(max_examples=50, deadline=None)
@given(
    m=st.integers(1, 4),
    unlimited=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_field_reproduces_points_stays_in_range_and_is_background_far_away(m, unlimited, seed):
    rng = np.random.default_rng(seed)
    # control points on distinct lattice points
    flat = rng.choice(np.prod(SHAPE), size=m, replace=False)
    cells = np.stack(np.unravel_index(flat, SHAPE), axis=1)
    p = rng.random((m, 3))
    radius = rng.uniform(1.5, 6.0, m)
    bg = rng.random(3) * 0.5
    control = [_point(c, pi, None if (unlimited and i == 0) else float(r)) for i, (c, pi, r) in enumerate(zip(cells, p, radius))]
    field = evaluate(controls_at(control, 0), bg, SHAPE).dense()
    for c, pi in zip(cells, p):
        np.testing.assert_array_equal(field[tuple(c)], pi)  # reproduced exactly
    lo = np.minimum(p.min(axis=0), bg if not unlimited else p.min(axis=0))
    hi = np.maximum(p.max(axis=0), bg if not unlimited else p.max(axis=0))
    assert (field >= lo - 1e-12).all() and (field <= hi + 1e-12).all()  # no overshoot
    if not unlimited:
        grid = np.stack(np.meshgrid(*map(np.arange, SHAPE), indexing="ij"), axis=-1)
        d = np.linalg.norm(grid[..., None, :] - cells[None, None, None], axis=-1)
        far = (d >= radius).all(axis=-1)
        np.testing.assert_array_equal(field[far], np.broadcast_to(bg, field[far].shape))


def test_a_single_unlimited_point_is_its_value_everywhere():
    field = evaluate(controls_at([_point((3, 3, 3), (0.2, 0.1, 0.05), None)], 0), (0.9, 0.9, 0.9), SHAPE).dense()
    np.testing.assert_allclose(field, np.broadcast_to([0.2, 0.1, 0.05], field.shape))


def test_field_falls_off_smoothly_to_the_background():
    control = [_point((7, 5, 3), (0.8, 0.0, 0.0), 4.0)]
    field = evaluate(controls_at(control, 0), (0.0, 0.0, 0.0), SHAPE).dense()[:, 5, 3, 0]
    along = field[7:12]  # distances 0, 1, 2, 3, 4 from the point
    assert along[0] == 0.8 and along[-1] == 0.0
    assert (np.diff(along) < 0).all()


def test_spacing_and_origin_place_the_points_in_world_units():
    control = [_point((10.0, 20.0, 30.0), (0.5, 0.5, 0.5), 1.0)]
    field = evaluate(controls_at(control, 0), (0, 0, 0), (5, 5, 5), spacing=2.0, origin=(6.0, 16.0, 26.0)).dense()
    assert field[2, 2, 2, 0] == 0.5  # world (10, 20, 30)
    assert field.sum() == pytest.approx(1.5)  # no other cell within 1 world unit


def test_keyframes_interpolate_linearly_and_hold_outside():
    cp = ControlPoint(
        (
            Keyframe(step=10, position=(0, 0, 0), p_hum=0.2, p_act=0.0, p_ext=0.4, radius=2.0),
            Keyframe(step=30, position=(10, 4, 2), p_hum=0.6, p_act=0.1, p_ext=0.0, radius=6.0),
        )
    )
    mid = controls_at([cp], 20)
    np.testing.assert_allclose(mid.position[0], [5, 2, 1])
    np.testing.assert_allclose(mid.p[0], [0.4, 0.05, 0.2])
    assert mid.radius[0] == pytest.approx(4.0)
    np.testing.assert_allclose(controls_at([cp], 0).p[0], [0.2, 0.0, 0.4])
    np.testing.assert_allclose(controls_at([cp], 99).position[0], [10, 4, 2])


def test_radius_in_some_keyframes_only_is_refused():
    cp = ControlPoint((Keyframe(step=0, radius=2.0), Keyframe(step=5, radius=None)))
    with pytest.raises(CavisError, match="radius"):
        check_control([cp])


def test_no_points_means_background_only():
    field = evaluate(controls_at([], 0), (0.1, 0.2, 0.3), SHAPE)
    assert len(field.support) == 0
    np.testing.assert_array_equal(field.dense()[4, 4, 4], [0.1, 0.2, 0.3])
