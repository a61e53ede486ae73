"""A transparency run's recordings read back: each chirp's samples with its condition's
parameters and arm, and the condition the others are compared with."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from study.run.recorded import RecordedTrial

__all__ = ["chirp_samples", "reference_condition"]


def reference_condition(spec: Any, trials: Any) -> str:
    """The condition the report compares the others with, given the run's protocol spec and its
    ``trials.csv`` (a DataFrame): the one of the first level of the protocol's first factor
    (``none`` in ``protocols/transparency.yaml``), else the first condition of ``trials.csv``."""
    conditions = list(dict.fromkeys(trials["condition"]))
    first_factor = next(iter(spec.factors), None)
    if first_factor is not None and first_factor in trials:
        first_level = next(iter(spec.factors[first_factor].levels))
        column = trials[first_factor]
        if (column == first_level).any():
            return str(trials.loc[column == first_level, "condition"].iloc[0])
    return conditions[0]


def chirp_samples(folder: Path, trials: Sequence[RecordedTrial]
                  ) -> Iterator[tuple[RecordedTrial, dict[str, np.ndarray], Any, Any]]:
    """Each recorded trial of a transparency run with its samples (field -> array), its
    condition's trial parameters and the simulated arm."""
    from study.devices.arm import ArmDevice
    from study.recording import read_topics
    from study.run.folder import load_run_protocol

    if not trials:
        return
    protocol = load_run_protocol(folder)
    devices: dict[str, tuple[Any, Any]] = {}
    for t in trials:
        if t.condition not in devices:
            condition = next(c for c in protocol.conditions if c.name == t.condition)
            params = protocol.trial_params(condition)
            devices[t.condition] = (params, ArmDevice(params.device, None))
        params, device = devices[t.condition]
        frames = read_topics(t.recording, topics=[protocol.task.state_topic])
        state = frames[protocol.task.state_topic]
        rows = state[state["trial"] == t.trial]
        yield t, {c: rows[c].to_numpy(dtype=float) for c in rows.columns}, params, device
