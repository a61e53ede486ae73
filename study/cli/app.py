"""The ``study`` command: parse arguments, call the library, print.

Exit codes: 0 success, 1 a failure while running, 2 bad input (usage, protocol, data, run folder).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from study.cli.console import _err, _one_line, _out
from study.cli.logs import LOG_COMMANDS, add_log_parsers
from study.cli.stability import STABILITY_COMMANDS, add_stability_parsers
from study.errors import MachineError, StudyError
from study.parallel import check_workers

__all__ = ["main", "build_parser"]

def _protocol_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("protocol", help="protocol YAML file")
    p.add_argument("--participants", type=int, metavar="N", help="replace participants.count")
    p.add_argument("--seed", type=int, metavar="S", help="replace the protocol's seed")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="set a trial parameter, e.g. --set environment.damping=2 (repeatable)")


def _long_table_options(p: argparse.ArgumentParser) -> None:
    """The table and its columns, as ``anova`` and ``posthoc`` read a long-format table."""
    p.add_argument("table", help="CSV file, one row per observation")
    p.add_argument("--dv", required=True, help="dependent variable column")
    p.add_argument("--within", required=True, nargs="+", metavar="FACTOR",
                   help="within-subject factor columns")
    p.add_argument("--subject", required=True, help="subject column")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``study``."""
    parser = argparse.ArgumentParser(prog="study", description="Pilot haptics user studies in "
                                     "simulation: protocols, sessions, recordings, ANOVA.")
    from study import __version__

    parser.add_argument("--version", action="version", version=f"study {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    add_stability_parsers(sub)
    add_log_parsers(sub)

    p = sub.add_parser("validate", help="check a protocol")
    _protocol_options(p)

    p = sub.add_parser("plan", help="print the schedule a protocol would run")
    _protocol_options(p)
    p.add_argument("--csv", action="store_true", help="print plan.csv instead of a table")
    p.add_argument("--stability", action="store_true",
                   help="print each condition's predicted passivity margin instead (Colgate)")
    p.add_argument("--json", action="store_true", help="with --stability: machine-readable")

    p = sub.add_parser("run", help="run a protocol into a run folder")
    _protocol_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="run folder")
    p.add_argument("--resume", action="store_true", help="finish an interrupted run in DIR")
    p.add_argument("--force", action="store_true", help="replace the run in DIR")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="participants simulated in parallel (results do not depend on it)")
    p.add_argument("--dask", metavar="ADDR", help="simulate on a dask cluster (tcp://host:port)")

    p = sub.add_parser("inspect", help="topics, counts, time range and metadata of an MCAP file")
    p.add_argument("file", help="recording (.mcap)")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    p = sub.add_parser("anova", help="repeated-measures ANOVA of a long-format table")
    _long_table_options(p)
    p.add_argument("--aggregate", choices=["mean"], help="combine replicates per cell")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    p.add_argument("--drop-incomplete", action="store_true",
                   help="leave out subjects lacking a cell (with a warning) instead of failing")

    p = sub.add_parser("posthoc", help="pairwise paired comparisons / simple effects of a long table")
    _long_table_options(p)
    p.add_argument("--factor", required=True, help="factor whose levels are compared")
    p.add_argument("--by", nargs="+", metavar="FACTOR", help="compare within each level of these")
    p.add_argument("--adjust", choices=["holm", "bonferroni", "none"], default="holm",
                   help="multiple-comparison adjustment (default holm)")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    p = sub.add_parser("analyze", help="the protocol's analysis of a run folder")
    p.add_argument("folder", metavar="DIR", help="run folder")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--drop-incomplete", action="store_true",
                   help="leave out participants lacking a cell (with a warning) instead of failing")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="analyse an unfinished run (the output says so)")
    p.add_argument("--posthoc", action="store_true",
                   help="follow up significant effects (pairwise comparisons, simple effects)")
    p.add_argument("--plots", action="store_true",
                   help="write DIR/anova_table.{md,tex,csv} and figures in DIR/figures/")
    p.add_argument("--svg", action="store_true", help="with --plots, also write SVG figures")
    p.add_argument("--correction", choices=["none", "gg", "hf"], default="none",
                   help="sphericity correction of the p-values in tables and figures")

    p = sub.add_parser("power", help="power per effect and sample size, from a design or a "
                                     "protocol's digital twin")
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--design", help="within design in Superpower syntax, e.g. 2w*2w*2w")
    source.add_argument("--protocol", metavar="P.yaml",
                        help="simulate a pool of the protocol's participants and resample it")
    p.add_argument("--mu", type=float, nargs="+", help="cell means, last factor fastest (--design)")
    p.add_argument("--sd", type=float, help="common standard deviation (--design)")
    p.add_argument("--r", type=float, help="common correlation between cells (--design)")
    p.add_argument("--pool", type=int, default=40, metavar="N",
                   help="participants simulated for the twin (--protocol; default 40)")
    p.add_argument("--n", dest="ns", type=int, nargs="+", required=True, metavar="N",
                   help="sample sizes")
    p.add_argument("--sims", type=int, default=10000, help="simulated studies per sample size")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level")
    p.add_argument("--correction", choices=["none", "gg", "hf"], default="none", type=str.lower,
                   help="sphericity correction")
    p.add_argument("--seed", type=int, help="seed (default 0, or the protocol's seed)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="local processes")
    p.add_argument("--dask", metavar="ADDR", help="run on a dask cluster (tcp://host:port)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", metavar="FILE.png", help="write the power curve (one per dv for "
                                                     "--protocol: FILE_dv.png)")

    p = sub.add_parser("report", help="the run's study report (the protocol's report: key, its "
                                      "study's or task's registered report, else the generic "
                                      "one; writes DIR/report.md and its tables and figures)")
    p.add_argument("folder", metavar="DIR", help="run folder")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    sub.add_parser("schema", help="print the JSON Schema of the protocol format")

    p = sub.add_parser("plugins", help="the registered tasks, stages, participant models, "
                                       "environments and reports, and the package of each")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    p = sub.add_parser("check", help="check the contracts of a protocol's task, participant "
                                     "model, controller stages and environment with a short run "
                                     "of its first condition (the task's short_trial overrides, "
                                     "then any --set), twice with one seed")
    _protocol_options(p)
    return parser


def _load(args: argparse.Namespace):
    from study.protocol import load_protocol, make_plan

    protocol = load_protocol(args.protocol, participants=args.participants, seed=args.seed,
                             overrides=args.overrides)
    plan = make_plan(protocol)
    for warning in plan.warnings:
        _err.print(f"warning: {args.protocol}: {warning}")
    return protocol, plan


def _cmd_validate(args: argparse.Namespace) -> int:
    protocol, plan = _load(args)
    spec = protocol.spec
    _out.print(f"{args.protocol}: valid: {len(protocol.conditions)} conditions x "
               f"{spec.repetitions} repetitions, {spec.participants.count} participants, "
               f"{len(plan.trials)} trials")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from study.protocol import plan_csv

    protocol, plan = _load(args)
    if args.stability:
        return _print_stability(protocol, args.json)
    if args.csv:
        sys.stdout.write(plan_csv(plan))
        return 0
    table = Table(title=f"Plan of {args.protocol}", show_lines=False)
    from study.protocol.plan import condition_label

    for col in ("participant", "block", "trial", "rep", "condition", *plan.factors, "seed"):
        table.add_column(col, justify="right" if col in ("block", "trial", "rep", "seed") else "left")
    last = None
    for t in plan.trials:
        if last is not None and t.participant != last:
            table.add_section()
        last = t.participant
        table.add_row(t.participant, str(t.block), str(t.trial), str(t.repetition),
                      condition_label(t), *(t.level(f) for f in plan.factors), str(t.seed))
    _out.print(table)
    return 0


def _print_stability(protocol: Any, as_json: bool) -> int:
    from study.protocol.margins import predicted_margins

    margins = predicted_margins(protocol)
    if as_json:
        print(json.dumps(margins.as_dict(), indent=2))
        return 0
    conditions = margins.conditions
    labels = list(conditions[0].device_alone) if conditions else []
    table = Table(title=f"Predicted passivity of {protocol.file} (Colgate's margin, N s/m; "
                        "negative: passivity not guaranteed)")
    table.add_column("condition")
    for label in labels:
        table.add_column(f"{label}, device alone", justify="right")
        table.add_column(f"{label}, hand held", justify="right")
    for c in conditions:
        table.add_row(c.condition, *(f"{margin[label]:.3g}" for label in labels
                                     for margin in (c.device_alone, c.hand_held)))
    _out.print(table)
    _out.print(f"hand held: the participant population's mean hand damping, "
               f"{margins.hand_damping:g} N s/m, added to the device's. A negative margin "
               "predicts that the rendering may be active (Colgate and Schenkel's condition is "
               "sufficient, not necessary: the simulation decides).")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from study.run.runner import RunTerminated, run_study

    check_workers(args.jobs, args.dask)
    protocol, plan = _load(args)

    def terminated(signum: int, frame: Any) -> None:
        raise RunTerminated(signum)

    signal.signal(signal.SIGTERM, terminated)
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("trials"), TimeRemainingColumn())
    bar = Progress(*columns, console=_err, transient=False)
    task = bar.add_task(protocol.spec.study, total=len(plan.trials))

    def progress(done: int, total: int) -> None:  # the bar appears once the run folder is held
        bar.start()
        bar.update(task, completed=done)

    try:
        summary = run_study(protocol, plan, args.out, resume=args.resume, force=args.force,
                            jobs=args.jobs, dask=args.dask, progress=progress,
                            notice=lambda text: _err.print(f"note: {text}", markup=False))
    finally:
        bar.stop()
    note = f", {summary.already_done} were already done" if summary.already_done else ""
    judged = ("" if summary.judged is None else
              f"; judged unstable {summary.judged['unstable']}, marginal "
              f"{summary.judged['marginal']}")
    _out.print(f"{summary.folder}: {summary.ran} trials run{note}; "
               f"{summary.unstable} diverged{judged}; next: study analyze {summary.folder}",
               markup=False)
    return 0


