"""The reports ``study report`` can write, and which one a run gets.

The built-in reports are registered here (the generic one, and each shipped study's under
:mod:`study.studies`); a lab's package adds its own through the ``study.reports`` entry-point
group (:mod:`study.plugins`), each entry point naming a
:class:`~study.reports.contract.ReportSpec`.
"""

from __future__ import annotations

from study.plugins import Registry
from study.reports.contract import ReportSpec, report_declaration_problems

__all__ = ["GENERIC", "REGISTRY", "report_specs", "report_spec", "report_for"]

GENERIC = ReportSpec("generic", "study.reports.generic:write_generic_report",
                     description="design, trial counts, unstable trials, the protocol's ANOVA "
                                 "tables and figures")
"""The report of any run."""


def _builtins() -> tuple[ReportSpec, ...]:
    from study.studies.friction_compensation import REPORT as FRICTION
    from study.studies.optimal_posture import REPORT as POSTURE
    from study.studies.transparency import REPORT as TRANSPARENCY

    return GENERIC, FRICTION, POSTURE, TRANSPARENCY


REGISTRY: Registry[ReportSpec] = Registry("study.reports", ReportSpec, _builtins, "report",
                                          check=report_declaration_problems)
"""The report registry."""


report_specs = REGISTRY.all
"""Every registered report by name: the built-ins, then the plug-ins'."""
report_spec = REGISTRY.get
"""The report called ``name`` (:class:`~study.errors.UnknownRecord` naming the registered ones
if there is none)."""


def report_for(named: str | None, study: str, task: str) -> ReportSpec:
    """The report of a run: ``named`` (the protocol's ``report`` key) if given, else the first
    registered for ``study``, else for ``task``, else :data:`GENERIC`."""
    if named is not None:
        return report_spec(named)
    reports = list(REGISTRY.all().values())
    for spec in reports:
        if study in spec.studies:
            return spec
    for spec in reports:
        if task in spec.tasks:
            return spec
    return GENERIC
