"""The checker of the environment contract (:mod:`study.environments.contract`), as
:func:`study.tasks.check.check_task` is the task's: :func:`check_environment` takes a registry
record and a configuration and exercises it: what it declares, and a short approach into the
environment and back, done twice from a reset, which must give the same forces, fields and
measures, all finite, a force that never pulls the handle inwards from outside, and the fields
and measures it declares.

    from study.environments.check import check_environment
    check_environment(MY_ENVIRONMENT, config=my_config)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel

from study.contract_check import ContractError, fail, resolved, same
from study.environments.contract import EnvironmentSpec, environment_declaration_problems

__all__ = ["ContractError", "check_environment"]

_PERIOD_S = 1e-3
_TICKS = 400


def _approach(position: float) -> tuple[np.ndarray, np.ndarray]:
    """A handle that comes from 5 cm before ``position`` (m), goes 1 cm past it and returns,
    sampled at 1 kHz: positions (m) and velocities (m/s)."""
    t = np.arange(_TICKS) * _PERIOD_S
    x = position - 0.05 + 0.06 * np.sin(math.pi * t / (_TICKS * _PERIOD_S))
    return x, np.gradient(x, _PERIOD_S)


def _trial(spec: EnvironmentSpec, config: BaseModel, x: np.ndarray, v: np.ndarray
           ) -> tuple[list[float], list[dict[str, float]], dict[str, float]]:
    environment = spec.build(config, _PERIOD_S)
    environment.reset(float(x[0]))
    forces, fields = [], []
    for xk, vk in zip(x.tolist(), v.tolist()):
        forces.append(float(environment.force(xk, vk)))
        fields.append(dict(environment.sample_values()))
    return forces, fields, dict(environment.measures())


def check_environment(spec: Any, *, config: BaseModel | None = None) -> list[str]:
    """Check an environment's record and render a short approach twice.

    Parameters
    ----------
    spec : EnvironmentSpec
        The registry record.
    config : pydantic.BaseModel, optional
        A configuration of it (a protocol's ``environment`` section); by default its model's
        defaults with ``type`` set.

    Returns
    -------
    list of str
        The names of the checks that passed.

    Raises
    ------
    ContractError
        Listing every problem found.
    """
    what = f"environment {getattr(spec, 'name', spec)!r}"
    problems = environment_declaration_problems(spec)
    fail(what, problems)
    resolved(spec.implementation, problems)
    if config is None:
        try:
            config = spec.config.model_validate({"type": spec.name})
        except Exception as exc:  # a model with required fields: the caller passes a config
            problems.append(f"its config has no defaults to check it with ({exc}); pass config=")
    fail(what, problems)
    position = float(getattr(config, "position", 0.0))
    x, v = _approach(position)
    try:
        first = _trial(spec, config, x, v)
        second = _trial(spec, config, x, v)
    except Exception as exc:  # a plug-in's failure is its own, named with it
        fail(what, [f"rendering an approach raised {type(exc).__name__}: {exc}"])
    forces, fields, measures = first
    if not all(math.isfinite(f) for f in forces):
        problems.append("a force is not finite")
    outside = [f for f, xk in zip(forces, x) if xk < position - 1e-6 and f > 1e-9]
    if outside:
        problems.append(f"it pulls the handle inwards from outside ({outside[0]:.3g} N)")
    declared = [name for name, _ in spec.state_fields]
    if any(sorted(f) != sorted(declared) for f in fields):
        problems.append(f"sample_values() keys differ from its state_fields {declared}")
    if sorted(measures) != sorted(spec.measures):
        problems.append(f"measures() keys {sorted(measures)} differ from its measures "
                        f"{list(spec.measures)}")
    if not same(first, second):
        problems.append("the same approach from a reset gave other forces, fields or measures")
    fail(what, problems)
    return ["declarations", "imports", "approach", "determinism"]