def _cmd_inspect(args: argparse.Namespace) -> int:
    from study.recording import inspect_recording, recording_table

    info = inspect_recording(args.file)
    if args.json:
        print(json.dumps(info.to_dict(), indent=2))
    else:
        _out.print(recording_table(info))
    return 0


def _print_anova(results, as_json: bool, single: bool) -> None:
    from study.stats.tables import anova_table

    if as_json:
        payload = results[0].to_dict() if single else [r.to_dict() for r in results]
        print(json.dumps(payload, indent=2))
        return
    for r in results:
        reps = (f"{r.replicates[0]}" if r.replicates[0] == r.replicates[1]
                else f"{r.replicates[0]}-{r.replicates[1]}")
        _out.print(anova_table(r))
        _out.print(f"  {r.n_subjects} subjects, {reps} replicate(s) per cell\n")


def _warn(results) -> None:
    for r in results:
        for warning in getattr(r, "warnings", ()):
            _err.print(f"warning: {r.dv}: {warning}", markup=False)


def _print_posthoc(results) -> None:
    from study.stats.posthoc import posthoc_table, simple_effects_table

    for r in results:
        _out.print(posthoc_table(r))
        simple = simple_effects_table(r)
        if simple is not None:
            _out.print(simple)


def _read_csv(path: str):
    import pandas as pd

    try:
        return pd.read_csv(path)
    except FileNotFoundError:
        raise StudyError(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise StudyError(f"{path}: cannot read as CSV: {exc}") from None


def _cmd_anova(args: argparse.Namespace) -> int:
    from study.stats.anova_frame import rm_anova

    data = _read_csv(args.table)
    try:
        result = rm_anova(data, dv=args.dv, within=args.within, subject=args.subject,
                          aggregate=args.aggregate, drop_incomplete=args.drop_incomplete)
    except StudyError as exc:
        raise type(exc)(f"{args.table}: {exc}") from None
    _warn([result])
    _print_anova([result], args.json, single=True)
    return 0


def _cmd_posthoc(args: argparse.Namespace) -> int:
    from study.stats.posthoc import pairwise

    data = _read_csv(args.table)
    try:
        result = pairwise(data, args.dv, args.within, args.subject, args.factor,
                          by=tuple(args.by) if args.by else None, adjust=args.adjust)
    except StudyError as exc:
        raise type(exc)(f"{args.table}: {exc}") from None
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        _print_posthoc([result])
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from study.run.analysis import analyze_run, posthoc_run

    folder = Path(args.folder)
    results = analyze_run(folder, drop_incomplete=args.drop_incomplete,
                          allow_incomplete=args.allow_incomplete)
    _warn(results)
    followups = posthoc_run(folder, results) if args.posthoc else []
    if args.json:
        payload = [r.to_dict() for r in results]
        if args.posthoc:
            for item, r in zip(payload, results):
                item["posthoc"] = [f.to_dict() for f in followups if f.dv == r.dv]
        print(json.dumps(payload, indent=2))
    else:
        _print_anova(results, False, single=False)
        _print_posthoc(followups)
    if args.plots:
        from study.reports.figures import plot_run
        from study.reports.tables import write_tables

        formats = ("png", "svg") if args.svg else ("png",)
        written = write_tables(results, folder, correction=args.correction)
        written += plot_run(folder, results, folder / "figures", formats,
                            correction=args.correction)
        _err.print(f"wrote {len(written)} files: {folder / 'anova_table.md'}, "
                   f"{folder / 'figures'}/ ...", markup=False)
    return 0


def _cmd_power(args: argparse.Namespace) -> int:
    from study.reports.power_curve import power_curve
    from study.stats.power import design_power, power_table

    if args.design is not None:
        missing = [flag for flag, value in (("--mu", args.mu), ("--sd", args.sd), ("--r", args.r))
                   if value is None]
        if missing:
            raise StudyError(f"--design needs {', '.join(missing)}")
        results = {None: design_power(args.design, args.mu, args.sd, args.r, args.ns, args.sims,
                                      alpha=args.alpha, correction=args.correction,
                                      seed=0 if args.seed is None else args.seed,
                                      jobs=args.jobs, dask=args.dask)}
    else:
        from study.protocol import load_protocol
        from study.run.twin import simulate_pool, twin_power

        protocol = load_protocol(args.protocol)
        _err.print(f"simulating {args.pool} participants of {args.protocol} ...", markup=False)
        pool = simulate_pool(protocol, args.pool, jobs=args.jobs, dask=args.dask)
        results = twin_power(pool, args.ns, args.sims, alpha=args.alpha,
                             correction=args.correction, seed=args.seed)
    if args.plot:
        for dv, result in results.items():
            path = Path(args.plot)
            if dv is not None:
                path = path.with_name(f"{path.stem}_{dv}{path.suffix or '.png'}")
            power_curve(result, path)
            _err.print(f"wrote {path}", markup=False)
    if args.json:
        records = [{**({"dv": dv} if dv is not None else {}), **record}
                   for dv, result in results.items() for record in result.to_dict()["power"]]
        print(json.dumps({"power": records}, indent=2))
    else:
        for result in results.values():
            _out.print(power_table(result))
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from study.reports.write import write_report

    chosen, report = write_report(Path(args.folder))
    _warn(report.results)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        _out.print(report.render())
    _err.print(f"{chosen.name} report; wrote {', '.join(map(str, report.files))}", markup=False)
    return 0


def _cmd_schema(args: argparse.Namespace) -> int:
    from study.protocol import protocol_json_schema

    print(json.dumps(protocol_json_schema(), indent=2))
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    from study.protocol.plugins import PLUGIN_COLUMNS, registered_plugins

    rows = [plugin.as_dict() for plugin in registered_plugins()]
    if args.json:
        print(json.dumps({"plugins": rows}, indent=2))
        return 0
    table = Table(title="registered plug-ins", title_justify="left")
    for column in PLUGIN_COLUMNS:
        table.add_column(column)
    for row in rows:
        table.add_row(*(row[c] for c in PLUGIN_COLUMNS))
    _out.print(table)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from study.control.check import check_stage
    from study.control.registry import stage_spec
    from study.environments.check import check_environment
    from study.participants.check import check_participant
    from study.tasks.check import check_task

    protocol, _ = _load(args)
    if protocol.task.short_trial:  # a short trial of the same protocol; the user's --set last
        args.overrides = [*protocol.task.short_trial, *(args.overrides or [])]
        protocol, _ = _load(args)
    params = protocol.trial_params(protocol.conditions[0])
    task, model = protocol.task, protocol.participant_model
    checks = [(f"task {task.name}", lambda: check_task(task, params=params,
                                                        participant=model.name)),
              (f"participant model {model.name} ({task.name})", lambda: check_participant(model))]
    for stage in getattr(params.controller, "chain", ()):
        checks.append((f"stage {stage.stage}",
                       lambda stage=stage: check_stage(stage_spec(stage.stage), config=stage)))
    environment = protocol.environment
    if environment is not None:
        checks.append((f"environment {environment.name}",
                       lambda: check_environment(environment, config=params.environment)))
    for what, check in checks:
        _out.print(f"{what}: ok ({', '.join(check())})", markup=False)
    return 0


_COMMANDS = {"validate": _cmd_validate, "plan": _cmd_plan, "run": _cmd_run,
             "inspect": _cmd_inspect, "anova": _cmd_anova, "posthoc": _cmd_posthoc,
             "analyze": _cmd_analyze, "power": _cmd_power, "report": _cmd_report,
             "schema": _cmd_schema, "plugins": _cmd_plugins, "check": _cmd_check}


def _command(name: str) -> Callable[[argparse.Namespace], int]:
    return _COMMANDS.get(name) or STABILITY_COMMANDS.get(name) or LOG_COMMANDS[name]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``study``; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return _command(args.command)(args)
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
