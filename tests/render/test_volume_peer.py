"""The add_volume peer of the render benchmark draws the clouds over the sky."""

import numpy as np
import pytest

import cavis
from cavis.gl import available_backends
from cavis.metaball import MetaballSet

pytestmark = [pytest.mark.gl, pytest.mark.skipif(not available_backends(), reason="no OpenGL library")]


def test_volume_peer_shows_clouds_where_they_are_and_sky_elsewhere():
    from cavis.bench._volume import VolumePeer

    scene = cavis.default_scene()
    ca = cavis.CloudAutomaton(scene=scene)
    ca.step(20)
    balls = MetaballSet.from_lattice(ca.state()["cld"], scene.metaball.radius, spacing=scene.lattice.spacing,
                                     origin=scene.lattice.origin)
    peer = VolumePeer(scene)
    clouds = peer.render(balls)
    empty = np.zeros(scene.lattice.shape, bool)
    sky = peer.render(MetaballSet.from_lattice(empty, scene.metaball.radius, spacing=scene.lattice.spacing,
                                               origin=scene.lattice.origin))
    assert clouds.shape == sky.shape == (scene.camera.height, scene.camera.width, 3)
    assert np.isfinite(clouds).all() and np.isfinite(sky).all()
    changed = np.abs(clouds - sky).max(axis=2) > 1e-3
    assert 0.02 < changed.mean() < 0.9  # the clouds cover part of the image, not all of it
