"""Seeding: fractions match p, p = 0 draws nothing, locked cells are skipped, seeds repeat."""

from __future__ import annotations

import numpy as np
import pytest

from cavis.automaton import CloudAutomaton
from cavis.automaton.control import controls_at, evaluate
from cavis.automaton.seeding import SeedPlan, bernoulli_positions
from cavis.scene import ControlPoint, Keyframe, Lattice, Scene, Seeding


def _scene(shape, background=(0.0, 0.0, 0.0), control=(), t_ext=0, seed=1):
    return Scene(lattice=Lattice(shape=shape, t_ext=t_ext), seeding=Seeding(seed=seed, background=background, control=control))


def _binomial_tail(counts, trials, p):
    """Smallest two-sided binomial tail of ``counts`` over ``trials`` draws at ``p``, times the cells (Bonferroni).

    Exact tails: a normal z misjudges cells chosen a few times (p ~ 1e-4 over
    thousands of trials).
    """
    from scipy.stats import binom

    tail = np.minimum(binom.cdf(counts, trials, p), binom.sf(counts - 1, trials, p))
    return float(tail.min()) * 2 * len(tail)


def _within(count, n, p, sigmas=5.0):
    return abs(count - n * p) <= sigmas * np.sqrt(n * p * (1 - p)) + 1


@pytest.mark.parametrize("p", [0.0, 1e-4, 0.03, 0.5, 1.0])
def test_bernoulli_positions(p):
    rng = np.random.default_rng(5)
    n = 200_000
    pos = bernoulli_positions(rng, n, p)
    assert pos.dtype == np.int64
    assert (np.diff(pos) > 0).all() and (len(pos) == 0 or (pos[0] >= 0 and pos[-1] < n))
    assert _within(len(pos), n, p)
    if 0 < p < 1:  # gaps are geometric: their mean is 1 / p
        gaps = np.diff(pos)
        assert abs(gaps.mean() * p - 1) < 5 * np.sqrt(1 - p) / np.sqrt(len(gaps))


def test_seeded_fractions_match_the_background():
    shape = (64, 50, 20)
    ca = CloudAutomaton(scene=_scene(shape, background=(0.2, 0.05, 0.01)))
    s = ca.state()  # seeded once at the start
    n = np.prod(shape)
    for name, p in (("hum", 0.2), ("act", 0.05), ("ext", 0.01)):
        assert _within(int(s[name].sum()), n, p), name
    assert not s["cld"].any()


