"""``benchmarks/multiple/flux.py``: the P1 flux experiment (issue 30).

Fick's flux of the diffusion's fluence must flow out of a cloud (up through its
lit top, down through its base, outward through its sides), never exceed the
``phi / 3`` that keeps the P1 radiance non-negative, and the variant must be
chosen on the training rows alone.
"""

import numpy as np
import pytest
from benchmark_scripts import load_script

from cavis.metaball import MetaballSet
from cavis.scene import default_scene


@pytest.fixture(scope="module")
def flux():
    load_script("scenes")
    return load_script("flux")


def test_ficks_flux_leaves_a_block_cloud_through_every_face_and_is_limited(flux):
    balls = MetaballSet.from_lattice(np.ones((10, 10, 6), dtype=bool), 2.0)
    scene = default_scene().replace(**{"sun.elevation": 90.0, "optics.kappa": 1.0, "optics.scattering": "multiple"})
    fick, source, origin, spacing = flux.flux(balls, scene)
    from cavis.render.multiple import fluence_field

    phi = fluence_field(balls, scene)[0]
    assert fick.shape == phi.shape + (3,) and np.all(np.isfinite(fick))
    assert np.all(np.linalg.norm(fick, axis=-1) <= phi / 3 * (1 + 1e-9) + 1e-300)
    assert np.all(np.linalg.norm(fick + source, axis=-1) <= phi / 3 * (1 + 1e-9) + 1e-300)
    lo, hi = balls.bounds()
    center = (np.asarray(lo) + np.asarray(hi)) / 2
    i, j, k = np.round((center - origin) / spacing).astype(int)
    column = fick[i, j, :, 2]
    lit = phi[i, j, :] > 1e-3 * phi.max()
    top, bottom = np.flatnonzero(lit)[[-1, 0]]
    assert column[top] > 0 > column[bottom]  # up out of the lit top, down out of the base
    row = fick[:, j, k, 0]
    inside = np.flatnonzero(phi[:, j, k] > 1e-3 * phi.max())
    assert row[inside[0]] < 0 < row[inside[-1]]  # outward through both sides
    # the sun's direction of travel is down: the source's first moment carries light down
    assert source[i, j, k, 2] <= 0


def test_the_variant_is_chosen_on_the_training_rows_alone(flux):
    def row(name, which, errors):
        return {"scene": name, "set": which, **{k: {"corrected": e, "ratio": 1.0} for k, e in zip(flux.VARIANTS, errors)}}

    best_on_training = [0.2, 0.1, 0.3, 0.3, 0.3, 0.3]
    best_on_evaluation = [0.01, 0.9, 0.9, 0.9, 0.9, 0.9]
    rows = [row("a", "training", best_on_training), row("b", "evaluation", best_on_evaluation)]
    assert flux.choose(rows) == flux.VARIANTS[1]
    # a tie on the training mean goes to the lower largest error
    tie = [row("a", "training", [0.2, 0.1, 0.3, 0.3, 0.3, 0.3]), row("c", "training", [0.2, 0.3, 0.3, 0.3, 0.3, 0.1])]
    assert flux.choose(tie) == flux.VARIANTS[0]
