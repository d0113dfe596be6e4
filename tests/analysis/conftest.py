"""Analysis tests marked ``gl`` are skipped without an OpenGL library."""

from __future__ import annotations

import pytest

from cavis.gl import available_backends


@pytest.fixture(autouse=True)
def _skip_without_gl(request):
    if request.node.get_closest_marker("gl") and not available_backends():
        pytest.skip("no OpenGL library for a VTK window")
