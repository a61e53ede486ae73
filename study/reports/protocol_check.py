"""Every contract check that applies to a protocol's plug-ins: what ``study check`` runs.

For a protocol: its task (a short trial, :attr:`~study.tasks.contract.TaskSpec.short_trial`,
of its first condition), its participant model against the task's motor interface, every
controller stage of its chain, its registered environment, its logged participant model (when it
has logged people), its analysis methods, and, given a finished run of the protocol, its report
(on copies of the run). Each check is the contract's own checker; this module only chooses
which apply and with what.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from study.control.check import check_stage
from study.control.registry import stage_spec
from study.environments.check import check_environment
from study.participants.check import check_logged, check_participant
from study.participants.registry import logged_spec
from study.protocol import load_protocol
from study.reports.check import check_report
from study.reports.registry import report_for
from study.stats.check import check_analysis
from study.stats.registry import analysis_spec
from study.tasks.check import check_task

__all__ = ["PluginCheck", "protocol_checks"]


@dataclass(frozen=True)
class PluginCheck:
    """One contract check of a protocol's plug-in.

    Attributes
    ----------
    what : str
        The plug-in (``"task wall_reach"``, ``"stage low_pass"``, ...).
    run : callable or None
        Runs the check: the names of the checks that passed, or
        :class:`~study.contract_check.ContractError` listing the problems; None when it cannot
        run here (``skipped`` says why).
    skipped : str
        Why the check does not run (empty when it does).
    """

    what: str
    run: Callable[[], list[str]] | None
    skipped: str = ""


def protocol_checks(protocol_file: str | Path, *, participants: int | None = None,
                    seed: int | None = None, overrides: Sequence[str] = (),
                    run_folder: str | Path | None = None) -> list[PluginCheck]:
    """The checks of the plug-ins of the protocol in ``protocol_file`` (loaded with the task's
    short-trial overrides first, then ``overrides``), in the order ``study check`` prints them.

    Parameters
    ----------
    protocol_file : path
        The protocol.
    participants, seed, overrides
        As ``study check --participants``, ``--seed`` and ``--set``.
    run_folder : path, optional
        A finished run of the protocol, for the report's check; without it the report is listed
        as not checked.

    Raises
    ------
    ProtocolError, LogError
        As :func:`study.protocol.load_protocol` for the protocol.
    """
    protocol = load_protocol(protocol_file, participants=participants, seed=seed,
                             overrides=list(overrides))
    if protocol.task.short_trial:  # a short trial of the same protocol; the user's --set last
        protocol = load_protocol(protocol_file, participants=participants, seed=seed,
                                 overrides=[*protocol.task.short_trial, *overrides])
    params = protocol.trial_params(protocol.conditions[0])
    task, model = protocol.task, protocol.participant_model
    checks = [PluginCheck(f"task {task.name}",
                          lambda: check_task(task, params=params, participant=model.name)),
              PluginCheck(f"participant model {model.name} ({task.name})",
                          lambda: check_participant(model, motor=task.motor))]
    for stage in getattr(params.controller, "chain", ()):
        checks.append(PluginCheck(f"stage {stage.stage}", lambda stage=stage: check_stage(
            stage_spec(stage.stage), config=stage)))
    environment = protocol.environment
    if environment is not None:
        checks.append(PluginCheck(f"environment {environment.name}", lambda: check_environment(
            environment, config=params.environment)))
    if protocol.logged is not None:
        checks.append(PluginCheck(f"logged participant model of {task.name}",
                                  lambda: check_logged(logged_spec(task.name), protocol)))
    if protocol.spec.analysis is not None:
        for name, _ in protocol.spec.analysis.selected():
            checks.append(PluginCheck(f"analysis method {name}",
                                      lambda name=name: check_analysis(analysis_spec(name))))
    report = report_for(protocol.spec.report, protocol.spec.study, task.name)
    checks.append(_report_check(report, run_folder))
    return checks


def _report_check(report: Any, run_folder: str | Path | None) -> PluginCheck:
    what = f"report {report.name}"
    if run_folder is None:
        return PluginCheck(what, None, "not checked: it needs a finished run of the protocol "
                                       "(--run DIR)")
    return PluginCheck(what, lambda: check_report(report, run_folder))
