"""The friction-compensation study of ``004_c3ba82d0c61c859a.txt``.

The study pilots the experiment of *Model Based Compensation for Low Mass Objects Haptic
Manipulation in Virtual Environments*: ten subjects move a 0.47 kg object over an 8 cm cylinder
with a 6-DOF haptic interface (HI) whose viscous-friction compensation on each of the first
three axes is off or on (``mu1``, ``mu2``, ``mu3``; the eight conditions ``C1`` .. ``C8`` of its
Table 1, ``C8`` with all three on), twice each, every virtual trial after a reference trial with
the real object. Its modules:

* :mod:`~study.studies.friction_compensation.published`: the paper's design and its published
  Tables 2 and 3 (``published.json``, with notes on the text);
* :mod:`~study.studies.friction_compensation.tables`: Table 2 (mean distance between the HI
  control force and each of its components per axis, for one condition) and Table 3 (the 3-way
  repeated-measures ANOVA of realism and perceived load) of a run, beside the paper's;
* :mod:`~study.studies.friction_compensation.figures`: Fig. 8 (the HI control force and its
  components over one trial) and Fig. 9 (the effect of ``mu1`` on perceived load and the
  ``mu1 x mu2`` interaction on realism);
* :mod:`~study.studies.friction_compensation.report`: the report ``study report`` writes.
"""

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
