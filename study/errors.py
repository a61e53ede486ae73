"""Error classes of the platform.

Every error caused by what a user gave us (a protocol, a table, a command-line value, a run
folder) is a :class:`StudyError`. The command line turns it into one message and exit code 2;
anything else is a bug or a failure while running and exits with 1 (a :class:`MachineError` or an
``OSError``: the machine refused, e.g. a full or read-only disk, on one line).
"""

from __future__ import annotations

import errno

__all__ = [
    "StudyError",
    "ProtocolError",
    "DataError",
    "RunFolderError",
    "RecordingError",
    "LogError",
    "PluginError",
    "UnknownRecord",
    "MachineError",
    "ENVIRONMENT_ERRNOS",
]


class StudyError(Exception):
    """Base class of every error caused by user input."""


class ProtocolError(StudyError, ValueError):
    """A protocol file is malformed or inconsistent.

    Parameters
    ----------
    message : str
        What is wrong and what is allowed.
    file : str, optional
        The protocol file.
    line : int, optional
        1-based line of the offending key.
    path : str, optional
        Dotted path of the offending key (``order.max_run.stiffness``).
    """

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None,
                 path: str | None = None) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.path = path
        super().__init__(str(self))

    def __str__(self) -> str:
        where = ""
        if self.file is not None:
            where = f"{self.file}:{self.line}: " if self.line is not None else f"{self.file}: "
        key = f"{self.path}: " if self.path else ""
        return f"{where}{key}{self.message}"


class DataError(StudyError, ValueError):
    """A data table (trials, long-format ANOVA input) cannot be analysed as asked."""


class RunFolderError(StudyError, FileExistsError):
    """A run folder is not in a state the requested operation accepts."""


class RecordingError(StudyError, OSError):
    """A recording file cannot be read or repaired."""


class LogError(StudyError, ValueError):
    """A log of a participant (a recording or a CSV file) cannot be replayed: the message names
    the file and the problem."""


class PluginError(StudyError, ImportError):
    """A plug-in (an entry point of another distribution) cannot be loaded or breaks its
    contract."""


class UnknownRecord(StudyError, KeyError):
    """A name that no registry record has (a task, stage, participant model, environment,
    report): what every registry's accessor raises, naming the registered ones. A
    :class:`StudyError` for the command line, a ``KeyError`` for code that looks names up."""

    def __str__(self) -> str:  # the message, not KeyError's repr of it
        return str(self.args[0]) if self.args else ""


class MachineError(Exception):
    """The machine refused what a command needs (a read-only or full disk, a permission): not
    the user's input. The command line prints its message, which says what to do, and exits
    with 1."""


ENVIRONMENT_ERRNOS = frozenset({errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC,
                                errno.EDQUOT})
"""``OSError`` numbers that are the machine's doing rather than a wrong path."""
