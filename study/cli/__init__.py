"""The ``study`` command: :mod:`~study.cli.app` (the parser and the study's own workflow),
:mod:`~study.cli.logs` (people's logs), :mod:`~study.cli.stability` (the seeds' stability labs)
and :mod:`~study.cli.console` (the consoles and one-line errors they share)."""

from study.cli.app import main

__all__ = ["main"]
