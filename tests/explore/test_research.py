"""The explorer at a research size (256 x 256 x 64): what it shows is the run's data, its bounds apply and are said.

Independent references: the run's own (z, y, x) arrays through the palette
(slices), the run's statistics table (counts), a block average of the
cloud bits written with NumPy reshapes (the coarsened metaballs), and a
fresh Explorer (steps read ahead). No test here times anything: the
timings are ``python benchmarks/explore.py --lattice 256x256x64`` (docs/explore.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.gl

#: the research lattice, and the run's steps and saved interval: 5 saved steps, clouds from step 4 on
SHAPE, STEPS, EVERY = (256, 256, 64), 16, 4


@pytest.fixture(scope="module")
def research_run_path(tmp_path_factory):
    """A run of the paper scene spread over the research lattice (as ``benchmarks/explore.py`` makes it)."""
    import cavis
    from cavis.bench.stats import scaled_scene
    from cavis.run import write_run

    path = tmp_path_factory.mktemp("explore-research") / "research.nc"
    write_run(path, cavis.CloudAutomaton(scene=scaled_scene(SHAPE)), STEPS, every=EVERY)
    return path


@pytest.fixture(scope="module")
def research_run(research_run_path):
    from cavis.run import open_run

    with open_run(research_run_path) as ds:
        yield ds


@pytest.fixture(scope="module")
def explorer(research_run):
    from cavis.explore.session import Explorer

    with Explorer(research_run, size=(320, 240)) as e:
        yield e


def test_the_bounds_apply_at_research_size_and_not_on_the_paper_lattice(explorer):
    from cavis.explore import session

    assert session.view_factor((80, 80, 10)) == 1  # the paper lattice is drawn as it is
    assert session.view_factor(SHAPE) == explorer.coarsening == 2
    assert session.view_factor((512, 512, 64)) == 3
    for shape in ((80, 80, 10), SHAPE, (512, 512, 64), (1000, 10, 7)):
        k = session.view_factor(shape)
        assert math.prod(-(-n // k) for n in shape) <= session.MAX_VIEW_CELLS
        assert k == 1 or math.prod(-(-n // (k - 1)) for n in shape) > session.MAX_VIEW_CELLS  # the smallest k
    assert explorer.samples_per_cell == 1
    assert explorer.density.n_points <= session.MAX_SURFACE_SAMPLES
    # and said: the module's docstring names both bounds and the factor at this size
    assert "MAX_VIEW_CELLS" in session.__doc__ and "MAX_SURFACE_SAMPLES" in session.__doc__
    assert "k = 2 at 256 x 256 x 64" in session.__doc__


def test_the_clouds_light_volume_has_a_point_a_view_cell_at_research_size_only(explorer, research_run, paper_run):
    from cavis.explore.session import Explorer
    from cavis.render.lightvolume import scene_light_volume
    from cavis.run import scene_of

    own = scene_of(research_run)
    assert own.render.volume_samples == 4 and explorer.scene.render.volume_samples == 2
    assert explorer.scene.replace(**{"render.volume_samples": 4}) == own  # nothing else changed
    explorer.set_index(4)
    volume = scene_light_volume(explorer.metaballs, explorer.scene)
    coarse = explorer.metaballs.lattice
    assert volume.spacing == pytest.approx(coarse.spacing)  # one point a block of 2^3 cells
    with Explorer(paper_run, size=(64, 48)) as paper:  # the paper lattice: the run's own scene
        assert paper.coarsening == 1 and paper.scene == scene_of(paper_run)


def test_the_views_metaballs_are_the_block_average_of_the_clouds(explorer, research_run):
    """A block of 2^3 cells is cloud where at least half is; its metaball has twice the spacing and radius."""
    from cavis.metaball import MetaballSet

    explorer.set_index(3)
    g = explorer.geometry
    zyx = research_run["cld"].isel(step=3).values.astype(float)
    nz, ny, nx = zyx.shape
    blocks = zyx.reshape(nz // 2, 2, ny // 2, 2, nx // 2, 2).mean(axis=(1, 3, 5)) >= 0.5
    expected = MetaballSet.from_lattice(blocks.transpose(2, 1, 0), 2 * g.radius, spacing=2 * g.spacing,
                                        origin=np.asarray(g.origin) + g.spacing / 2)
    drawn = explorer.metaballs
    assert len(drawn) == len(expected) > 1000
    assert drawn.radius == pytest.approx(2 * g.radius)
    assert np.allclose(drawn.centers, expected.centers) and np.allclose(drawn.q, expected.q)
    lo, hi = drawn.centers.min(axis=0), drawn.centers.max(axis=0)  # inside the run's world box
    assert (lo >= np.asarray(g.origin) - 1e-9).all()
    assert (hi <= np.asarray(g.origin) + g.spacing * (np.asarray(SHAPE) - 1) + 1e-9).all()


def test_the_slices_show_every_cell_of_the_run_at_the_step(explorer, research_run):
    import pyvista as pv

    from cavis.analysis import palette

    explorer.set_index(4)
    ds = research_run.isel(step=4)
    zyx = {name: ds[name].values for name in ("hum", "act", "cld", "ext", "age")}
    planes = {"z": lambda a: a[30], "y": lambda a: a[:, 100], "x": lambda a: a[:, :, 200]}
    for variable in ("combined", "age"):
        explorer.set_variable(variable)
        for axis, index in (("z", 30), ("y", 100), ("x", 200)):
            explorer.set_slice(axis, index)
            drawn = explorer._lattice_view._slices[axis]  # the quad and texture VTK draws
            plane = {name: planes[axis](a) for name, a in zyx.items()}
            if variable == "combined":
                expected = palette.code_colors()[palette.combined_codes(plane)]
            else:
                expected = palette.age_colors(plane["age"], plane["cld"], explorer.scene.lattice.t_ext)
            # one texel a cell, the horizontal in-plane axis (x, x, y) fastest: the plane's C order
            assert np.array_equal(drawn.colors, expected)
            a = "xyz".index(axis)
            bounds = drawn.actor.GetBounds()
            assert bounds[2 * a] == bounds[2 * a + 1] == pytest.approx(explorer.geometry.origin[a] + index)
            g = explorer.geometry
            for b in {0, 1, 2} - {a}:  # the quad spans the cells' faces
                assert bounds[2 * b] == pytest.approx(g.origin[b] - g.spacing / 2)
                assert bounds[2 * b + 1] == pytest.approx(g.origin[b] + g.spacing * (SHAPE[b] - 0.5))


def test_the_counts_of_the_shown_state_are_the_statistics(explorer):
    for index in (1, 4):
        explorer.set_index(index)
        row = explorer.table.loc[explorer.step]
        for name in ("hum", "act", "cld", "ext"):
            assert int(np.count_nonzero(explorer.state[name])) == int(row[name])
        assert explorer.state["cld"].shape == SHAPE[::-1]  # the file's (nz, ny, nx)


def test_steps_read_ahead_draw_what_a_fresh_explorer_draws(explorer, research_run):
    from cavis.explore.session import Explorer

    explorer.set_index(2)
    explorer.settle()
    assert {1, 3} <= set(explorer._cache) | {i for i, f in explorer._ahead.items() if f.done()}
    explorer.set_index(1)  # read ahead
    lattice, clouds = explorer.lattice_image(), explorer.clouds_image()
    with Explorer(research_run, size=(320, 240), variable=explorer.variable, level=explorer.level) as fresh:
        for axis, index in explorer.slices.items():
            fresh.set_slice(axis, index)
        fresh.set_index(1)
        assert np.array_equal(lattice, fresh.lattice_image())
        assert np.array_equal(clouds, fresh.clouds_image())


def test_the_isosurface_lies_at_the_level_of_the_drawn_density(explorer):
    import pyvista as pv

    explorer.set_index(4)
    explorer.set_level(0.4)
    actor = explorer._lattice_view._surface_actor
    assert actor.GetVisibility()
    points = np.asarray(pv.wrap(actor.mapper.GetInput()).points)
    density = explorer.metaballs.density(points[:: max(1, len(points) // 500)])
    assert np.median(np.abs(density - 0.4)) < 0.05  # sampled at one point per 2-cell block
