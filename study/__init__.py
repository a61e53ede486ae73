"""Pilot within-subject haptics user studies in simulation.

The rooms, from the command down: :mod:`study.cli` (the ``study`` command), :mod:`study.run`
(a plan worked through into a run folder, the digital twin, the protocol's analysis and the
workflows that run studies from people's logs), :mod:`study.reports` and :mod:`study.studies`
(reports of runs), :mod:`study.protocol` (YAML condition tables, plans and the cast of logged
people), :mod:`study.tasks` (each task's parameters and loop), :mod:`study.participants` (who
performs and answers), :mod:`study.people_logs` (readers of real people's logs),
:mod:`study.control`, :mod:`study.devices`, :mod:`study.environments` and
:mod:`study.stability` (what a trial simulates and how its stability is judged),
:mod:`study.stats` (statistics), :mod:`study.recording` (MCAP); beneath them the small modules
every room may use (:mod:`study.errors`, :mod:`study.quantities`, :mod:`study.kernels`,
:mod:`study.lazy`, :mod:`study.plugins`, :mod:`study.contract_check`).
"""
__version__ = "0.1.0"

__all__ = ["__version__"]
