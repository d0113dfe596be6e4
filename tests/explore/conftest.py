"""A short run of the paper scene for the explorer's tests; GL tests skip without OpenGL."""

from __future__ import annotations

import pytest

from cavis.gl import available_backends

#: steps of the test run and the saved interval: 11 saved steps, clouds from step 8 on
STEPS, EVERY = 40, 4


@pytest.fixture(autouse=True)
def _skip_without_gl(request):
    if request.node.get_closest_marker("gl") and not available_backends():
        pytest.skip("no OpenGL library for a VTK window")


@pytest.fixture(scope="session")
def paper_run_path(tmp_path_factory):
    """A run file of the built-in paper scene: STEPS steps, every EVERY-th saved."""
    import cavis
    from cavis.run import write_run

    path = tmp_path_factory.mktemp("explore") / "paper.nc"
    write_run(path, cavis.CloudAutomaton(scene=cavis.default_scene()), STEPS, every=EVERY)
    return path


@pytest.fixture
def paper_run(paper_run_path):
    from cavis.run import open_run

    with open_run(paper_run_path) as ds:
        yield ds
