"""Study reports: the contract and registry of ``study report``, the generic report, the
ANOVA tables and figures written into a run folder."""

from study.lazy import lazy_exports

__all__ = ["Report", "ReportSpec", "report_for", "report_spec", "report_specs", "write_report"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "Report": "study.reports.contract",
    "ReportSpec": "study.reports.contract",
    "report_for": "study.reports.registry",
    "report_spec": "study.reports.registry",
    "report_specs": "study.reports.registry",
    "write_report": "study.reports.write",
})
