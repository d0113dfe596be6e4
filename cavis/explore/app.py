"""The explorer as a trame web application: :class:`ExplorerApp`.

The page (Vuetify 3) has the controls in a side drawer and the lattice and clouds views side by
side above the statistics plot (one above the other where the main area is narrower than
:data:`MIN_VIEW_WIDTH` pixels twice), each view in the Explorer's aspect ratio and drawn on the
server at the size the page shows. The views reach the page as PNG through trame-rca's
remote-controlled areas, the plot as a PNG in an ``<img>``; a control's change runs its handler
on the server, which updates the :class:`~cavis.explore.session.Explorer` and pushes the views
that changed (docs/explore.md, 'How it is built'). The server has **no authentication**; it
listens on the loopback interface unless told otherwise.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import itertools
import json
import logging
import os

from .. import interrupt
from ..errors import CavisError
from . import require_trame
from .session import LEVELS, VARIABLES

__all__ = ["ExplorerApp", "IDS", "PLAY_FPS", "LOOPBACK", "MIN_VIEW_WIDTH"]

#: loopback: the default address the server listens on
LOOPBACK = "127.0.0.1"
#: frames per second of "play"
PLAY_FPS = 4.0
#: narrowest a 3D view gets, pixels, before the two go one above the other
MIN_VIEW_WIDTH = 360
#: element ids of the page, for users' and tests' scripts
IDS = {"lattice": "cavis-lattice-view", "clouds": "cavis-clouds-view", "plot": "cavis-plot",
       "label": "cavis-step-label", "step": "cavis-step", "play": "cavis-play", "variable": "cavis-variable",
       "level": "cavis-level", "shared": "cavis-shared-camera", **{f"slice_{a}": f"cavis-slice-{a}" for a in "xyz"}}

_names = itertools.count()


class _Area:
    """A view's render window as trame-rca's remote-controlled area (the RCA protocol).

    ``image`` renders and reads the window back. Mouse events go to the window's interactor,
    then ``moved`` is called (to render this view, and a view sharing its camera). Key events
    are dropped: the page sends every key press to every view, and one meant for a slider must
    not reach VTK's key bindings (``r`` resets the camera, ``w`` shows wireframes, ...).
    """

    def __init__(self, view, moved):
        self.plotter = view.plotter
        self.interactor = view.interactor
        self.image = view.image
        self.moved = moved

    @property
    def img_cols_rows(self):
        pixels = self.image()
        return pixels, pixels.shape[1], pixels.shape[0]

    def process_resize_event(self, width, height):
        window = self.plotter.render_window
        if tuple(window.GetSize()) != (width, height):
            window.SetSize(width, height)
            self.interactor.UpdateSize(width, height)

    def process_interaction_event(self, event):
        from vtkmodules.vtkWebCore import vtkRemoteInteractionAdapter

        kind = event["type"]
        if kind in ("StartInteractionEvent", "EndInteractionEvent") or kind.startswith("Key"):
            return
        vtkRemoteInteractionAdapter.ProcessEvent(self.interactor, json.dumps(event))
        self.moved()


class ExplorerApp:
    """A trame server showing one :class:`~cavis.explore.session.Explorer`.

    Parameters
    ----------
    explorer : cavis.explore.session.Explorer
    title : str
        The page's title (e.g. the run file's name).

    Attributes
    ----------
    server : trame_server.Server
    layout : trame layout of the page
    """

    def __init__(self, explorer, *, title="cavis explore"):
        require_trame()
        from trame.app import get_server

        self.explorer = explorer
        self.server = get_server(f"cavis-explore-{next(_names)}", client_type="vue3")
        self._areas = {}
        self._handlers = {}
        self._play = None
        self._owned = []
        self._host, self._port = LOOPBACK, None
        self._init_state()
        self.layout = self._build_ui(title)
        self._bind()

    # ----------------------------------------------------------------- state
    def _init_state(self):
        e = self.explorer
        nx, ny, nz = e.geometry.shape
        self.server.state.update({"n_steps": len(e.steps), "playing": False, "variables": list(VARIABLES),
                                  "nx": nx, "ny": ny, "nz": nz, "plot_src": self._plot_src(), **self._controls()})

    def _controls(self):
        """The page's controls and label as the Explorer's choices set them."""
        e = self.explorer
        return {"index": e.index, "variable": e.variable, "level": e.level, "shared": e.shared_camera,
                **{f"slice_{a}": e.slices[a] for a in "xyz"}, "label": self._label()}

    def _label(self):
        e = self.explorer
        return f"step {e.step} · t = {e.time:g} s  ({e.index + 1} of {len(e.steps)})"

    def _plot_src(self):
        return "data:image/png;base64," + base64.b64encode(self.explorer.plot_png()).decode("ascii")

    def _render(self, *names):
        for name in names:
            handler = self._handlers.get(name)
            if handler is not None:
                handler.update()

    def _moved(self, name):
        """A view's camera was turned: render it, and the other too when they share the lattice camera."""
        self._render(name)
        if self.explorer.shared_camera:
            self._render("clouds" if name == "lattice" else "lattice")

    def _bind(self):
        e, state = self.explorer, self.server.state

        def index(index, **_):
            e.set_index(int(index))
            state.label = self._label()
            state.plot_src = self._plot_src()
            self._render("lattice", "clouds")

        def slice_at(axis):
            def move(**values):
                e.set_slice(axis, int(values[f"slice_{axis}"]))
                self._render("lattice")
            return move

        def variable(variable, **_):
            e.set_variable(variable)
            self._render("lattice")

        def level(level, **_):
            e.set_level(float(level))
            self._render("lattice")

        def shared(shared, **_):
            e.share_camera(bool(shared))
            self._render("clouds")

        def playing(playing, **_):
            from trame.app import asynchronous

            if playing and self._play is None:
                self._play = asynchronous.create_task(self._run_play())

        handlers = {"index": index, **{f"slice_{a}": slice_at(a) for a in "xyz"}, "variable": variable,
                    "level": level, "shared": shared, "playing": playing}
        for name, handler in handlers.items():
            state.change(name)(self._refusing(handler))

    def _refusing(self, handler):
        """``handler``, which puts the page's controls back to the Explorer's choices when it refuses a value.

        A value the Explorer refuses (CavisError) would otherwise leave the page and the server
        disagreeing: trame logs a handler's exception and goes on.
        """
        def guarded(**values):
            try:
                handler(**values)
            except CavisError as exc:
                logging.getLogger(__name__).warning("cavis explore: %s", exc)
                self.server.state.update(self._controls())
        return guarded

    async def _run_play(self):
        state = self.server.state
        try:
            while True:
                await asyncio.sleep(1.0 / PLAY_FPS)
                if not state.playing:  # paused while waiting
                    break
                with state:
                    state.index = (int(state.index) + 1) % len(self.explorer.steps)
        finally:
            self._play = None

    # -------------------------------------------------------------------- UI
    def _build_ui(self, title):
        # older trame-rca warns, at import, of JPEG and video encoders missing: the views are PNG
        logging.getLogger("trame_rca.encoders").setLevel(logging.ERROR)
        from trame.ui.vuetify3 import SinglePageWithDrawerLayout
        from trame.widgets import html, rca
        from trame.widgets import vuetify3 as v3
        from trame_rca.schedulers import RcaImageRenderScheduler
        from trame_rca.utils import RcaViewAdapter

        e = self.explorer
        width, height = e.size
        # each view fills its column of the main area, in the Explorer's aspect ratio
        view_style = f"width: 100%; aspect-ratio: {width} / {height}; position: relative;"
        columns = f"display: grid; grid-template-columns: repeat(auto-fit, minmax({MIN_VIEW_WIDTH}px, 1fr)); gap: 8px;"
        with SinglePageWithDrawerLayout(self.server, width=320) as layout:
            layout.title.set_text(title)
            # a flat bar: the default one casts a shadow over the top rows of the views below it
            layout.toolbar.elevation = 0
            layout.toolbar.border = "b"
            with layout.drawer:
                with v3.VContainer(classes="pa-3"):
                    html.Div("{{ label }}", id=IDS["label"], classes="text-body-2 mb-1")
                    with html.Div(classes="d-flex align-center"):
                        v3.VBtn(icon=("playing ? 'mdi-pause' : 'mdi-play'",), id=IDS["play"], size="small",
                                variant="tonal", click="playing = !playing", classes="mr-2")
                        with html.Div(id=IDS["step"], classes="flex-grow-1"):
                            v3.VSlider(v_model=("index",), min=0, max=("n_steps - 1",), step=1,
                                       hide_details=True, density="compact")
                    with html.Div(id=IDS["variable"], classes="mt-4"):
                        v3.VSelect(v_model=("variable",), items=("variables",), label="slices show",
                                   density="compact", hide_details=True)
                    for axis in "xyz":
                        with html.Div(id=IDS[f"slice_{axis}"], classes="mt-3"):
                            v3.VSlider(v_model=(f"slice_{axis}",), min=0, max=(f"n{axis} - 1",), step=1,
                                       label=(f"'{axis} = ' + slice_{axis}",), hide_details=True,
                                       density="compact")
                    lo, hi, step = LEVELS
                    with html.Div(id=IDS["level"], classes="mt-3"):
                        v3.VSlider(v_model=("level",), min=lo, max=hi, step=step,
                                   label=("'density ' + Number(level).toFixed(2)",), hide_details=True,
                                   density="compact")
                    with html.Div(id=IDS["shared"], classes="mt-2"):
                        v3.VSwitch(v_model=("shared",), label="clouds through the lattice camera",
                                   density="compact", hide_details=True)
            with layout.content:
                with v3.VContainer(fluid=True, classes="pa-2"):
                    with html.Div(style=columns):
                        for name in ("lattice", "clouds"):
                            with html.Div(id=IDS[name], style=view_style):
                                view = rca.RemoteControlledArea(name=f"cavis-{name}", display="image")
                            area = _Area(e.view(name), lambda name=name: self._moved(name))
                            self._areas[name] = area
                            self._handlers[name] = handler = RcaViewAdapter(
                                area, view.name, do_schedule_render_on_interaction=False,
                                scheduler=RcaImageRenderScheduler(area, target_fps=30, rca_encoder="png",
                                                                  interactive_quality=100, still_quality=100))
                            view.add_view_handler(handler)
                    html.Img(src=("plot_src",), id=IDS["plot"], classes="mt-2",
                             style=f"width: {e.plot_size[0]}px; max-width: 100%; display: block;")
        return layout

    # ---------------------------------------------------------------- serving
    def url(self, host=None, port=None):
        """The page's address (default: where the server listens, once started)."""
        host = self._host if host is None else host
        port = self._port if port is None else port
        shown = f"[{host}]" if ":" in host else host
        return f"http://{shown}:{port}/index.html"

    def serve(self, host=LOOPBACK, port=None, *, ready=None):
        """Serve until interrupted (Ctrl-C); blocks.

        In the ``cavis`` command (its stop-signal handlers installed, :mod:`cavis.interrupt`),
        SIGINT, SIGTERM or SIGHUP stops the server from inside its event loop, after the callback
        running then, and raises :class:`cavis.interrupt.Interrupted` once stopped; elsewhere
        the server's own handlers end it on SIGINT and SIGTERM and this returns.

        Parameters
        ----------
        host : str
            Address to listen on (default loopback).
        port : int, optional
            Port (default: a free one). A busy port raises CavisError
            before the server starts.
        ready : callable, optional
            Called with the page's URL once the server listens.
        """
        self._host, self._port = host, port = host, free_port(host, port)
        if ready is not None:
            self.server.controller.on_server_ready.add(lambda **_: ready(self.url(host, port)))
        if not interrupt.installed():  # a script's serve(): the server's own handlers end it on Ctrl-C
            self._start_main(host, port, thread=False)
            return
        # the cavis command: a stop signal stops the server cleanly from inside its loop, and
        # cavis.cli.main then reports it (one line, exit 128 + its number)
        loop = []

        def listening(**_):
            loop.append(asyncio.get_running_loop())
            if interrupt.received() is not None:
                stop_serving(interrupt.received())

        def stop_serving(signum):
            if loop:
                with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                    loop[0].call_soon_threadsafe(lambda: asyncio.ensure_future(self._stop_serving()))

        self.server.controller.on_server_ready.add(listening)
        with interrupt.delivered_to(stop_serving):
            self._start_main(host, port, thread=True)
        interrupt.check()

    def _start_main(self, host, port, thread):
        """Serve in this thread until the server stops (``thread``: without its signal handlers)."""
        try:
            with _own_arguments():
                self.server.start(host=host, port=port, open_browser=False, show_connection_info=False,
                                  disable_logging=True, timeout=0, exec_mode="main", thread=thread)
        except OSError as exc:  # taken since free_port looked (e.g. while a scene was simulated)
            raise CavisError(f"cannot listen on {host} port {port} ({exc.strerror or exc})") from None

    async def _stop_serving(self, quiet=True):
        """Stop the play, the image streams, then the server (``quiet``: a stream that fails to close passed over)."""
        self.server.state.playing = False
        if self._play is not None:
            self._play.cancel()
        for handler in self._handlers.values():
            with contextlib.suppress(Exception) if quiet else contextlib.nullcontext():
                await handler.close()
        if self._port is not None:
            await self.server.stop()

    def start(self, host=LOOPBACK, port=None):
        """Start serving in the running event loop (Jupyter); return the page's URL."""
        try:
            asyncio.get_running_loop()
        except RuntimeError:
            raise CavisError("ExplorerApp.start needs a running event loop (as in Jupyter); "
                             "from a script use serve(), from a shell 'cavis explore RUN.nc'") from None
        self._host, self._port = host, port = host, free_port(host, port)
        with _own_arguments():
            self.server.start(host=host, port=port, open_browser=False, show_connection_info=False,
                              disable_logging=True, timeout=0, exec_mode="task")
        self.layout.iframe_base_url = self.url().rsplit(":", 1)[0]  # the address listened on
        return self.url()

    @property
    def ready(self):
        """A future done once the server started with :meth:`start` listens (``await app.ready``)."""
        return self.server.ready

    def _ipython_display_(self):
        """Show the page in an IFrame (Jupyter), made by trame's IFrame builder (JupyterHub, Colab, proxies).

        Older trame learns its port only once listening, after the cell that starts it: there
        the IFrame points at the address listened on.
        """
        from IPython.display import display_html

        if self._port is None:
            display_html("<div>cavis explore: the server is not started (call start())</div>", raw=True)
            return
        src = self.layout.iframe_builder(self.layout)["src"]
        if self.server.port != self._port:
            src = f"{self.url()}?ui={self.layout.template_name}&reconnect=auto"
        display_html(f'<iframe src="{src}" style="border: none; width: 100%; height: 760px;"></iframe>', raw=True)

    async def stop(self):
        """Stop a server started with :meth:`start`: its play, its image streams, the server, the Explorer."""
        await self._stop_serving(quiet=False)
        self.close()

    def close(self):
        """Close the Explorer (its windows) and whatever else was handed over with :meth:`own`."""
        self.explorer.close()
        for thing in self._owned:
            thing.close()
        self._owned.clear()

    def own(self, thing):
        """Close ``thing`` (e.g. the run file the Explorer reads) with the app."""
        self._owned.append(thing)
        return thing


def free_port(host, port=None):
    """``port`` if it can be listened on at ``host`` (else CavisError); a free one for None or 0."""
    import socket

    try:
        infos = socket.getaddrinfo(host, port or 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise CavisError(f"host {host!r} is not an address of this machine ({exc.strerror})") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        try:
            probe.bind(address)
        except OSError as exc:
            if port:
                raise CavisError(f"port {port} on {host} cannot be used ({exc.strerror}): give another port") \
                    from None
            raise CavisError(f"cannot listen on {host} ({exc.strerror})") from None
        return probe.getsockname()[1]


@contextlib.contextmanager
def _own_arguments():
    """Keep trame from reading the process's command line (``cavis explore ...``) as its own."""
    saved = os.environ.get("TRAME_ARGS")
    os.environ["TRAME_ARGS"] = ""
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("TRAME_ARGS", None)
        else:
            os.environ["TRAME_ARGS"] = saved
