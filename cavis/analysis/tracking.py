"""Cloud tracks between recorded steps, by overlap, and their lifetimes.

Between two recorded steps, cloud ``a`` (earlier) and cloud ``b`` (later)
*overlap* by the number of cells that hold ``cld`` in both and belong to
``a`` and ``b``. Each cloud's *main partner* on the other side is the one
it overlaps most (ties: the larger cloud, then the lower cloud number).
``b`` continues ``a``'s track when each is the other's main partner; every
other cloud starts a track of its own, born as

``"appeared"``
    overlapping no earlier cloud,
``"split"``
    overlapping one whose track went on in a larger share of it,
``"start"``
    present at the first recorded step (its birth was not seen),

and a track ends as

``"vanished"``
    its cloud overlaps no later cloud,
``"merged"``
    its cloud's main partner (the later cloud it overlaps most) goes on
    without it: continuing another track, or starting a new one if that
    cloud's own main partner is yet another,
``"end"``
    present at the last recorded step (its end was not seen).

Specks (clouds smaller than the minimum size) take no part. A track's
*lifetime* runs from the first recorded step it is seen at to the first
recorded step it is no longer seen at: with a record every step, the number
of steps it lived. Tracks born at ``"start"`` or ending at ``"end"`` are
*censored*: their lifetime is a lower bound (for the last recorded step the
record interval before it stands in for the one after; with one record, the
source's record interval). A track's *kind* (:data:`KINDS`) keeps the
lifetimes of whole clouds apart from those of the pieces of cloud systems:

``"whole"``
    born ``"appeared"`` and ended ``"vanished"``: one cloud's whole life,
``"fragment"``
    born by a ``"split"`` or ended ``"merged"`` (and not censored): a
    lifetime between two changes of a cloud system, shorter than the
    system's own,
``"censored"``
    born at ``"start"`` or ended at ``"end"``.

Overlap tracking assumes the record interval is short against the time a cloud takes to move
its own size.
"""

from __future__ import annotations

import numpy as np

#: how a track begins and ends, in the order of the module docstring
BIRTHS = ("appeared", "split", "start")
#: how a track ends, in the order of the module docstring
ENDS = ("vanished", "merged", "end")
#: the kinds of track, in the order of the module docstring
KINDS = ("whole", "fragment", "censored")


def track_kinds(birth, end):
    """The kind (index into :data:`KINDS`) of tracks with births and ends given as indices into :data:`BIRTHS` and :data:`ENDS`."""
    birth, end = np.asarray(birth), np.asarray(end)
    censored = (birth == BIRTHS.index("start")) | (end == ENDS.index("end"))
    whole = (birth == BIRTHS.index("appeared")) & (end == ENDS.index("vanished"))
    return np.where(censored, KINDS.index("censored"), np.where(whole, KINDS.index("whole"), KINDS.index("fragment")))


def _main_partner(keys, weights, own, other, other_size, n_own):
    """For each cloud of one side, its main partner on the other (0: none)."""
    best = np.zeros(n_own + 1, np.int64)
    if keys.size:
        # sort by own cloud, then overlap, other's size (both descending), other's number
        order = np.lexsort((other, -other_size[other], -weights, own))
        first = np.ones(order.size, bool)
        first[1:] = own[order][1:] != own[order][:-1]
        best[own[order][first]] = other[order][first]
    return best


def overlaps(before, after, n_after):
    """Overlap counts of the clouds of two steps.

    Parameters
    ----------
    before, after : numpy.ndarray of int
        Cloud number of each cell (0 outside clouds and in specks), at the
        same cells in the same order, for the earlier and the later step.
    n_after : int
        Number of clouds of the later step.

    Returns
    -------
    a, b, count : numpy.ndarray of int64
        One entry per overlapping pair: cloud ``a`` of the earlier step,
        cloud ``b`` of the later, and the cells they share.
    """
    both = (before > 0) & (after > 0)
    key = before[both].astype(np.int64) * (n_after + 1) + after[both]
    if key.size == 0:
        empty = np.zeros(0, np.int64)
        return empty, empty, empty
    # clouds are runs of cells: compress equal neighbors before sorting
    edge = np.flatnonzero(np.diff(key)) + 1
    starts = np.concatenate([[0], edge])
    run_key = key[starts]
    run_len = np.diff(np.concatenate([starts, [key.size]]))
    keys, inverse = np.unique(run_key, return_inverse=True)
    count = np.bincount(inverse, weights=run_len).astype(np.int64)
    a, b = np.divmod(keys, n_after + 1)
    return a, b, count


