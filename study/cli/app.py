"""The ``study`` command: its parser (the study's workflow at the top, the rest in groups), the
old top-level names of the grouped commands, and the exit codes.

Exit codes: 0 success, 1 a failure while running, 2 bad input (usage, protocol, data, run folder).
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

from study.cli.command import Group, add_commands
from study.cli.console import _err, _one_line
from study.cli.fidelity import FIDELITY
from study.cli.lab import LAB
from study.cli.logs import LOGS
from study.cli.protocol import PROTOCOL
from study.cli.recording import RECORDING
from study.cli.table import TABLE
from study.cli.workflow import WORKFLOW
from study.errors import MachineError, StudyError

__all__ = ["main", "build_parser", "GROUPS", "OLD_NAMES"]

GROUPS: tuple[Group, ...] = (LAB, LOGS, TABLE, RECORDING, PROTOCOL)
"""The groups of commands, in the order of ``study --help``."""

OLD_NAMES: dict[str, tuple[str, str]] = {
    command.old_name: (group.name, command.name)
    for group in GROUPS for command in group.commands if command.old_name is not None}
"""Old top-level name -> (group, command): ``study zwidth`` still runs ``study lab zwidth``
until the next release, with a note."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``study`` (the new names; :func:`main` maps the old ones)."""
    from study import __version__

    parser = argparse.ArgumentParser(prog="study")
    parser.add_argument("--version", action="version", version=f"study {__version__}")
    add_commands(parser, "Pilot haptics user studies in simulation: protocols, sessions, "
                         "recordings, ANOVA.",
                 [("the study's workflow", WORKFLOW), ("groups (study GROUP --help)", GROUPS),
                  ("the platform against its papers", (FIDELITY,))],
                 dest="command", options="[-h] [--version]",
                 epilog=f"The old names ({', '.join(OLD_NAMES)}) still work until the next "
                        "release, each with a note of its new one.")
    return parser


def _renamed(argv: list[str]) -> list[str]:
    """``argv`` with an old command name replaced by its group and new name (and a note of the
    change on stderr)."""
    if not argv or argv[0] not in OLD_NAMES:
        return argv
    new = " ".join(OLD_NAMES[argv[0]])
    _err.print(f"note: 'study {argv[0]}' is now 'study {new}'; the old name goes in the next "
               "release", markup=False)
    return [*OLD_NAMES[argv[0]], *argv[1:]]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``study``; returns the exit code."""
    args = build_parser().parse_args(_renamed(list(sys.argv[1:] if argv is None else argv)))
    try:
        return args.handler(args)
    except StudyError as exc:
        _err.print(_one_line(f"error: {exc}"), markup=False)
        return 2
    except MachineError as exc:
        _err.print(_one_line(f"error: {exc}"), markup=False)
        return 1
    except BrokenPipeError:  # output piped into head and the like
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        _err.print("interrupted; finish the run with --resume", markup=False)
        return 130
    except OSError as exc:  # the machine, not the input: disk full, read-only, permission
        where = f"{exc.filename}: " if exc.filename else ""
        _err.print(_one_line(f"error: {where}{exc.strerror or exc}; free the space or fix "
                             "the permission, then finish the run with --resume"), markup=False)
        return 1
    except BaseException as exc:
        if type(exc).__name__ != "RunTerminated":
            raise
        _err.print("terminated; finish the run with --resume", markup=False)
        return 143


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
