"""``study protocol``: what a protocol may say, ``schema`` (the JSON Schema of its format) and
``plugins`` (the registered tasks, stages, participant models, environments and reports it can
name, and the package of each)."""

from __future__ import annotations

import argparse

from rich.table import Table

from study.cli.command import Command, Group
from study.cli.console import emit, print_json
from study.cli.options import json_flag

__all__ = ["PROTOCOL"]


def _cmd_schema(args: argparse.Namespace) -> int:
    from study.protocol import protocol_json_schema

    print_json(protocol_json_schema())
    return 0


SCHEMA = Command("schema", "print the JSON Schema of the protocol format", lambda p: None,
                 _cmd_schema, old_name="schema")


def _cmd_plugins(args: argparse.Namespace) -> int:
    from study.protocol.plugins import PLUGIN_COLUMNS, registered_plugins

    rows = [plugin.as_dict() for plugin in registered_plugins()]
    table = Table(title="registered plug-ins", title_justify="left")
    for column in PLUGIN_COLUMNS:
        table.add_column(column)
    for row in rows:
        table.add_row(*(row[c] for c in PLUGIN_COLUMNS))
    return emit(args.json, {"plugins": rows}, table)


PLUGINS = Command("plugins", "the registered plug-ins and the package of each", json_flag,
                  _cmd_plugins, old_name="plugins",
                  description="the registered tasks, stages, participant models, environments "
                              "and reports, and the package of each")

PROTOCOL = Group("protocol", "the protocol format's JSON Schema and the plug-ins it can name",
                 (SCHEMA, PLUGINS))
"""``study protocol``."""