class Tracker:
    """Assigns the clouds of successive recorded steps to tracks.

    Call :meth:`update` once per recorded step, in order, then
    :meth:`lifetimes`.

    Parameters
    ----------
    interval : int, optional
        Steps between records, where known: the interval after the only
        record of a one-record series (default 1).
    """

    def __init__(self, interval=None):
        self._interval = 1 if interval is None else int(interval)
        self._steps = []
        self._track = np.full(1, -1, np.int64)  # track of each cloud of the last step (index 0 unused)
        self._sizes = np.zeros(1, np.int64)
        # per track, grown as tracks begin
        self._first, self._last, self._max, self._birth, self._end = (np.zeros(0, np.int64) for _ in range(5))

    def update(self, step, before, after, sizes):
        """Track the clouds of one more recorded step.

        Parameters
        ----------
        step : int
            This step's number.
        before, after : numpy.ndarray of int
            The previous step's and this step's cloud number at the same
            cells (see :func:`overlaps`; ``before`` is ignored at the first
            step). Cells outside both steps' clouds may be left out.
        sizes : numpy.ndarray of int
            Cells of this step's clouds 1..n (``sizes[0]`` unused).

        Returns
        -------
        numpy.ndarray of int64
            The track (0, 1, ...) of each of this step's clouds 1..n (entry 0 unused, -1).
        """
        n = sizes.size - 1
        first_step = not self._steps
        track = np.full(n + 1, -1, np.int64)  # -1: no track yet
        if first_step:
            birth = np.full(n + 1, BIRTHS.index("start"))
        else:
            n_before = self._sizes.size - 1
            a, b, count = overlaps(before, after, n)
            best_b = _main_partner(a, count, a, b, sizes, n_before)
            best_a = _main_partner(b, count, b, a, self._sizes, n)
            cur = np.arange(1, n + 1)
            pred = best_a[1:]
            goes_on = (pred > 0) & (best_b[pred] == cur)
            track[1:][goes_on] = self._track[pred[goes_on]]
            birth = np.where(best_a > 0, BIRTHS.index("split"), BIRTHS.index("appeared"))
            # earlier clouds whose track did not go on end here
            went_on = np.zeros(n_before + 1, bool)
            went_on[pred[goes_on]] = True
            ended = np.flatnonzero(~went_on[1:]) + 1
            self._end[self._track[ended]] = np.where(
                best_b[ended] > 0, ENDS.index("merged"), ENDS.index("vanished")
            )
        new = np.flatnonzero(track[1:] < 0) + 1
        n_tracks = self._first.size
        track[new] = n_tracks + np.arange(new.size)
        grow = np.zeros(new.size, np.int64)
        self._first = np.concatenate([self._first, grow + step])
        self._last = np.concatenate([self._last, grow])
        self._max = np.concatenate([self._max, grow])
        self._birth = np.concatenate([self._birth, birth[new]])
        self._end = np.concatenate([self._end, grow + ENDS.index("end")])
        seen = track[1:]  # each track holds at most one cloud of a step
        self._last[seen] = step
        self._max[seen] = np.maximum(self._max[seen], sizes[1:])
        self._steps.append(step)
        self._track, self._sizes = track, np.asarray(sizes, np.int64)
        return track

    def lifetimes(self, steps_per_second=None):
        """Return one row per track.

        Parameters
        ----------
        steps_per_second : float, optional
            Adds ``lifetime_s``, the lifetime in seconds.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``track``; columns ``first_step``, ``last_step``,
            ``lifetime`` (steps), [``lifetime_s``], ``max_size`` (cells),
            ``birth``, ``end`` (the names of :data:`BIRTHS` and
            :data:`~cavis.analysis.tracking.ENDS`), ``kind`` (of
            :data:`KINDS`), ``censored``.
        """
        import pandas as pd

        steps = np.asarray(self._steps, np.int64)
        first, last, birth, end = self._first, self._last, self._birth, self._end
        if steps.size > 1:
            after = np.append(steps[1:], steps[-1] + (steps[-1] - steps[-2]))
        else:
            after = steps + self._interval
        following = after[np.searchsorted(steps, last)] if steps.size else last
        table = pd.DataFrame(
            {
                "first_step": first,
                "last_step": last,
                "lifetime": following - first,
                "max_size": self._max,
                "birth": pd.Categorical.from_codes(birth, BIRTHS),
                "end": pd.Categorical.from_codes(end, ENDS),
            },
            index=pd.RangeIndex(first.size, name="track"),
        )
        if steps_per_second is not None:
            table.insert(3, "lifetime_s", table["lifetime"] / float(steps_per_second))
        kinds = track_kinds(birth, end)
        table["kind"] = pd.Categorical.from_codes(kinds, KINDS)
        table["censored"] = kinds == KINDS.index("censored")
        return table