def test_non_uniform_field_is_reached_by_thinning():
    shape = (12, 12, 4)
    control = (
        ControlPoint((Keyframe(position=(3, 3, 1), p_hum=0.6, p_act=0.1, p_ext=0.0, radius=4.0),)),
        ControlPoint((Keyframe(position=(9, 8, 2), p_hum=0.05, p_act=0.3, p_ext=0.2, radius=5.0),)),
    )
    field = evaluate(controls_at(control, 0), (0.02, 0.0, 0.01), shape)
    plan = SeedPlan(field)
    rng = np.random.default_rng(11)
    trials = 3000
    counts = np.zeros((3, np.prod(shape)))
    for _ in range(trials):
        drawn = plan.draw(rng)[0]
        for pos in drawn:
            assert (np.diff(pos) > 0).all()  # sorted and distinct
        pos = np.concatenate(drawn)
        assert len(np.unique(pos)) == len(pos)  # the strata are disjoint
        layer = shape[0] * shape[1]  # positions are x + nx * (y + ny * (ch + 3 z))
        q = pos // layer
        np.add.at(counts, (q % 3, pos % layer + layer * (q // 3)), 1)
    want = field.dense().transpose(2, 1, 0, 3).reshape(-1, 3).T  # flat x + nx (y + ny z)
    assert (counts[want == 0] == 0).all()  # p = 0 cells are never chosen
    assert _binomial_tail(counts[want > 0], trials, want[want > 0]) > 1e-3


def test_zero_probability_draws_nothing_and_uses_no_random_numbers():
    shape = (40, 40, 8)
    control = (ControlPoint((Keyframe(position=(5, 5, 5), radius=3.0),)),)  # all p = 0
    ca = CloudAutomaton(scene=_scene(shape, control=control))
    before = ca._rng.bit_generator.state
    z = np.zeros(shape, bool)
    ca.set_state(hum=~z, act=z, cld=z, ext=z)
    ca.step(5)
    assert ca._rng.bit_generator.state == before
    assert not ca.state()["act"].any()


def test_seeded_cells_lie_in_the_support():
    shape = (60, 60, 6)
    control = (ControlPoint((Keyframe(position=(10, 10, 2), p_hum=0.5, p_act=0.5, p_ext=0.5, radius=3.0),)),)
    ca = CloudAutomaton(scene=_scene(shape, control=control))
    s = ca.state()
    grid = np.stack(np.meshgrid(*map(np.arange, shape), indexing="ij"), axis=-1)
    near = np.linalg.norm(grid - np.array([10, 10, 2]), axis=-1) < 3.0
    for name in ("hum", "act", "ext"):
        assert s[name].any() and not (s[name] & ~near).any()


def test_locked_cells_are_not_seeded():
    shape = (30, 30, 6)
    t_ext = 4
    ca = CloudAutomaton(scene=_scene(shape, background=(0.5, 0.5, 0.5), t_ext=t_ext))
    z = np.zeros(shape, bool)
    cld = z.copy()
    cld[:, :15] = True  # fresh clouds, locked for t_ext steps
    ca.set_state(hum=z, act=z, cld=cld, ext=z)
    for _ in range(t_ext - 1):
        ca.step()
        s = ca.state()
        assert not (s["hum"] | s["act"] | s["ext"])[:, :15].any()
        assert s["hum"][:, 15:].any()
    ca.step()  # age reaches t_ext: unlocked, seeded again
    assert ca.state()["hum"][:, :15].any()


def test_same_seed_same_states_other_seed_other_states():
    shape = (32, 32, 8)
    control = (
        ControlPoint(
            (
                Keyframe(step=0, position=(5, 5, 2), p_hum=0.3, p_act=0.01, p_ext=0.005, radius=8.0),
                Keyframe(step=10, position=(25, 20, 3), p_hum=0.2, p_act=0.02, p_ext=0.01, radius=10.0),
            )
        ),
    )
    runs = []
    for seed in (4, 4, 5):
        ca = CloudAutomaton(scene=_scene(shape, control=control, t_ext=3, seed=seed))
        ca.step(12)
        runs.append(ca.state())
    for key in runs[0]:
        np.testing.assert_array_equal(runs[0][key], runs[1][key])
    assert any((runs[0][k] != runs[2][k]).any() for k in ("hum", "act", "cld", "ext"))


def test_moving_point_moves_the_field():
    shape = (40, 8, 2)
    control = (
        ControlPoint(
            (
                Keyframe(step=0, position=(5, 4, 0), p_hum=1.0, radius=3.0),
                Keyframe(step=10, position=(35, 4, 0), p_hum=1.0, radius=3.0),
            )
        ),
    )
    ca = CloudAutomaton(scene=_scene(shape, control=control))
    assert np.argwhere(ca.state()["hum"])[:, 0].max() < 8
    for t, x in ((0, 5), (5, 20), (10, 35), (15, 35)):
        p = ca.field(t).dense()[..., 0]
        assert p[x, 4, 0] == 1.0 and p[x - 3, 4, 0] == 0.0 and p[x + 3 if x + 3 < 40 else x - 3, 4, 0] == 0.0


@pytest.mark.parametrize("background", [(0.02, 0.0, 0.01), (0.01, 0.01, 0.01)])
def test_batched_draws_have_the_statistics_of_single_steps(background):
    """Many steps drawn as one sequence: each step's bits are Bernoulli(p) per cell, independent of the others."""
    shape = (12, 10, 3)
    control = (ControlPoint((Keyframe(position=(3, 3, 1), p_hum=0.4, p_act=0.1, p_ext=0.0, radius=3.0),)),)
    field = evaluate(controls_at(control, 0), background, shape)
    plan = SeedPlan(field)
    rng = np.random.default_rng(2)
    steps, batches = 7, 800
    n = np.prod(shape)
    layer = shape[0] * shape[1]
    counts = np.zeros((steps, 3, n))
    for _ in range(batches):
        drawn = plan.draw(rng, steps)
        assert len(drawn) == steps
        for k, strata in enumerate(drawn):
            pos = np.concatenate(strata)
            assert len(np.unique(pos)) == len(pos) and (pos >= 0).all() and (pos < 3 * n).all()
            q = pos // layer
            np.add.at(counts[k], (q % 3, pos % layer + layer * (q // 3)), 1)
    want = np.broadcast_to(field.dense().transpose(2, 1, 0, 3).reshape(-1, 3).T, counts.shape)
    assert (counts[want == 0] == 0).all()
    assert _binomial_tail(counts[want > 0], batches, want[want > 0]) > 1e-3
    assert abs(plan.expected - want[0].sum()) < 1e-9 * want[0].sum()  # one step


def test_states_do_not_depend_on_how_steps_are_asked_for():
    """Draws of later steps are made in batches at fixed steps: step(12) equals twelve step()."""
    shape = (40, 30, 6)
    control = (ControlPoint((Keyframe(step=0, position=(5, 5, 2), p_hum=0.3, p_act=0.02, radius=8.0),
                             Keyframe(step=4, position=(30, 20, 3), p_hum=0.2, p_act=0.01, radius=6.0))),)
    scene = _scene(shape, background=(0.001, 0.0005, 0.0002), control=control, t_ext=2, seed=9)
    a, b = CloudAutomaton(scene=scene), CloudAutomaton(scene=scene)
    a.step(12)
    for _ in range(5):
        b.step()
    b.step(7)
    for name, value in a.state().items():
        np.testing.assert_array_equal(value, b.state()[name], err_msg=name)
    assert a._rng.bit_generator.state == b._rng.bit_generator.state


@pytest.mark.parametrize("tables", [True, False])
@pytest.mark.parametrize("small", [0, 1 << 30])
@pytest.mark.parametrize("shape", [(70, 9, 5), (130, 7, 3), (64, 3, 2)])
def test_seed_target_sets_exactly_the_unlocked_bits(monkeypatch, tables, small, shape):
    """Against a plain loop over positions: every path (lookup table or row tables, fancy |= or ufunc.at)."""
    from cavis.automaton import rules, seeding
    from cavis.automaton.bitplane import pack, to_internal, unpack, public_view

    monkeypatch.setattr(seeding, "TABLE_POSITIONS", 1 << 30 if tables else 0)
    monkeypatch.setattr(seeding, "SMALL", small)
    nx, ny, nz = shape
    rng = np.random.default_rng(4)
    kernel = rules.StepKernel(shape, 3, False)
    state = kernel.allocate()
    locked = rng.random(shape) < 0.3
    to_internal(pack(locked), state[rules.LOCK])
    n = nx * ny * nz
    pos = np.flatnonzero(rng.random(3 * n) < 0.4)  # dense: many bits share a word
    seeding.SeedTarget(shape, 3).apply(state.reshape(-1), pos)
    want = np.zeros((3,) + shape, bool)
    for p in pos:  # p = x + nx * (y + ny * (ch + 3 z))
        x, rest = p % nx, p // nx
        y, rest = rest % ny, rest // ny
        ch, z = rest % 3, rest // 3
        want[ch, x, y, z] = not locked[x, y, z]
    for ch, plane in enumerate((rules.HUM, rules.ACT, rules.EXT)):
        np.testing.assert_array_equal(unpack(public_view(state[plane], ny), nx), want[ch])
    assert not state[rules.CLD].any()
