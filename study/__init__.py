"""Pilot within-subject haptics user studies in simulation.

Subpackages: :mod:`study.protocol` (YAML condition tables and plans), :mod:`study.devices`,
:mod:`study.environments` and :mod:`study.control` (what a trial simulates),
:mod:`study.tasks` (each task's parameters and loop), :mod:`study.participants` (who performs
and answers), :mod:`study.recording` (MCAP), :mod:`study.stats` (pure statistics),
:mod:`study.reports` and :mod:`study.studies` (study reports); :mod:`study.runner` works
through a plan, :mod:`study.run_folder` owns the run folder's layout and :mod:`study.cli` is
the ``study`` command. Plug-ins enter through :mod:`study.plugins`.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
