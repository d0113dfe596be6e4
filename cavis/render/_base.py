"""What every renderer shares: ``close()`` and use in a ``with`` block."""

from __future__ import annotations


class Renderer:
    """Base of the renderers: ``with make_renderer(scene) as r: ...`` works for all of them.

    Renderers holding no system resources inherit the no-op :meth:`close`;
    the VTK renderer overrides it to release its windows.
    """

    def close(self):
        """Release what the renderer holds (nothing here)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
