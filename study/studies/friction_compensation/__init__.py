"""The friction-compensation study of ``004_c3ba82d0c61c859a.txt``: its published Tables 2 and
3 (``published.json``) and its report (Tables 2 and 3 beside the paper's, Figs. 8 and 9)."""

from study.reports.contract import ReportSpec

__all__ = ["REPORT"]

REPORT = ReportSpec(
    name="friction_compensation",
    write="study.studies.friction_compensation.report:write",
    studies=("friction-compensation",),
    description="004's Tables 2 and 3 beside the simulated ones, Figs. 8 and 9",
)
"""The study's report in the registry (the report of protocols whose study is
``friction-compensation``)."""
