"""Small scenes and metaball sets shared by the renderer tests."""

import numpy as np

from cavis.metaball import MetaballSet
from cavis.scene import default_scene


def scene(width=33, height=25, **values):
    """The default scene with a small image and the NumPy renderer, plus ``section.key`` overrides."""
    base = {"render.renderer": "numpy", "camera.width": width, "camera.height": height}
    base.update(values)
    return default_scene().replace(**base)


def single(radius=2.0, q=0.8, center=(0.0, 0.0, 0.0)):
    """One metaball, no lattice."""
    return MetaballSet(np.array([center], dtype=float), np.array([q]), radius)


def looking_at(point, distance=30.0, direction=(0.0, 1.0, 0.0), **values):
    """A scene whose camera looks at ``point`` from ``distance`` along ``-direction``."""
    point = np.asarray(point, dtype=float)
    direction = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    up = (0.0, 0.0, 1.0) if abs(direction[2]) < 0.9 else (0.0, 1.0, 0.0)
    return scene(
        **{"camera.position": tuple(point - distance * direction), "camera.focal_point": tuple(point), "camera.up": up},
        **values,
    )


def blob_set(shape=(16, 14, 6), fraction=0.25, seed=1, radius=2.0):
    """A random smooth cloud on a lattice (a stand-in for an automaton state)."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    f = ndimage.gaussian_filter(rng.standard_normal(shape), 1.5)
    cld = f > np.quantile(f, 1 - fraction)
    return MetaballSet.from_lattice(cld, radius, 1.0, (0.0, 0.0, 0.0))


def paper_set(steps=20):
    """The paper scene's metaballs after ``steps`` automaton steps."""
    from cavis.automaton import CloudAutomaton

    sc = default_scene()
    automaton = CloudAutomaton(scene=sc)
    automaton.step(steps)
    return MetaballSet.from_lattice(automaton.state()["cld"], sc.metaball.radius, sc.lattice.spacing, sc.lattice.origin)


def rel_rmse(a, b):
    """Relative RMSE of ``a`` against reference ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def clear_set_caches():
    """Empty the renderers' caches of per-set fields (multiple scattering, the sun pass's convolution).

    A history's expected frames are drawn after it, one at a time from empty
    caches, so that a cache that kept another set's fields cannot pass.
    """
    from cavis.render import setcache

    setcache.clear()


def cloud_layer(width, height, fraction=0.3, distance=45.0, **values):
    """(scene, balls): a blob cloud on a 24x20x6 lattice seen from above its side, as the scene tests draw it."""
    balls = blob_set((24, 20, 6), fraction=fraction, seed=11, radius=2.0)
    center = balls.centers.mean(axis=0)
    sc = looking_at(tuple(center), distance=distance, direction=(0.25, 1.0, -0.3),
                    **{"camera.width": width, "camera.height": height, "render.renderer": "vtk",
                       "background.kind": "gradient", **values})
    return sc, balls
