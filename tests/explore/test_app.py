"""The trame application's handlers, without a browser: each control drives the Explorer; refusals; play.

The server is not started: the state is marked ready, so its change
callbacks run on ``flush`` as they do for a browser's changes.
"""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

pytestmark = pytest.mark.gl


@pytest.fixture
def app(paper_run):
    pytest.importorskip("trame")
    from cavis.explore.app import ExplorerApp
    from cavis.explore.session import Explorer

    loop = asyncio.new_event_loop()  # where the app's image streams and play run
    asyncio.set_event_loop(loop)
    app = ExplorerApp(Explorer(paper_run, size=(320, 240)))
    app.loop = loop
    app.server.state.ready()
    renders = {"lattice": 0, "clouds": 0}
    for name, handler in app._handlers.items():
        handler.update = lambda name=name: renders.__setitem__(name, renders[name] + 1)
    app.renders = renders
    yield app
    loop.run_until_complete(app.stop())  # the streams end, the Explorer closes
    asyncio.set_event_loop(None)
    loop.close()


def _set(app, **values):
    with app.server.state as state:
        state.update(values)


def test_each_control_drives_the_explorer_and_redraws_its_views(app):
    e, state = app.explorer, app.server.state
    plot = state.plot_src
    _set(app, index=4)
    assert e.index == 4 and state.label.startswith(f"step {e.steps[4]} ")
    assert state.plot_src != plot and app.renders == {"lattice": 1, "clouds": 1}
    _set(app, slice_y=12, variable="age", level=0.45)
    assert e.slices["y"] == 12 and e.variable == "age" and e.level == pytest.approx(0.45)
    assert app.renders == {"lattice": 4, "clouds": 1}  # the clouds do not depend on them
    _set(app, shared=True)
    assert e.shared_camera and app.renders["clouds"] == 2


@pytest.mark.parametrize("values", [{"index": 99}, {"slice_z": 50}, {"variable": "rain"}, {"level": -1}])
def test_a_refused_value_puts_the_control_back(app, values):
    e, state = app.explorer, app.server.state
    before = (e.index, dict(e.slices), e.variable, e.level)
    _set(app, **values)
    assert (e.index, e.slices, e.variable, e.level) == before
    (name,) = values
    expected = {"index": e.index, "slice_z": e.slices["z"], "variable": e.variable, "level": e.level}[name]
    assert state[name] == expected


def test_play_advances_and_pause_stops_it(app):
    state = app.server.state
    _set(app, index=0)

    async def play():
        _set(app, playing=True)
        while app.explorer.index < 2:
            await asyncio.sleep(0.05)
        _set(app, playing=False)
        task = app._play
        if task is not None:
            await task  # the loop ends at its next wake-up
        return app.explorer.index

    stopped = app.loop.run_until_complete(play())
    assert app._play is None and stopped in (2, 3)  # at most the step in flight when paused
    assert state.index == stopped and app.explorer.index == stopped


def test_mouse_drags_turn_a_view_and_keys_are_dropped(app):
    area = app._areas["lattice"]
    camera = app.explorer.lattice.camera
    start = np.array(camera.position)
    size = app.explorer.size

    def event(kind, x, y):
        return {"type": kind, "x": x, "y": y, "w": size[0], "h": size[1], "altKey": False, "ctrlKey": False,
                "shiftKey": False, "buttonLeft": kind != "LeftButtonRelease"}

    for key in ("r", "w", "s"):  # VTK's reset camera, wireframe, surface
        area.process_interaction_event({"type": "KeyPress", "key": key, "keyCode": ord(key)})
    assert np.array_equal(camera.position, start) and app.renders["lattice"] == 0
    for kind, x in (("LeftButtonPress", 100), ("MouseMove", 160), ("MouseMove", 220), ("LeftButtonRelease", 220)):
        area.process_interaction_event(event(kind, x, 120))
    assert np.linalg.norm(np.array(camera.position) - start) > 1
    assert app.renders["lattice"] >= 1 and app.renders["clouds"] == 0  # not shared: the clouds stay
    _set(app, shared=True)
    clouds = app.renders["clouds"]
    area.process_interaction_event(event("MouseMove", 230, 120))
    assert app.renders["clouds"] == clouds + 1  # shared: the clouds follow
