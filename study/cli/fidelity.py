"""``study fidelity``: the ledger of the platform against its five source papers (thin: parse,
call :mod:`study.fidelity`, print)."""

from __future__ import annotations

import argparse
import json
from importlib import resources
from pathlib import Path

from rich.table import Table
from rich.text import Text

from study.cli.command import Command
from study.cli.console import _err, _out, emit
from study.cli.options import jobs_option, json_flag
from study.errors import StudyError
from study.files import atomic_write
from study.parallel import check_workers

__all__ = ["FIDELITY"]

_KIND_STYLE = {"held-out": "green", "by construction": "cyan", "contradicted": "red",
               "not comparable": "yellow"}


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--paper", action="append", default=[], metavar="NNN",
                   help="only this paper's entries (000 to 004; repeatable)")
    p.add_argument("--only", action="append", default=[], metavar="ID",
                   help="only this entry (e.g. 003.elbow_zwidth; repeatable)")
    p.add_argument("--protocols", type=Path, default=None, metavar="DIR",
                   help="the shipped protocols (default: ./protocols, else the checkout's)")
    p.add_argument("--runs", type=Path, default=None, metavar="DIR",
                   help="keep the shipped protocols' runs in DIR and use finished ones found "
                        "there again (default: a temporary folder)")
    jobs_option(p, "worker processes of each run (default 1)")
    p.add_argument("--markdown", action="store_true", help="print the ledger as Markdown")
    p.add_argument("--check", action="store_true",
                   help="exit 1 if a value moved from the one stored with its entry")
    p.add_argument("--update", action="store_true",
                   help="store the recomputed values with the entries (a checkout's "
                        "study/fidelity/papers/*.json)")
    json_flag(p)


def _protocols(given: Path | None) -> Path:
    if given is not None:
        return given
    here = Path("protocols")
    if here.is_dir():
        return here
    import study

    return Path(study.__file__).resolve().parents[1] / "protocols"


def _selected(args: argparse.Namespace):
    from study.fidelity import papers

    chosen = papers()
    known = {p.paper[:3] for p in chosen}
    unknown = sorted(set(args.paper) - known)
    if unknown:
        raise StudyError(f"--paper {unknown[0]}: no such paper in the ledger (known: "
                         f"{', '.join(sorted(known))})")
    if args.paper:
        chosen = [p for p in chosen if p.paper[:3] in args.paper]
    if args.only:
        ids = {e.id for p in chosen for e in p.entries}
        missing = sorted(set(args.only) - ids)
        if missing:
            raise StudyError(f"--only {missing[0]}: no such entry (see study fidelity --json "
                             "for the ids)")
        chosen = [p.model_copy(update={"entries": tuple(e for e in p.entries
                                                         if e.id in args.only)})
                  for p in chosen]
        chosen = [p for p in chosen if p.entries]
    return chosen


def _table(rows) -> Table:
    from study.fidelity.ledger import format_value

    table = Table(title="Fidelity ledger: the platform against its source papers")
    for column in ("entry", "what (where)", "published", "simulated", "ratio", "kind"):
        table.add_column(column, justify="right" if column in ("simulated", "ratio") else "left")
    for row in rows:
        e = row.entry
        table.add_row(Text(e.id), Text(f"{e.what} ({e.source})"), Text(e.published_text),
                      Text(format_value(row.simulated, e.unit)),
                      Text("" if row.ratio is None else f"{row.ratio:.2f}"),
                      Text(row.kind, style=_KIND_STYLE[row.kind]))
    return table


def _update(rows) -> list[Path]:
    """Store each row's value with its entry in the package's ledger files."""
    values = {row.entry.id: row.simulated for row in rows}
    folder = Path(str(resources.files("study.fidelity") / "papers"))
    written = []
    for path in sorted(folder.glob("*.json")):
        data = json.loads(path.read_text(encoding="utf-8"))
        touched = False
        for entry in data["entries"]:
            if entry["id"] in values:
                entry["simulated"] = values[entry["id"]]
                touched = True
        if touched:
            atomic_write(path, json.dumps(data, indent=2, ensure_ascii=False) + "\n")
            written.append(path)
    return written


def _cmd_fidelity(args: argparse.Namespace) -> int:
    from study.fidelity import ShippedRuns, compute_ledger, ledger_markdown
    from study.fidelity.ledger import summary

    check_workers(args.jobs, None)
    chosen = _selected(args)
    runs = ShippedRuns(_protocols(args.protocols), args.runs, args.jobs)
    try:
        rows = compute_ledger(chosen, runs)
    finally:
        runs.close()
    if args.update:
        for path in _update(rows):
            _err.print(f"wrote {path}", markup=False)
    moved = [row for row in rows if row.moved()]
    if args.markdown:
        _out.print(ledger_markdown(rows), markup=False, highlight=False, end="")
    else:
        emit(args.json, {"entries": [row.as_dict() for row in rows],
                         "moved": [row.entry.id for row in moved]},
             _table(rows), Text(summary(rows)))
    if args.check and moved and not args.update:
        for row in moved:
            _err.print(f"moved: {row.entry.id}: {row.simulated!r}, stored "
                       f"{row.entry.simulated!r}", markup=False)
        return 1
    return 0


FIDELITY = Command(
    "fidelity", "the platform against its five source papers: each published number, the "
    "simulated value, and whether it is held-out, by construction, contradicted or not "
    "comparable", _arguments, _cmd_fidelity,
    description="Recompute the fidelity ledger (study/fidelity/papers/*.json): every published "
                "number of the five source papers the platform compares with, the simulated "
                "value (running the shipped protocols it needs), the ratio and its kind. "
                "--check fails when a value moved from the one stored with its entry.")
