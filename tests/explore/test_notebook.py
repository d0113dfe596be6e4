"""``cavis.explore.explore`` in Jupyter: a notebook executed by nbclient shows the app and serves it.

The notebook runs under each of PyVista's documented Jupyter backends
(``trame``, ``server``, ``client``, ``html``, ``static``, ``none``): the explorer is its own trame app, shown
in an IFrame, so the backend must not matter. A later cell fetches the page
from the server running in the kernel (asynchronously: the server shares
the kernel's event loop).
"""

from __future__ import annotations

import re

import pytest

pytestmark = [pytest.mark.gl, pytest.mark.slow]

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")


def _notebook(run_path, backend):
    cells = [
        "import pyvista as pv\n"
        f"pv.set_jupyter_backend({backend!r})\n"
        "from cavis.explore import explore",
        f"app = explore({str(run_path)!r})\nprint(app.url())\napp",
        "import aiohttp\n"
        "await app.ready  # listening: starting takes a few turns of the kernel's event loop\n"
        "async with aiohttp.ClientSession() as session:\n"
        "    async with session.get(app.url()) as reply:\n"
        "        page = await reply.text()\n"
        "print(reply.status, 'trame' in page.lower())",
        "await app.stop()\n"
        "import socket\n"
        "with socket.socket() as probe:\n"
        "    probe.bind(('127.0.0.1', int(app.url().rsplit(':', 1)[1].split('/')[0])))\n"
        "print('port free')",
    ]
    return nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])


@pytest.mark.parametrize("backend", ["trame", "server", "client", "html", "static", "none"])
def test_explore_shows_the_app_in_a_notebook(paper_run_path, backend):
    nb = _notebook(paper_run_path, backend)
    nbclient.NotebookClient(nb, timeout=180, kernel_name="python3").execute()
    outputs = [cell.outputs for cell in nb.cells]
    assert not [o for cell in outputs for o in cell if o.output_type == "error"]
    shown = [o for o in outputs[1] if o.output_type == "display_data"]
    html = "".join(o.data.get("text/html", "") for o in shown)
    printed = "".join(o.get("text", "") for o in outputs[1] if o.output_type == "stream")
    url = re.search(r"http://127\.0\.0\.1:(\d+)/index\.html", printed)
    assert url and int(url[1]) > 0, printed
    url = url[0]
    assert "<iframe" in html and f'src="{url}?' in html, outputs[1]
    printed = "".join(o.get("text", "") for o in outputs[2] if o.output_type == "stream")
    assert "200 True" in printed.splitlines()
    freed = "".join(o.get("text", "") for o in outputs[3] if o.output_type == "stream")
    assert "port free" in freed.splitlines()  # stop() released the port
