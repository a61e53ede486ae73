"""``study logs``: real people's logs, ``replay`` (how a run's logged participants followed
their logs), ``fit`` (a participant model's population fitted to logged people) and
``recover`` (parameter recovery) (thin: parse, call :mod:`study.people_logs` through
:mod:`study.run`, print)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.markup import escape
from rich.table import Table
from rich.text import Text

from study.cli.command import Command, Group
from study.cli.console import _err, emit
from study.cli.options import jobs_option, json_flag, plot_option
from study.errors import StudyError
from study.files import atomic_write
from study.parallel import check_workers
from study.reports.replay_figure import replay_figure
from study.run.fit import fit_participants

__all__ = ["LOGS"]


def _replay_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", help="a run folder with logged participants")
    p.add_argument("--participant", help="one participant (default: every logged one)")
    json_flag(p)
    plot_option(p, "write the logged and replayed motion of the first six trials as a PNG",
                metavar="FILE")


def _cmd_replay(args: argparse.Namespace) -> int:
    from study.run.compare import replay_tracks

    tracks = replay_tracks(args.run, args.participant)
    if args.plot:
        replay_figure(tracks, args.plot)
        _err.print(f"wrote {args.plot}", markup=False)
    rows = [t.row() for t in tracks]
    table = Table(title="Logged participants: the replayed handle against the log laid onto "
                        "the task")
    for col in ("participant", "trial", "condition", "log", "logged trial", "RMS (mm)",
                "extent (mm)"):
        table.add_column(col, justify="left" if col in ("participant", "condition", "log")
                         else "right", overflow="fold")
    for r in rows:
        table.add_row(escape(r["participant"]), str(r["trial"]), escape(r["condition"]),
                      escape(r["person"]),
                      str(r["logged_trial"]), f"{r['rms_error_mm']:.3g}",
                      f"{r['extent_mm']:.0f}")
    return emit(args.json, {"trials": rows}, table)


REPLAY = Command("replay", "how a run's logged participants followed their logs",
                 _replay_arguments, _cmd_replay, old_name="replay",
                 description="how a run's logged participants followed their logs: RMS distance "
                             "of the replayed handle from the log")


def _fit_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", help="a run folder, or logs (a recording, a CSV file or a folder "
                                  "of them)")
    p.add_argument("--task", required=True, help="the task whose participant model is fitted")
    p.add_argument("--model", default="synthetic", help="the participant model (default "
                                                        "synthetic)")
    p.add_argument("--out", required=True, metavar="FILE", help="the population file to write "
                                                                "(YAML)")
    p.add_argument("--protocol", help="the protocol the logs belong to: its questionnaire, "
                                      "population and participants.logged format (default: "
                                      "the run's or the recordings' own)")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    json_flag(p)


def _cmd_fit(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.is_dir():
        raise StudyError(f"--out {out}: a folder; name the population file to write")
    if out.exists() and not args.force:
        raise StudyError(f"{out} exists; pass --force to replace it")
    if not out.parent.is_dir():
        raise StudyError(f"{out.parent}: no such folder for --out")
    result = fit_participants(args.source, args.task, args.model, protocol_file=args.protocol)
    atomic_write(out, result.yaml())
    data = {"out": str(out), "population": result.population,
            "people": {f.person: {"trials": f.trials, "notes": list(f.notes),
                                  **{k: [e.value, e.se] for k, e in f.traits.items()},
                                  **{f"rating_bias[{k}]": [e.value, e.se]
                                     for k, e in f.biases.items()}}
                       for f in result.fits}}
    table = Table(title=f"Population of {args.model} ({args.task}) fitted to "
                        f"{len(result.fits)} logged people")
    for col in ("trait", "mean", "SE of mean", "SD", "min", "max", "people"):
        table.add_column(col, justify="left" if col == "trait" else "right", overflow="fold")
    for name, d in result.population.items():
        table.add_row(escape(name), *(f"{d[k]:.4g}" for k in ("mean", "mean_se", "sd", "min",
                                                               "max")),
                      str(d["n"]))
    emit(args.json, data, table, Text(f"wrote {out}: use it as participants.population_file"))
    if not args.json:
        for note in sorted({n for f in result.fits for n in f.notes}):
            _err.print(f"note: {note}", markup=False)
    return 0


FIT = Command("fit", "fit a participant model to logged people: the population they make",
              _fit_arguments, _cmd_fit, old_name="fit-participants",
              description="fit a participant model to logged people and write the population "
                          "they make")


def _recover_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--protocol", required=True, help="the protocol whose synthetic population "
                                                     "is the truth")
    p.add_argument("--participants", type=int, default=20, help="how many (default 20)")
    p.add_argument("--force-noise", type=float, default=0.0, metavar="N",
                   help="SD of a force sensor's white noise added to the recorded forces, N "
                        "(default 0: the simulation's exact forces)")
    p.add_argument("--out", help="keep the simulated run in this folder (default: discarded)")
    jobs_option(p, "participants simulated in parallel")
    json_flag(p)
    plot_option(p, "write the true-against-fitted scatter as a PNG", metavar="FILE")


def _cmd_recover(args: argparse.Namespace) -> int:
    from study.run.recover import recover

    if not 2 <= args.participants <= 10_000:
        raise StudyError(f"--participants {args.participants}: must lie in [2, 10000]")
    if not 0.0 <= args.force_noise < 100.0:
        raise StudyError(f"--force-noise {args.force_noise}: must lie in [0, 100) N")
    check_workers(args.jobs, None)
    if args.plot:
        if Path(args.plot).is_dir() or not Path(args.plot).parent.is_dir():
            raise StudyError(f"--plot {args.plot}: not a file in an existing folder")
    result = recover(args.protocol, args.participants, out=args.out, jobs=args.jobs,
                     force_noise_n=args.force_noise)
    if args.plot:
        from study.reports.recovery_figure import recovery_figure

        recovery_figure(result.traits, args.plot)
        _err.print(f"wrote {args.plot}", markup=False)
    rows = [t.row() for t in result.traits]
    table = Table(title=f"Parameter recovery: {result.participants} simulated participants of "
                        f"{result.protocol}, fitted back")
    for col in ("trait", "n", "true mean", "true SD", "bias", "RMS error", "r"):
        table.add_column(col, justify="left" if col == "trait" else "right", overflow="fold")
    for r in rows:
        table.add_row(escape(r["trait"]), str(r["n"]), *("-" if r[k] is None else f"{r[k]:.3g}"
                                                 for k in ("true_mean", "true_sd", "bias",
                                                           "rms_error", "correlation")))
    emit(args.json, {"protocol": result.protocol, "participants": result.participants,
                     "force_noise_n": result.force_noise_n, "traits": rows,
                     "notes": result.notes}, table)
    if not args.json:
        for note in result.notes:
            _err.print(f"note: {note}", markup=False)
    return 0


RECOVER = Command("recover", "parameter recovery: simulate a known population, fit it back",
                  _recover_arguments, _cmd_recover, old_name="recover",
                  description="parameter recovery: simulate a known population, fit it back, "
                              "compare")

LOGS = Group("logs", "people's logs: replay them, fit participant models, recover",
             (REPLAY, FIT, RECOVER))
"""``study logs``."""
