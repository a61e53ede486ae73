"""The run: a protocol's plan worked through into a run folder, and the workflows built on runs.

:mod:`~study.run.runner` works through a plan (locking, resuming, parallel participants),
:mod:`~study.run.session` simulates one participant's session, :mod:`~study.run.folder` owns a
run folder's layout and files, :mod:`~study.run.analysis` runs the protocol's analysis on a run,
:mod:`~study.run.twin` is the digital twin behind ``study power --protocol``,
:mod:`~study.parallel` the process pools. The workflows that run whole studies from people's
logs: :mod:`~study.run.fit` (a population fitted to logs), :mod:`~study.run.recover` (parameter
recovery) and :mod:`~study.run.compare` (a run beside the logs it replayed).
"""

__all__: list[str] = []  # (each module is imported by its own name: the package face stays light)
