"""The project's one error type for bad input; lives in the lowest layer so every package can raise it.

The CLI catches :class:`InputError` at its entry point and prints its message on one line.
Messages name the file (or camera, or frame) and the problem.
"""


class InputError(ValueError):
    """Bad input from the user: a file, a camera, a frame. One line, naming the culprit."""


class CalibError(InputError):
    """A calibration that cannot be used (a camera field, or calib.json)."""


class OutputError(InputError):
    """An output that cannot be written: a read-only or full disk, a path that is not a folder.

    A subclass of :class:`InputError` (the root of every one-line error) so that the CLI prints
    it the same way; the message names the path and says what was kept.
    """
