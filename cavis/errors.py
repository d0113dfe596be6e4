"""The one exception type that reaches users as a one-line message.

Library code raises :class:`CavisError` (or a subclass) for bad input; the
command line turns it into ``cavis: error: <message>`` on stderr and exit
code 2, never a traceback.
"""

__all__ = ["CavisError", "CavisFailure", "GLUnavailableError", "CavisWarning", "one_line"]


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


def one_line(exc, limit=None):
    """The message of ``exc`` (an exception, or any object) on one line: its type's name where it has none.

    A ``KeyError``'s key is shown as it is, not quoted. With ``limit``, a
    longer text is cut to ``limit`` characters, the last three ``...``.
    """
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    text = " ".join(text.split()) or type(exc).__name__
    return text if limit is None or len(text) <= limit else text[: limit - 3] + "..."
