"""A command of ``study`` as a record defined beside its handler (:class:`Command`), a group of
them under one name (:class:`Group`, as ``study lab zwidth``), and the listing of both that a
parser's ``--help`` prints (:func:`add_commands`)."""

from __future__ import annotations

import argparse
import shutil
import textwrap
from dataclasses import dataclass
from typing import Callable, Sequence, Union

__all__ = ["Command", "Group", "Handler", "add_commands"]

Handler = Callable[[argparse.Namespace], int]
"""What runs a command: the parsed arguments in, the exit code out."""


@dataclass(frozen=True)
class Command:
    """One command: what ``--help`` says of it, its arguments and its handler.

    Attributes
    ----------
    name : str
        The word that calls it (``zwidth`` in ``study lab zwidth``).
    help : str
        One line for the listing of its parent.
    arguments : callable
        Adds its arguments to its parser.
    handler : Handler
        Runs it.
    description : str
        The longer text of its own ``--help`` (default: ``help``).
    old_name : str or None
        The top-level name it had before the groups (``zwidth``, ``fit-participants``), which
        still calls it for one release, with a note of the new name; None for a command that
        kept its name.
    """

    name: str
    help: str
    arguments: Callable[[argparse.ArgumentParser], None]
    handler: Handler
    description: str = ""
    old_name: str | None = None

    def add_to(self, sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
        """Its parser, added to ``sub`` (a parser's subcommands)."""
        parser = sub.add_parser(self.name, help=self.help,
                                description=self.description or self.help)
        self.arguments(parser)
        parser.set_defaults(handler=self.handler)
        return parser


@dataclass(frozen=True)
class Group:
    """Commands under one name by concept (``study lab ...``).

    Attributes
    ----------
    name : str
        The word that opens it.
    help : str
        One line for the listing of ``study --help`` (and the first line of its own).
    commands : tuple of Command
        Its commands, in the order its ``--help`` lists them.
    """

    name: str
    help: str
    commands: tuple[Command, ...]

    def add_to(self, sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
        """Its parser and its commands', added to ``sub``."""
        parser = sub.add_parser(self.name, help=self.help)
        add_commands(parser, self.help, [("commands", self.commands)], dest="subcommand")
        return parser


Listed = Union[Command, Group]


def add_commands(parser: argparse.ArgumentParser, intro: str,
                 sections: Sequence[tuple[str, Sequence[Listed]]], *, dest: str,
                 options: str = "[-h]", epilog: str | None = None) -> None:
    """Give ``parser`` the commands and groups of ``sections``, and a ``--help`` that lists
    them under each section's heading, one line of help each, before the options.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser they are added to (``study``, or a group's).
    intro : str
        The paragraph its help opens with.
    sections : sequence of (heading, commands and groups)
        What it lists, in order.
    dest : str
        The attribute of the parsed arguments that names the one chosen.
    options : str
        The parser's own options as its usage line shows them.
    epilog : str, optional
        A paragraph after the options.
    """
    sub = parser.add_subparsers(dest=dest, required=True, metavar="COMMAND", prog=parser.prog,
                                help=argparse.SUPPRESS)  # listed by the description instead
    for _, items in sections:
        for item in items:
            item.add_to(sub)
    width = max(shutil.get_terminal_size().columns - 2, 40)  # argparse's own width
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.usage = f"%(prog)s {options} COMMAND ..."
    column = max(len(item.name) for _, items in sections for item in items) + 4
    parser.description = "\n\n".join([_fill(intro, width), *(
        _section(heading, items, column, width) for heading, items in sections)])
    parser.epilog = None if epilog is None else _fill(epilog, width)


def _fill(text: str, width: int) -> str:
    return textwrap.fill(text, width)


def _section(heading: str, items: Sequence[Listed], column: int, width: int) -> str:
    lines = [f"{heading}:"]
    for item in items:
        lines.append(textwrap.fill(item.help, width, initial_indent=f"  {item.name:<{column - 2}}",
                                   subsequent_indent=" " * column))
    return "\n".join(lines)
