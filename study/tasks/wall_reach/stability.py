"""The predicted passivity of a wall-reach trial's environment (``study plan --stability``)."""

from __future__ import annotations

from study.plugins import resolve
from study.stability import passivity_margin
from study.tasks.wall_reach.params import TrialParams

__all__ = ["margins"]


def margins(params: TrialParams, hand_damping: float = 0.0) -> dict[str, float]:
    """Colgate's margin of each impedance the environment renders, N s/m (``{"wall": margin}``
    for the wall; one per regime, ``{"A": ..., "B": ...}``, for 002's switched environments),
    with ``hand_damping`` (N s/m) added to the device's when a hand holds the handle. The
    impedances come from the environment's registry record
    (:mod:`study.environments.impedances`); an environment that declares none predicts none.
    """
    from study.environments.registry import environment_spec

    spec = environment_spec(params.environment.type)
    if spec.impedances is None:
        return {}
    T = params.controller.period_s
    rendered = resolve(spec.impedances)(params.environment, T)
    b = params.device.damping + hand_damping
    return {label: passivity_margin(b, T, h) for label, h in rendered.items()}
