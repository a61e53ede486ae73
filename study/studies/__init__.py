"""What belongs to one paper's study: its published values (as data, with their source), its
report and its figures. One package per study (``friction_compensation``, ...); each registers
its report with :mod:`study.reports.registry`."""

__all__: list[str] = []
