"""VTK files written so that a failure is seen: the writer's status, its errors, and the file read back.

VTK's writers print their errors and go on: a full disk leaves a truncated file and a zero exit.
:func:`~cavis.analysis.write_vti` has VTK write into memory, captures the writer's errors, checks
its status and reads the bytes back; then Python writes them to a temporary name (a full disk
is a plain ``OSError`` there) and renames it. VTK never opens a path, so any file name works.
"""

from __future__ import annotations

import contextlib

from .. import interrupt
from ..atomic import atomic_path
from ..errors import CavisError, CavisFailure


@contextlib.contextmanager
def _quiet_vtk():
    """VTK's own printing of errors off for the block (the pipeline's executive reports a failed writer too)."""
    from vtkmodules.vtkCommonCore import vtkObject

    shown = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        yield
    finally:
        vtkObject.SetGlobalWarningDisplay(shown)


def _first_line(messages):
    text = " ".join(" ".join(messages).split())
    return text[:300] if text else "no message"


def write_vti(image, path):
    """Write a ``pyvista.ImageData`` (or ``vtkImageData``) to the ``.vti`` file ``path``, atomically and checked.

    Parameters
    ----------
    image : pyvista.ImageData
    path : str or os.PathLike

    Raises
    ------
    CavisFailure
        The writer failed (e.g. a full disk) or the file read back differs;
        nothing is left at ``path`` or beside it.
    """
    from vtkmodules.util.misc import calldata_type
    from vtkmodules.util.vtkConstants import VTK_STRING
    from vtkmodules.vtkCommonMisc import vtkErrorCode
    from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLImageDataWriter

    def observe(obj):
        errors = []

        @calldata_type(VTK_STRING)
        def on_error(_caller, _event, message):
            errors.append(message)

        obj.AddObserver("ErrorEvent", on_error)
        obj.AddObserver("WarningEvent", on_error)
        return errors

    with _quiet_vtk():
        writer = vtkXMLImageDataWriter()
        errors = observe(writer)
        writer.WriteToOutputStringOn()
        writer.SetInputData(image)
        writer.SetDataModeToAppended()
        writer.SetCompressorTypeToZLib()
        with interrupt.deferred():  # a stop signal must not land in the observers above
            ok = writer.Write()
        if ok != 1 or errors or writer.GetErrorCode():
            if writer.GetErrorCode():
                errors.insert(0, vtkErrorCode.GetStringFromErrorCode(writer.GetErrorCode()))
            raise CavisFailure(f"writing {str(path)!r} failed: {_first_line(errors)}")
        text = writer.GetOutputString()  # appended data base64-encoded: ASCII
        reader = vtkXMLImageDataReader()
        read_errors = observe(reader)
        reader.ReadFromInputStringOn()
        reader.SetInputString(text)
        with interrupt.deferred():
            reader.Update()
        back = reader.GetOutput()
        same = (not read_errors and back.GetDimensions() == image.GetDimensions()
                and back.GetPointData().GetNumberOfArrays() == image.GetPointData().GetNumberOfArrays()
                and back.GetCellData().GetNumberOfArrays() == image.GetCellData().GetNumberOfArrays())
        if not same:
            raise CavisFailure(f"writing {str(path)!r} failed: the file does not read back "
                               f"({_first_line(read_errors)})")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(text.encode("ascii"))


#: table formats by suffix; Parquet needs pyarrow (an optional extra)
TABLE_SUFFIXES = (".csv", ".parquet")


def parquet_available():
    """Whether pandas can write Parquet here (pyarrow is installed)."""
    import importlib.util

    return importlib.util.find_spec("pyarrow") is not None


def write_table(table, path):
    """Write a DataFrame as CSV or Parquet (by the suffix of ``path``), atomically.

    A named index (``step``, ``track``) is written as the first column; a
    plain range index is left out.

    Parameters
    ----------
    table : pandas.DataFrame
    path : str or os.PathLike
        ``.csv`` or ``.parquet``.
    """
    import io
    import os

    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in TABLE_SUFFIXES:
        raise CavisError(f"table {str(path)!r}: the file name must end in {' or '.join(TABLE_SUFFIXES)}")
    keep_index = any(name is not None for name in table.index.names)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:  # a file object: pyarrow takes no non-UTF-8 name
        if suffix == ".csv":
            table.to_csv(fh, index=keep_index)
        else:
            # into memory first: pandas before 2.3 hands pyarrow the name of a buffered file
            image = io.BytesIO()
            table.to_parquet(image, index=keep_index)
            fh.write(image.getbuffer())
