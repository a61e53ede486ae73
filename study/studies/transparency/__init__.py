"""The transparency study of ``001_4e2ed895d99ab215.txt``: the PHANTOM model's transparency
bandwidth with no compensation, the friction study's model-based compensation and 001's
adaptive cancellation (``protocols/transparency.yaml``, task ``transparency_chirp``). Its report
(:mod:`~study.studies.transparency.report`) writes ``bandwidth.csv`` and the Bode figure."""

from study.reports.contract import ReportSpec

__all__ = ["REPORT"]

REPORT = ReportSpec(
    name="transparency",
    write="study.studies.transparency.report:write",
    studies=("transparency",),
    tasks=("transparency_chirp",),
    description="001's transparency bandwidth per condition, beside its 7 -> 35 Hz; Bode figure",
)
"""The study's report in the registry."""
