"""``study recording``: one MCAP recording on its own, ``inspect`` (its topics, message counts,
time range and metadata)."""

from __future__ import annotations

import argparse

from study.cli.command import Command, Group
from study.cli.console import emit
from study.cli.options import json_flag

__all__ = ["RECORDING"]


def _inspect_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="recording (.mcap)")
    json_flag(p)


def _cmd_inspect(args: argparse.Namespace) -> int:
    from study.recording import inspect_recording, recording_table

    info = inspect_recording(args.file)
    return emit(args.json, info.to_dict(), recording_table(info))


INSPECT = Command("inspect", "topics, counts, time range and metadata of an MCAP file",
                  _inspect_arguments, _cmd_inspect, old_name="inspect")

RECORDING = Group("recording", "an MCAP recording: its topics, counts, time range, metadata",
                  (INSPECT,))
"""``study recording``."""
