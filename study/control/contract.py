"""The contract of a controller stage: its configuration, its construction and its tick.

A stage is one element of a protocol's ``controller.chain``. It plugs in through a
:class:`StageSpec` in the stage registry (:mod:`study.control.registry`): a configuration model
(what the protocol writes; a pydantic model whose ``stage`` field is a ``Literal`` of the stage's
name, so the chain tells stages apart by it) and the class that runs it. The class is named by
an import string and imported only when a chain is built, so that validating a protocol never
loads the physics stack.

Each tick the chain evaluates the handle's kinematics once and runs its stages in order on the
tick's workspace (:class:`~study.control.tick.Tick`): ``tick.tau`` (joint torques of model
terms, N m, one row per trial) and ``tick.f`` (the force on the handle at the port between the
virtual environment and the device, N, world axes) are the accumulators a stage adds to or
changes; ``tick.q``, ``tick.qd`` (measured joint state), ``tick.x_h``, ``tick.v_h`` (handle
position and velocity), ``tick.jac`` (handle Jacobian) and ``tick.x_o``, ``tick.v_o`` (the
virtual object's grasp point, when ``tick.has_object``) are what it reads, with, in a task that
has a handle force sensor (``tick.has_sensor``), ``tick.f_sensor`` (the force the handle exerts
on the hand, N, world axes) and ``tick.tau_applied`` (the motor torques of the last period, N m). After the last stage
the chain sends ``tau + J^T (f + guide)``, saturated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, Protocol, get_args, get_origin, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict

__all__ = ["Stage", "StageConfig", "StageContext", "StageSpec", "stage_declaration_problems"]


class StageConfig(BaseModel):
    """Base of a stage's configuration: frozen, unknown keys refused.

    A subclass declares ``stage: Literal["its_name"] = Field("its_name", ...)`` and its
    parameters with units in their descriptions; every field is a parameter a factor can bind
    (``controller.chain[i].field``).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    needs_force_sensor: ClassVar[bool] = False
    """Whether the stage reads the handle's force sensor (``tick.f_sensor``, with the torque
    applied over the last period, ``tick.tau_applied``): only a task whose
    :attr:`~study.tasks.contract.TaskSpec.force_sensor` is set passes them to the chain."""

    def frequencies_hz(self) -> dict[str, float]:
        """Frequencies the stage's discrete-time computation must resolve, field -> Hz (cut-offs,
        natural frequencies): the chain refuses a rate whose half is below one of them. None by
        default; a stage with a filter or a tuned dynamics overrides it."""
        return {}

    def rendered_impedance(self, object_mass_kg: float) -> tuple[float, float] | None:
        """The stiffness (N/m) and damping (N s/m) the stage renders at the handle against a
        held virtual object of ``object_mass_kg`` (a coupling's spring and damper), for the
        passivity prediction of ``study plan --stability``; None (the default) for a stage
        that renders no impedance of its own."""
        return None

    def check_device(self, device: Any) -> None:
        """Refuse a device the stage cannot run on, before any trial runs (a task's parameters
        call it with their device's configuration). Accepts any device by default.

        Raises
        ------
        study.quantities.KeyProblem
            Naming the stage's key that does not fit (``mu``) relative to the stage.
        """


@dataclass
class StageContext:
    """What a chain gives a stage it builds (the same object for every stage of the chain).

    Attributes
    ----------
    model : object
        The chain's device-model workspace (:class:`~study.control.tick._Model`): the Pinocchio
        model and batched inverse dynamics, ``n`` device joints.
    tick : object
        The chain's tick workspace (:class:`~study.control.tick.Tick`).
    period_s : float
        Controller period T, s.
    trials : int
        Trials in the batch.
    object_mass_kg : float, sequence of float or None
        Mass of the virtual object (per trial, or one for all), kg.
    coupling_stiffness : numpy.ndarray
        Total stiffness of the coupling stages built so far (earlier in the chain), N/m per
        trial.
    """

    model: Any
    tick: Any
    period_s: float
    trials: int
    object_mass_kg: Any = None
    coupling_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(1))

    @property
    def channels(self) -> int:
        """Command channels a filter sees: the joints' torques, then the port force's 3 axes."""
        return int(self.model.n) + 3


@runtime_checkable
class Stage(Protocol):
    """A built stage (structural type).

    Optional members the chain looks for: ``coupling_stiffness_n_per_m`` (N/m per trial: the
    stage couples the handle to the virtual object, which the chain then requires), ``deliver(tick)``
    (called after the command is saturated, with the port force as delivered) and
    ``observes_coupling`` (True: the stage's port force acts inside the coupling, so the object
    feels it too).
    """

    def reset(self) -> None:
        """Forget the stage's state (filters, estimates, observers)."""

    def apply(self, tick: Any) -> None:
        """Add this tick's contribution to the tick's accumulators, in place."""


@dataclass(frozen=True)
class StageSpec:
    """A stage kind in the registry.

    Attributes
    ----------
    name : str
        The ``stage`` key a protocol writes.
    config : type
        Its configuration model (a :class:`StageConfig` with ``stage: Literal[name]``).
    implementation : str
        ``"module:Class"`` of the stage; ``Class.build(configs, context)`` makes one for a
        batch of configurations (one per trial) and a :class:`StageContext`.
    shaping_fields : tuple of str
        Fields that shape the computation (not mere parameters): a batch's trials must agree on
        them.
    description : str
        One line for listings.
    """

    name: str
    config: type[BaseModel]
    implementation: str
    shaping_fields: tuple[str, ...] = ()
    description: str = ""


def stage_declaration_problems(spec: Any) -> list[str]:
    """What is wrong with a stage's record as declared (no import, no run): the registry refuses
    a plug-in with any of these problems."""
    if not isinstance(spec, StageSpec):
        return [f"a stage's record is a StageSpec, found {type(spec).__name__}"]
    if not (isinstance(spec.config, type) and issubclass(spec.config, BaseModel)):
        return ["config is not a pydantic model"]
    problems: list[str] = []
    field = spec.config.model_fields.get("stage")
    if (field is None or field.default != spec.name or get_origin(field.annotation) is not Literal
            or get_args(field.annotation) != (spec.name,)):
        problems.append(f"config has no field stage: Literal[{spec.name!r}] defaulting to "
                        f"{spec.name!r} (the chain tells stages apart by it)")
    missing = [f for f in spec.shaping_fields if f not in spec.config.model_fields]
    if missing:
        problems.append(f"shaping_fields {missing} are not fields of its config")
    if not isinstance(spec.implementation, str) or ":" not in spec.implementation:
        problems.append(f"implementation is not an import string 'module:Class', found "
                        f"{spec.implementation!r}")
    return problems
