"""The project's one error type for bad input; lives in the lowest layer so every package can raise it.

The CLI catches :class:`InputError` at its entry point and prints its message on one line.
Messages name the file (or camera, or frame) and the problem.
"""


class InputError(ValueError):
    """Bad input from the user: a file, a camera, a frame. One line, naming the culprit."""


class CalibError(InputError):
    """A calibration that cannot be used (a camera field, or calib.json)."""
