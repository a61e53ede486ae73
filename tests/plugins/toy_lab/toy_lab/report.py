"""The toy study's report: mean final error per condition, written to toy_report.md."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from study.reports.contract import ReportSpec


@dataclass
class ToyReport:
    table: dict
    results: tuple = ()
    files: tuple = field(default=())

    def render(self) -> str:
        return "\n".join(f"{c}: {e:.4f} m" for c, e in self.table.items())

    def to_dict(self) -> dict:
        return {"report": "toy", "final_error_m": self.table}


def write(folder: Path) -> ToyReport:
    from study.run.folder import load_trials

    trials = load_trials(Path(folder))
    table = trials.groupby("condition")["final_error_m"].mean().to_dict()
    report = ToyReport(table)
    path = Path(folder) / "toy_report.md"
    path.write_text("# Toy report\n\n" + report.render() + "\n", encoding="utf-8")
    report.files = (path,)
    return report


REPORT = ReportSpec("toy_report", "toy_lab.report:write", tasks=("toy_reach",),
                    description="mean final error per condition")
