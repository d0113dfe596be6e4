"""A slow, plain-NumPy reference of the per-step statistics, written from their definitions.

Independent of :mod:`cavis.analysis.stats`: states shaped (nx, ny, nz), tops
by scanning each column, clouds by breadth-first flood fill, q from
:func:`cavis.metaball.center_density` (tested against its own reference).
"""

from __future__ import annotations

from collections import deque

import numpy as np

STATES = ("hum", "act", "cld", "ext")

#: a cell's neighbors: the offsets of its 6 faces, or of all 26 cells of its 3x3x3 block but itself
NEIGHBORS = {
    6: [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)],
    26: [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)],
}


def flood_fill(cld, periodic, connectivity=6):
    """Sizes of the connected components, largest first, and a label array (0 outside).

    Breadth-first search over the :data:`NEIGHBORS` of each cell; with
    ``periodic`` the x and y offsets wrap.
    """
    nx, ny, nz = cld.shape
    labels = np.zeros(cld.shape, np.int64)
    sizes = []
    for start in zip(*np.nonzero(cld)):
        if labels[start]:
            continue
        sizes.append(0)
        labels[start] = len(sizes)
        queue = deque([start])
        while queue:
            i, j, k = queue.popleft()
            sizes[-1] += 1
            for di, dj, dk in NEIGHBORS[connectivity]:
                a, b, c = i + di, j + dj, k + dk
                if periodic:
                    a, b = a % nx, b % ny
                if 0 <= a < nx and 0 <= b < ny and 0 <= c < nz and cld[a, b, c] and not labels[a, b, c]:
                    labels[a, b, c] = len(sizes)
                    queue.append((a, b, c))
    return sorted(sizes, reverse=True), labels


def reference_row(state, *, radius, spacing, origin, periodic, min_size, rate=4.0, step=0, connectivity=6):
    """The per-step columns for one state."""
    from cavis.metaball import center_density

    cld = np.asarray(state["cld"], bool)
    nx, ny, nz = cld.shape
    counts = {n: int(np.asarray(state[n], bool).sum()) for n in STATES}
    tops = []
    for i in range(nx):
        for j in range(ny):
            ks = np.flatnonzero(cld[i, j])
            if ks.size:
                tops.append(ks.max())
    sizes, _ = flood_fill(cld, periodic, connectivity)
    clouds = [s for s in sizes if s >= min_size]
    q = center_density(cld, radius / spacing)
    return dict(
        time=step / rate,
        **counts,
        cover=len(tops) / (nx * ny),
        volume_fraction=counts["cld"] / cld.size,
        n_metaballs=int((q > 0).sum()),
        mean_q=float(q[q > 0].mean()) if (q > 0).any() else float("nan"),
        top_mean=origin[2] + spacing * float(np.mean(tops)) if tops else float("nan"),
        top_max=origin[2] + spacing * max(tops) if tops else float("nan"),
        at_ceiling=bool(cld[:, :, -1].any()),
        n_clouds=len(clouds),
        size_mean=float(np.mean(clouds)) if clouds else float("nan"),
        size_max=max(clouds, default=0),
        n_specks=len(sizes) - len(clouds),
        speck_cells=sum(s for s in sizes if s < min_size),
    )


def reference_clouds(cld, *, spacing, origin_z, periodic, connectivity, min_size):
    """(size, base, top) of each cloud of a (nx, ny, nz) lattice, sorted: its cells, the world z of its lowest and highest."""
    _, labels = flood_fill(cld, periodic, connectivity)
    out = []
    for label in range(1, labels.max(initial=0) + 1):
        k = np.nonzero(labels == label)[2]
        if k.size >= min_size:
            out.append((k.size, origin_z + spacing * k.min(), origin_z + spacing * k.max()))
    return sorted(out)


def reference_profile(cld, *, spacing, origin_z):
    """(z, cells, cloud_fraction) of each layer k of a (nx, ny, nz) lattice, from the bottom up."""
    nx, ny, nz = cld.shape
    return [(origin_z + spacing * k, int(cld[:, :, k].sum()), cld[:, :, k].sum() / (nx * ny)) for k in range(nz)]


def reference_heights(clouds, profiles, *, spacing, origin_z, nz):
    """(z, cloud_fraction, bases, tops, base_fraction, top_fraction) per layer, over every step.

    ``clouds``: the :func:`reference_clouds` of each step, ``profiles``: their
    :func:`reference_profile`. A cloud's base (top) lies in layer k where its
    lowest (highest) world z is that layer's.
    """
    pooled = [c for step in clouds for c in step]
    rows = []
    for k in range(nz):
        z = origin_z + spacing * k
        bases = sum(1 for _, base, _ in pooled if base == z)
        tops = sum(1 for _, _, top in pooled if top == z)
        mean = float(np.mean([profile[k][2] for profile in profiles]))
        share = (bases / len(pooled), tops / len(pooled)) if pooled else (float("nan"), float("nan"))
        rows.append((z, mean, bases, tops, *share))
    return rows
