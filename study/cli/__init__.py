"""The ``study`` command: :mod:`~study.cli.app` (the parser, the old names and the exit codes),
:mod:`~study.cli.workflow` (the study's own workflow, at the top), one module per group of the
rest (:mod:`~study.cli.lab`, :mod:`~study.cli.logs`, :mod:`~study.cli.table`,
:mod:`~study.cli.recording`, :mod:`~study.cli.protocol`), and what they share:
:mod:`~study.cli.command` (a command's record), :mod:`~study.cli.options` (the shared options)
and :mod:`~study.cli.console` (where they print, and how: JSON or tables)."""

from study.cli.app import main

__all__ = ["main"]
