"""Exceptions raised by perch: the command line's messages, as Python exceptions."""


class PerchError(RuntimeError):
    """A Perch operation failed (an I/O error, an internal error). The message is the one
    the ``perch`` command line prints after ``perch COMMAND:``."""


class InputError(PerchError, ValueError):
    """Bad input, refused before any work started: the message names the file and line
    (``sweep.yaml:7:3: ...``), the field or the argument, and says how to fix it. The
    command line exits with status 2 for the same input."""
