"""``ds.cavis``: the analysis of a run, reached from its :class:`xarray.Dataset`.

Any selection of a run keeps its place in the world (docs/analysis.md, 'A run is a Dataset').
The accessor is registered when both ``cavis`` and ``xarray`` are imported, in either order
(see :mod:`cavis`), so also while xarray is imported: this module imports nothing beyond xarray
at the top, and each method imports the part of cavis it calls.

For example:

>>> import cavis                                                   # doctest: +SKIP
>>> with cavis.open_run("run.nc") as ds:                           # doctest: +SKIP
...     table = ds.cavis.statistics()
...     blocks = ds.isel(step=-1, z=slice(2, None)).cavis.to_pyvista(metaballs=True)
"""

from __future__ import annotations

import xarray as xr

from ..errors import CavisError

#: the name ``ds.cavis`` is reached by
NAME = "cavis"


class RunAccessor:
    """The analysis of a run or of a selection of one (``ds.cavis``).

    Parameters
    ----------
    ds : xarray.Dataset
        A run (:func:`cavis.open_run`) or any selection of one.
    """

    def __init__(self, ds):
        self._ds = ds

    @property
    def geometry(self):
        """Where its lattice points are and the model quantities: :class:`~cavis.analysis.sources.Geometry`."""
        from .sources import dataset_geometry  # light: registered during xarray's import (module docstring)

        return dataset_geometry(self._ds, name=self._ds.attrs.get("title", "run"))

    def state(self, step=None):
        """One saved state, read into memory, in the file's layout.

        Parameters
        ----------
        step : int, optional
            The saved step (default the last); a Dataset of one step has it already.

        Returns
        -------
        xarray.Dataset
            Variables ``hum, act, cld, ext`` (bool) and ``age`` shaped
            (z, y, x), with the run's coordinates and scalar ``step`` and ``time``.

        Raises
        ------
        CavisError
            ``step`` was not saved (the message lists the saved steps).
        """
        from ..run import step_index  # light: registered during xarray's import (module docstring)

        ds = self._ds
        if "step" in ds.dims:
            ds = ds.isel(step=step_index(ds, step))
        else:
            have = ds["step"].values.item() if "step" in ds.coords else None
            if step is not None and have is not None and step != have:
                raise CavisError(f"step {step!r} was not saved: this Dataset holds only step {have}")
        out = ds.load()
        for name in ("hum", "act", "cld", "ext"):
            out[name] = out[name].astype(bool)
        return out

    def metaballs(self, step=None):
        """The metaballs of one saved state (default the last), where its coordinates put them.

        Returns
        -------
        cavis.MetaballSet
        """
        from .sources import step_metaballs  # light: registered during xarray's import (module docstring)

        return step_metaballs(self._ds, step=step)[0]

    def statistics(self, **options):
        """Per-step cloud statistics, as :func:`cavis.analysis.statistics` gives them."""
        from .stats import statistics  # light: registered during xarray's import (module docstring)

        return statistics(self._ds, **options)

    def run_statistics(self, **options):
        """Every statistics table, as :func:`cavis.analysis.run_statistics` gives them."""
        from .stats import run_statistics  # light: registered during xarray's import (module docstring)

        return run_statistics(self._ds, **options)

    def to_pyvista(self, step=None, *, metaballs=False, samples_per_cell=2):
        """One saved state as PyVista data in world coordinates.

        Parameters
        ----------
        step : int, optional
            The saved step (default the last).
        metaballs : bool
            Also the metaball density (block ``"density"``).
        samples_per_cell : int
            Density samples per lattice cell and axis.

        Returns
        -------
        pyvista.MultiBlock
            Always a MultiBlock: block ``"lattice"`` (:func:`cavis.analysis.lattice_grid`,
            cells at the lattice points) and, with ``metaballs``, ``"density"``.
        """
        import pyvista as pv

        from .convert import to_pyvista  # light: registered during xarray's import (module docstring)

        if not isinstance(metaballs, bool):
            raise CavisError(f"metaballs must be True or False, got {metaballs!r}")
        step = None if step is None else int(step)
        data = to_pyvista(self._ds, metaballs=metaballs, step=step, samples_per_cell=samples_per_cell)
        return data if metaballs else pv.MultiBlock({"lattice": data})

    def view(self, **options):
        """Render panels of one saved state: :func:`cavis.analysis.view` (``step=`` picks it)."""
        from .panels import view  # light: registered during xarray's import (module docstring)

        return view(self._ds, **options)

    def montage(self, **options):
        """One panel per saved state: :func:`cavis.analysis.montage`."""
        from .series import montage  # light: registered during xarray's import (module docstring)

        return montage(self._ds, **options)

    def animate(self, out, **options):
        """An animation through the saved states, written to ``out``: :func:`cavis.analysis.animate`."""
        from .series import animate  # light: registered during xarray's import (module docstring)

        return animate(self._ds, out=out, **options)


def register():
    """Register :class:`RunAccessor` as ``xarray.Dataset.cavis``, once."""
    if getattr(xr.Dataset, NAME, None) is not RunAccessor:
        xr.register_dataset_accessor(NAME)(RunAccessor)


register()  # also when this module is imported first: its own "import xarray" ran before register existed
