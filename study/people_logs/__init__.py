"""Readers of people's logs: recordings and CSV exports of real participants' sessions
(:mod:`~study.people_logs.read`), their mapping onto a task (:mod:`~study.people_logs.config`,
:mod:`~study.people_logs.replay`), the signal processing that finds their movements
(:mod:`~study.people_logs.signal`, :mod:`~study.people_logs.equilibrium`) and the trials they
hold (:mod:`~study.people_logs.trials`). The participant models that replay or fit them build on
these; the workflows that run studies from them live in :mod:`study.run`."""

__all__: list[str] = []  # (each module is imported by its own name: the package face stays light)
