"""The cloud automaton: bit-plane state, the rules, seeding from control points."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import CavisError
from ..limits import MAX_SEED, check_seed, check_shape, check_t_ext
from ..limits import automaton_bytes as estimate_bytes  # its public name here; the scene checks it too
from ..scene import Scene, Seeding
from . import rules
from .bitplane import public_view, to_internal, unpack, unpack_zyx, pack, words_per_row, HALO
from .control import check_control, controls_at, evaluate
from .seeding import SeedPlan, SeedTarget

_NAMES = ("hum", "act", "cld", "ext")
_INDEX = {"act": rules.ACT, "ext": rules.EXT, "hum": rules.HUM, "cld": rules.CLD}
#: draws of later steps made at once when the plan is fixed (see CloudAutomaton._draw)
BATCH_BITS = 8192
BATCH_STEPS = 64


def _check_boundary(boundary):
    if boundary not in rules.BOUNDARIES:
        raise CavisError(f"unknown boundary {boundary!r} (known: {', '.join(rules.BOUNDARIES)})")
    return boundary


class CloudAutomaton:
    """The cellular automaton of Dobashi, Nishita and Okita on bit-planes.

    Each cell holds ``hum``, ``act``, ``cld``, ``ext`` and ``age``. Every step applies the
    rules (:mod:`cavis.automaton.rules`), then seeds from the control points
    (:mod:`cavis.automaton.control`, :mod:`cavis.automaton.seeding`), as construction does
    (docs/method.md, 'The automaton'). Without a scene every probability is 0 and a run is
    deterministic.

    Parameters
    ----------
    shape : tuple of int, optional
        (nx, ny, nz), each >= 1; default ``scene.lattice.shape``.
    t_ext : int, optional
        Lifetime T_ext >= 0 (0: the plain rules); default from the scene, else 0.
    boundary : {"zero", "periodic-xy"}, optional
        Default from the scene, else ``"zero"``.
    seed : int, optional
        Seed in [0, 2**63 - 1] of the ``numpy.random.Generator``; default
        ``scene.seeding.seed``, else one drawn from fresh entropy (and kept in
        ``seed``). One scene and seed always give the same states.
    scene : cavis.scene.Scene, optional
        Gives the values above that are not passed, the control points,
        background probabilities, spacing and origin.
    block_words : int, optional
        Words per plane in one z-block of the kernel (a tuning knob; default
        :data:`cavis.limits.BLOCK_WORDS`).

    Attributes
    ----------
    shape : tuple of int
    t : int
        Steps taken.
    t_ext : int
    boundary : str
    seed : int
        The seed used (drawn at construction where none was given).
    scene : cavis.scene.Scene
        The effective scene (read-only): ``CloudAutomaton(scene=ca.scene)``
        gives the same states as ``ca``.

    Examples
    --------
    >>> import numpy as np
    >>> ca = CloudAutomaton((8, 8, 4))
    >>> z = np.zeros((8, 8, 4), bool); hum = ~z; act = z.copy(); act[4, 4, 1] = True
    >>> ca.set_state(hum=hum, act=act, cld=z, ext=z)
    >>> ca.step()
    >>> int(ca.state()["act"].sum()), int(ca.state()["cld"].sum())
    (11, 1)
    """

    def __init__(
        self, shape=None, *, t_ext=None, boundary=None, seed=None, scene=None, block_words=None
    ):
        lattice = scene.lattice if scene is not None else None
        if shape is None:
            if lattice is None:
                raise CavisError("CloudAutomaton needs a shape or a scene")
            shape = lattice.shape
        self.shape = check_shape(shape, "lattice shape")
        self.t_ext = check_t_ext(t_ext if t_ext is not None else (lattice.t_ext if lattice else 0), "t_ext")
        self.boundary = _check_boundary(boundary if boundary is not None else (lattice.boundary if lattice else "zero"))
        if seed is None and scene is not None:
            seed = scene.seeding.seed
        if seed is None:  # drawn here, so that the run can be repeated from its scene
            seed = int(np.random.SeedSequence().entropy) % (MAX_SEED + 1)
        self.seed = check_seed(seed, "seed")
        self._rng = np.random.default_rng(self.seed)
        self._scene = scene
        self._control = tuple(scene.seeding.control) if scene is not None else ()
        check_control(self._control)
        self._background = tuple(scene.seeding.background) if scene is not None else (0.0, 0.0, 0.0)
        self._spacing = lattice.spacing if lattice else 1.0
        self._origin = tuple(lattice.origin) if lattice else (0.0, 0.0, 0.0)
        self._kernel = kernel = rules.StepKernel(
            self.shape, self.t_ext, self.boundary == "periodic-xy",
            block_words=rules.BLOCK_WORDS if block_words is None else block_words,
        )
        planes = kernel.allocate(2 * kernel.nplanes + kernel.t_ext)
        n = kernel.nplanes
        self._states = (planes[:n], planes[n : 2 * n])
        # the age ring's planes, as fixed views: the kernel's compiled runs know them by identity
        self._ring = list(planes[2 * n :])
        self._target = SeedTarget(self.shape, self.t_ext)
        self._src = 0  # the current state is self._states[self._src]
        # the clouds formed k steps ago, k < T_ext, are ring plane (head + k) % T_ext
        self._head = 0
        self._general = False
        self._controls = None
        self._plan = None
        self._plan_t = 0
        # from this step on the control points no longer move
        self._static_from = max((cp.keyframes[-1].step for cp in self._control), default=0)
        self.t = 0
        self._drawn = []  # drawn strata of the coming steps, last step first
        if not self._plan_at(0).empty:
            self._seed(self._src, self._draw())

    def __repr__(self):
        cld = int(np.bitwise_count(public_view(self._cur[rules.CLD], self.shape[1])).sum())
        return (f"CloudAutomaton({'x'.join(map(str, self.shape))}, t_ext={self.t_ext}, {self.boundary}, "
                f"t={self.t}, {cld} cloud cells)")

    # ------------------------------------------------------------------
    @property
    def scene(self):
        """The effective scene: ``CloudAutomaton(scene=ca.scene)`` gives the same states.

        The scene given (default: :class:`~cavis.scene.Scene` with no
        control points and background probabilities 0) with the lattice's
        shape, T_ext and boundary those of this automaton (the constructor's
        arguments win) and ``seeding.seed`` the seed used.
        """
        base = self._scene if self._scene is not None else Scene(seeding=Seeding(background=(0.0, 0.0, 0.0), control=()))
        lattice = dataclasses.replace(base.lattice, shape=self.shape, spacing=self._spacing, origin=self._origin,
                                      t_ext=self.t_ext, boundary=self.boundary)
        return dataclasses.replace(base, lattice=lattice, seeding=dataclasses.replace(base.seeding, seed=self.seed))

    @property
    def _cur(self):
        """The current state array."""
        return self._states[self._src]

    def _seed(self, src, strata):
        """Set the bits at ``strata`` (sorted positions, see :mod:`.seeding`) in state ``src``."""
        flat = self._states[src].reshape(-1)
        for pos in strata:
            self._target.apply(flat, pos)

    def set_state(self, *, hum, act, cld, ext, age=None):
        """Replace the state (``t`` is kept; nothing is seeded).

        Parameters
        ----------
        hum, act, cld, ext : array_like of bool, shape (nx, ny, nz)
        age : array_like of int, optional
            Steps in a row with ``cld = 1``; 0 where absent. Values above T_ext
            are held at T_ext (as the rules would); negative values are refused.

        Raises
        ------
        CavisError
            Wrong shape or dtype, or negative age.
        """
        given = {"hum": hum, "act": act, "cld": cld, "ext": ext}
        cells = {}
        for name, value in given.items():
            value = np.asarray(value)
            if value.dtype != bool:
                raise CavisError(f"state: {name!r} must be a boolean array, got dtype {value.dtype}")
            if value.shape != self.shape:
                raise CavisError(f"state: {name!r} has shape {value.shape}, the lattice is {self.shape}")
            cells[name] = value
        if age is None:
            age = np.zeros(self.shape, np.int64)
        else:
            age = np.asarray(age)
            if not np.issubdtype(age.dtype, np.integer):
                raise CavisError(f"state: 'age' must be an integer array, got dtype {age.dtype}")
            if age.shape != self.shape:
                raise CavisError(f"state: 'age' has shape {age.shape}, the lattice is {self.shape}")
            if age.size and age.min() < 0:
                raise CavisError("state: 'age' must be >= 0")
        cur = self._cur
        cur[...] = 0
        for name, value in cells.items():
            to_internal(pack(value), cur[_INDEX[name]])
        if self.t_ext > 0:
            age = np.minimum(age, self.t_ext)
            locked = cells["cld"] & (age < self.t_ext)
            to_internal(pack(locked), cur[rules.LOCK])
            self._head = 0
            for k in range(self.t_ext):
                to_internal(pack(cells["cld"] & (age == k)), self._ring[k])
            self._general = bool((locked & (cells["hum"] | cells["act"] | cells["ext"])).any())

    def step(self, n=1):
        """Advance ``n`` steps: the rules, then seeding, each step.

        Parameters
        ----------
        n : int
            Number of steps (>= 0).

        Raises
        ------
        CavisError
            Bad ``n``.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise CavisError(f"steps must be an integer >= 0, got {n!r}")
        kernel = self._kernel
        for _ in range(int(n)):
            plan = self._plan_at(self.t + 1)
            oldest = (self._head - 1) % self.t_ext if self.t_ext > 0 else None
            cur, nxt = self._states[self._src], self._states[1 - self._src]
            kernel.refresh_halo(cur)
            kernel.run(cur, nxt, None if oldest is None else self._ring[oldest], 0, kernel.nz,
                       general=self._general)
            if not plan.empty:
                self._seed(1 - self._src, self._draw())
            if oldest is not None:
                self._head = oldest  # it now holds the newest clouds
            self._src = 1 - self._src
            self.t += 1

    def state(self, *, layout="xyz"):
        """Return the state as arrays shaped (nx, ny, nz).

        Parameters
        ----------
        layout : {"xyz", "zyx"}
            ``"zyx"``: arrays shaped (nz, ny, nx) instead, the planes' own
            order and a run file's (no transpose: faster on large lattices).

        Returns
        -------
        dict
            Bool arrays ``hum, act, cld, ext`` and uint16 ``age`` (C order).
        """
        if layout not in ("xyz", "zyx"):
            raise CavisError(f"state: layout must be 'xyz' or 'zyx', got {layout!r}")
        nx, ny = self.shape[:2]
        get = unpack if layout == "xyz" else unpack_zyx
        out = {name: get(public_view(self._cur[_INDEX[name]], ny), nx) for name in _NAMES}
        age = np.zeros(out["cld"].shape, np.uint16)
        if self.t_ext > 0:
            age[out["cld"]] = self.t_ext
            for k in range(self.t_ext):
                age[get(public_view(self._ring[(self._head + k) % self.t_ext], ny), nx)] = k
        out["age"] = age
        return out

    @property
    def planes(self):
        """Read-only packed views ``(nz, ny, nw)`` of ``hum, act, cld, ext`` (see :mod:`.bitplane`).

        The views show the current state and are invalid after the next
        :meth:`step`: fetch them again (or copy them) after stepping.
        """
        out = {}
        for name in _NAMES:
            view = public_view(self._cur[_INDEX[name]], self.shape[1])
            view.flags.writeable = False
            out[name] = view
        return out

    def field(self, t=None):
        """The probability field at step ``t`` (default: now).

        Returns
        -------
        cavis.automaton.control.Field
        """
        controls = controls_at(self._control, self.t if t is None else t)
        return evaluate(controls, self._background, self.shape, self._spacing, self._origin)

    # ------------------------------------------------------------------
    def _draw(self):
        """The positions to seed at the step the current plan was made for.

        Past the last keyframe the plan no longer changes, and the draws of
        the next :data:`BATCH_BITS` / (bits a step) steps (at most
        :data:`BATCH_STEPS`) are made at once: on a small lattice a step
        chooses a few hundred bits and the NumPy calls of a draw would cost
        more than the bits. The batches start at fixed steps, so the
        states do not depend on how :meth:`step` is called.
        """
        if not self._drawn:
            steps = 1
            if self._plan_t >= self._static_from:
                steps = int(min(BATCH_STEPS, max(1, BATCH_BITS // max(self._plan.expected, 1.0))))
            self._drawn = self._plan.draw(self._rng, steps)[::-1]
        return self._drawn.pop()

    def _plan_at(self, t):
        """The seed plan of the field at step ``t`` (rebuilt only when the controls change)."""
        if self._plan is not None and self._plan_t >= self._static_from and t >= self._plan_t:
            return self._plan  # past the last keyframe nothing moves
        self._plan_t = t
        controls = controls_at(self._control, t)
        if not controls.same_as(self._controls):
            field = evaluate(controls, self._background, self.shape, self._spacing, self._origin)
            self._plan = SeedPlan(field)
            self._controls = controls
        return self._plan
