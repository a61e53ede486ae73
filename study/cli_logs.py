"""The commands of ``study`` about logged participants: ``replay`` (how a run's logged
participants followed their logs), ``fit-participants`` and ``recover`` (thin: parse, call
:mod:`study.logs`, print)."""

from __future__ import annotations

import argparse
import json
from typing import Any, Callable

from rich.table import Table

from study.cli import _err, _out

__all__ = ["add_log_parsers", "LOG_COMMANDS"]


def add_log_parsers(sub: Any) -> None:
    """Add the logged-participant subcommands to the ``study`` parser's subparsers."""
    p = sub.add_parser("replay", help="how a run's logged participants followed their logs: "
                                      "RMS distance of the replayed handle from the log")
    p.add_argument("run", help="a run folder with logged participants")
    p.add_argument("--participant", help="one participant (default: every logged one)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", metavar="FILE", help="write the logged and replayed motion of the "
                                                  "first six trials as a PNG")


def _cmd_replay(args: argparse.Namespace) -> int:
    from study.logs.compare import replay_tracks

    tracks = replay_tracks(args.run, args.participant)
    if args.plot:
        from study.reports.replay_figure import replay_figure

        replay_figure(tracks, args.plot)
        _err.print(f"wrote {args.plot}", markup=False)
    rows = [t.row() for t in tracks]
    if args.json:
        print(json.dumps({"trials": rows}, indent=2))
        return 0
    table = Table(title="Logged participants: the replayed handle against the log laid onto "
                        "the task")
    for col in ("participant", "trial", "condition", "log", "logged trial", "RMS (mm)",
                "extent (mm)"):
        table.add_column(col, justify="left" if col in ("participant", "condition", "log")
                         else "right", overflow="fold")
    for r in rows:
        table.add_row(r["participant"], str(r["trial"]), r["condition"], r["person"],
                      str(r["logged_trial"]), f"{r['rms_error_mm']:.3g}",
                      f"{r['extent_mm']:.0f}")
    _out.print(table)
    return 0


LOG_COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "replay": _cmd_replay,
}
"""Command name -> function, merged into the command table of :mod:`study.cli`."""
