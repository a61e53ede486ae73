"""The checker of the controller-stage contract (see :mod:`study.tasks.check`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel

from study.contract_check import ContractError, fail
from study.control.chain_config import ControllerChainConfig
from study.control.contract import StageSpec, stage_declaration_problems
from study.devices.models import shipped_models_dir
from study.errors import StudyError
from study.plugins import resolve

__all__ = ["ContractError", "check_stage", "stage_declaration_problems"]


def check_stage(spec: Any, *, config: BaseModel | None = None,
                device: str = "virtuose_6d_positioning", ticks: int = 20) -> list[str]:
    """Check a controller stage's record and run it in a chain on a shipped arm for a few ticks,
    twice with a reset between (the second run must repeat the first, bit for bit).

    Parameters
    ----------
    spec : StageSpec
        The stage's registry record.
    config : pydantic.BaseModel, optional
        A configuration to run (default: ``spec.config()``, if every field has a default).
    device : str
        Shipped arm model it runs on.
    ticks : int
        Controller ticks per run.

    Raises
    ------
    ContractError
        Listing every problem.
    """
    what = f"stage {getattr(spec, 'name', spec)!r}"
    problems = stage_declaration_problems(spec)
    if not isinstance(spec, StageSpec) or not isinstance(spec.config, type):
        fail(what, problems)
    try:
        stage_class = resolve(spec.implementation)
        if not callable(getattr(stage_class, "build", None)):
            problems.append(f"{spec.implementation} has no build(configs, context)")
    except StudyError as exc:
        problems.append(str(exc))
    from study.control.registry import stage_specs

    if not problems and stage_specs().get(spec.name) is not spec:
        problems.append(f"it is not the record registered as {spec.name!r} (a chain builds its "
                        "stages from the registry: check the registered record)")
    fail(what, problems)
    if config is None:
        try:
            config = spec.config()
        except Exception:  # noqa: BLE001 - a config with required fields needs an example
            return ["declarations", "imports"]
    from study.control.chain import ControllerChain
    from study.devices.arm import ArmDevice

    arm = ArmDevice.from_file(shipped_models_dir() / f"{device}.yaml", 50.0)
    chain_config = ControllerChainConfig(chain=(config,))

    chain = ControllerChain(chain_config, arm, object_mass_kg=0.5)

    sensor = {}
    if getattr(config, "needs_force_sensor", False):  # a sensor reading and the last command
        sensor = {"sensed_force": np.array([0.1, -0.2, 0.3]),
                  "applied_torque": np.zeros(arm.n)}

    def run() -> list[np.ndarray]:
        chain.reset()
        if sensor:
            sensor["applied_torque"] = np.zeros(arm.n)
        q = np.asarray(arm.config.home, dtype=float)
        out = []
        for k in range(ticks):
            qd = np.full_like(q, 0.1 * math.sin(k / 5.0))
            x = chain.output.handle_position if k else np.zeros(3)
            result = (chain.compute(q, qd, x + 0.001, np.zeros(3), **sensor)
                      if chain.needs_object else chain.compute(q, qd, **sensor))
            if sensor:
                sensor["applied_torque"] = result.tau.copy()
            out.append(result.tau.copy())
        return out

    first, second = run(), run()
    if not all(np.all(np.isfinite(t)) for t in first):
        problems.append("the command is not finite")
    if not all(np.array_equal(a, b) for a, b in zip(first, second)):
        problems.append("two runs differ (a stage's state must be reset by reset())")
    fail(what, problems)
    return ["declarations", "imports", "ticks", "determinism"]
