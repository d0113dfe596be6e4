"""The one exception type that reaches users as a one-line message.

Library code raises :class:`CavisError` (or a subclass) for bad input; the
command line turns it into ``cavis: error: <message>`` on stderr and exit
code 2, never a traceback.
"""

__all__ = ["CavisError", "CavisFailure", "GLUnavailableError", "CavisWarning"]


class CavisError(ValueError):
    """Bad input or an environment problem, explained in one line."""


class GLUnavailableError(CavisError, RuntimeError):
    """No usable OpenGL library: VTK would crash, so we refuse first."""


class CavisFailure(RuntimeError):
    """A failure of the program or its environment (not bad input), explained in one line.

    The command line reports it as ``cavis: failed: ...`` with exit code 1.
    """


class CavisWarning(UserWarning):
    """A result that holds but says less than it seems to (a run too sparse to track), in one line.

    The command line prints it as ``cavis: warning: <message>`` on stderr.
    """
