"""Shape handling shared by the stages: one configuration or a batch of them, one row per trial
(part of the stage contract, :mod:`study.control.contract`: a lab's stage uses them as the
built-in ones do)."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel

__all__ = ["BatchedStage", "as_batch", "same_structure", "trial_column", "trial_rows", "trial_vectors"]

def as_batch(configs: Any) -> tuple[list[Any], bool]:
    """``(configs as a list, single?)``: one configuration is a batch of one whose arrays the
    caller sees without the batch axis."""
    if isinstance(configs, BaseModel):
        return [configs], True
    configs = list(configs)
    if not configs:
        raise ValueError("a batch needs at least one configuration")
    return configs, False


def same_structure(configs: list[Any]) -> None:
    """Require the fields that shape a stage's computation (its registry record's
    ``shaping_fields``) to agree across a batch."""
    from study.control.registry import stage_spec

    for name in stage_spec(configs[0].stage).shaping_fields:
        values = {repr(getattr(c, name)) for c in configs}
        if len(values) > 1:
            raise ValueError(f"{configs[0].stage}: a batch of trials needs the same {name} in "
                             f"every trial, found {sorted(values)}")


def trial_column(values: Any) -> np.ndarray:
    """Per-trial parameters as an (N, 1) column that broadcasts over a trial's axes."""
    return np.asarray(values, dtype=float).reshape(-1, 1)


def trial_vectors(values: Any, n: int) -> np.ndarray:
    """An (N, n) float array from one vector (N = 1) or a batch of them."""
    return np.asarray(values, dtype=float).reshape(-1, n)


def trial_rows(values: Any, trials: int) -> np.ndarray:
    """Vectors (one for every trial, or one per trial) as a (trials, 3) array (a read-only
    broadcast view); other shapes are refused."""
    return np.broadcast_to(trial_vectors(values, 3), (trials, 3))


class BatchedStage:
    """Common shape handling: arrays are (N, ...) inside; a stage built from one configuration
    (``single``) takes and returns them without the batch axis."""

    _single: bool

    def _view(self, values: np.ndarray) -> np.ndarray:
        return values[0] if self._single else values


# -- the per-tick workspace ------------------------------------------------------------------
