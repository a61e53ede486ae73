"""Participants replayed from logs: the motions and forces real people made, against any
controller.

A logged participant is one logged person (:class:`~study.people_logs.trials.LoggedPerson`) whose
trials are replayed in their logged order: planned trial ``k`` of the session replays the
person's ``k``-th usable logged trial (cycling when the plan is longer than the log). Its motor
side is the log laid onto the task (:func:`~study.people_logs.replay.lay_onto`), in one of two modes:
* ``position`` (an active user): the hand is the task's impedance model, and its equilibrium
  point is the motor command rebuilt from the logged motion and, where logged, force
  (:func:`~study.people_logs.equilibrium.equilibrium_path`): against the logged device and controller
  the replayed handle follows the logged one; against another controller the same command meets
  other forces. A log without force is taken as the person's unperturbed movement: the
  equilibrium point follows it.
* ``force`` (a passive user, as in 001's transparency tests): the logged hand force is applied
  to the handle and the hand has no impedance of its own (it is inside the logged force).

Its answering side is a participant of the protocol's rating model (``participants.model``),
drawn from the population with the generator the synthetic participant of that index would
have had; it answers from the replayed trial's physics. With ``ratings: log`` the answers are
the logged ones instead, which the loader allows only when every logged trial is of the planned
condition. Hand impedance for the position mode: the log's (this platform's recordings store
their participant's traits), else the rating model's draw.

Each task whose participant moves a handle has its own logged model (its motor interface is the
task's), registered like the synthetic ones as ``logged`` for that task.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from study.environments.pick_place_config import (PLANE_NORMAL, SCENE_X_AXIS, SCENE_Y_AXIS,
                                                  scene_path)
from study.participants.contract import Question
from study.people_logs.config import LoggedParticipants
from study.people_logs.equilibrium import equilibrium_path, impedance_drive
from study.people_logs.replay import Replay, TaskFrame, lay_onto, settled_movement_time
from study.people_logs.trials import LoggedPerson, LoggedTrial

__all__ = ["LoggedParticipant", "LoggedReacher", "LoggedCarrier", "LoggedPath",
           "HAND_TRAITS"]

HAND_TRAITS = ("hand_mass", "hand_damping", "hand_stiffness")
"""The traits of the hand's impedance (kg, N s/m, N/m)."""


@dataclass(frozen=True)
class LoggedParticipant:
    """A logged person with a rating model's participant (see the module's docstring).

    Attributes
    ----------
    person : LoggedPerson
        The log.
    config : LoggedParticipants
        The protocol's ``participants.logged``.
    rater : object
        The rating model's participant (answers, and the impedance where the log has none).
    ratings_from_log : bool
        Whether the answers are the logged ones.
    traits : dict
        The rater's traits with the hand's impedance of the replay.
    biases : dict
        The rater's response biases.
    index : int
        The logged trial this instance replays (0-based; see :meth:`for_trial`).
    """

    person: LoggedPerson
    config: LoggedParticipants
    rater: Any
    ratings_from_log: bool
    traits: Mapping[str, float]
    biases: Mapping[str, float]
    index: int = 0

    kind: ClassVar[str] = "logged"
    task: ClassVar[str] = ""
    """The task whose motor interface the class implements."""
    modes: ClassVar[tuple[str, ...]] = ("position",)
    """The modes its task's loop can drive."""

    @classmethod
    def frame_of(cls, params: Any) -> TaskFrame:
        """The geometry a trial of ``params`` (the task's parameters) lays a log onto."""
        raise NotImplementedError

    @classmethod
    def trial_length_s(cls, params: Any, replay: Replay) -> float:
        """How long a trial of ``params`` replaying ``replay`` lasts, s: movement and hold, at
        most the time limit, in whole controller periods (as the task's loop counts them)."""
        period = 1.0 / params.controller.rate_hz
        length = min(settled_movement_time(replay) + params.task.hold_s, params.task.time_limit_s)
        return round(length / period) * period

    @classmethod
    def from_log(cls, person: LoggedPerson, config: LoggedParticipants, rater: Any,
                 ratings_from_log: bool) -> "LoggedParticipant":
        """The logged participant of ``person``, answering through ``rater``."""
        traits = dict(rater.traits)
        if config.mode == "force":
            traits.update({name: 0.0 for name in HAND_TRAITS})
        else:  # the log's impedance where it records one (a force-driven run records 0)
            traits.update({k: float(v) for k, v in person.traits.items()
                           if k in HAND_TRAITS and float(v) > 0.0})
        return cls(person, config, rater, ratings_from_log, traits, dict(rater.biases))

    # -- the participant contract ------------------------------------------------------------

    @property
    def features(self) -> tuple[str, ...]:
        """What a question may ask about: the rating model's features."""
        return tuple(self.rater.features)

    @property
    def population(self) -> Mapping[str, Any]:
        """The rating model's default population."""
        return self.rater.population

    def for_trial(self, trial: int) -> "LoggedParticipant":
        """The participant as they perform planned trial ``trial`` (1-based): the logged trial
        it replays."""
        return replace(self, index=(trial - 1) % len(self.person.trials))

    @property
    def logged_trial(self) -> LoggedTrial:
        """The logged trial this instance replays."""
        return self.person.trials[self.index]

    @property
    def where(self) -> str:
        """Names the logged trial in messages: file and trial."""
        t = self.logged_trial
        return f"{t.source}: trial {t.trial}"

    def rate(self, measures: Mapping[str, float], questions: Sequence[Question],
             rng: np.random.Generator, **options: Any) -> dict[str, int | None]:
        """The logged answers (``ratings_from_log``), else the rater's from ``measures``."""
        if self.ratings_from_log:
            logged = self.logged_trial.ratings
            return {q.name: logged.get(q.name) for q in questions}
        return self.rater.rate(measures, list(questions), rng, **options)

    def rate_many(self, question: Question, measures: Mapping[str, np.ndarray],
                  traits: Mapping[str, ArrayLike], bias: ArrayLike,
                  rng: np.random.Generator) -> np.ndarray:
        """The rater's model for many trials (a digital twin redraws model answers only)."""
        return self.rater.rate_many(question, measures, traits, bias, rng)

    def replay(self, frame: TaskFrame) -> Replay:
        """The logged trial laid onto ``frame``."""
        return lay_onto(self.logged_trial, frame, self.config.mapping, self.where)

    def metadata(self) -> dict[str, str]:
        """What a session's recording says about this participant."""
        return {"participant_kind": "logged", "logged.person": self.person.name,
                "logged.sources": " ".join(self.person.sources), "logged.mode": self.config.mode,
                "logged.ratings": "log" if self.ratings_from_log else "model"}


# -- wall reach -------------------------------------------------------------------------------


@dataclass(frozen=True)
class LoggedReacher(LoggedParticipant):
    """A logged participant of the wall-reach task (1-DOF): the logged motion along the device's
    travel."""

    task: ClassVar[str] = "wall_reach"
    modes: ClassVar[tuple[str, ...]] = ("position", "force")

    @staticmethod
    def _frame(start_m: float, target_m: float) -> TaskFrame:
        return TaskFrame("wall_reach", 1, float(target_m - start_m), None, np.eye(1))

    @classmethod
    def frame_of(cls, params: Any) -> TaskFrame:
        return cls._frame(params.task.start, params.task.target)

    def reach(self, t_s: np.ndarray, start_m: float, target_m: float,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
        """The hand's equilibrium point at each time in ``t_s`` (uniform, from 0) and the
        movement time, s, as the synthetic reach gives them
        (:meth:`~study.participants.synthetic.SyntheticParticipant.reach`); ``rng`` is not
        drawn from."""
        replay = self.replay(self._frame(start_m, target_m))
        disp, vel, _ = replay.motion(t_s)
        x = start_m + disp[:, 0]
        v = vel[:, 0]
        if self.config.mode == "position" and replay.force_n is not None:
            period = float(t_s[1] - t_s[0])
            m, b, k = (float(self.traits[name]) for name in HAND_TRAITS)
            # the wall task's hand: F = K (x_eq - x) + B (v_eq - v) - m_h a, no feedforward
            drive = impedance_drive(period, x[:, None], v[:, None], replay.force(t_s), m, b, k)
            x_eq, v_eq, _ = equilibrium_path(period, drive, 0.0, b, k, start=np.array([x[0]]))
            return x_eq[:, 0], v_eq[:, 0], settled_movement_time(replay)
        return x, v, settled_movement_time(replay)

    def handle_track(self, samples: Mapping[str, np.ndarray]) -> tuple[tuple[str, ...], np.ndarray]:
        """The handle's recorded displacement from its start in the task's coordinates
        (samples x 1) and the coordinate's name, from a trial's recorded samples."""
        x = np.asarray(samples["position_m"], dtype=float)
        return ("x",), (x - x[0])[:, None]

    def pushes(self, t_s: np.ndarray, start_m: float, target_m: float) -> np.ndarray | None:
        """The hand's force at each time in ``t_s`` beyond its impedance, N, the log laid onto
        the reach from ``start_m`` to ``target_m`` as :meth:`reach` lays it: the logged force
        in ``force`` mode, else None."""
        if self.config.mode != "force":
            return None
        return self.replay(self._frame(start_m, target_m)).force(t_s)[:, 0]


# -- pick and place ---------------------------------------------------------------------------


@dataclass(frozen=True)
class LoggedPath:
    """A replayed transfer in the vertical plane of the task, in the interface of
    :class:`~study.participants.carrier.ViaPointReach` (scene ``x`` along, ``y`` up, m): the
    hand's equilibrium point, tabulated on a uniform time base and linearly interpolated."""

    start: tuple[float, float]
    end: tuple[float, float]
    duration: float
    """Movement time, s."""
    time_s: np.ndarray = field(repr=False)
    table: np.ndarray = field(repr=False)
    """Per time: x, y, vx, vy, ax, ay."""
    force: np.ndarray | None = field(default=None, repr=False)
    """A force-driven hand's force per time, world, N (times x 3); None otherwise."""

    def pushes(self, t_s: ArrayLike) -> np.ndarray | None:
        """The force the hand adds beyond its impedance at many times, world, N (times x 3):
        the logged force of a force-driven hand, held from each tabulated time to the next
        (as the log's period means are held), else None."""
        if self.force is None:
            return None
        t = np.asarray(t_s, dtype=float).ravel()
        k = np.clip(np.searchsorted(self.time_s, t + 1e-9, side="right") - 1, 0,
                    self.time_s.size - 1)
        return self.force[k]

    def held(self, t_s: ArrayLike) -> np.ndarray:
        """Fraction of the expected object's weight the feedforward holds at many times: all of
        it throughout. The log already shows how the person set the object down: a
        position-driven hand's equilibrium is rebuilt against the full weight, so its own
        release is in the path, and a force-driven hand carries no expected load."""
        return np.ones(np.asarray(t_s, dtype=float).shape)

    def sample(self, t_s: ArrayLike) -> np.ndarray:
        """The path at many times, shape ``(len(t_s), 6)`` (held at its ends)."""
        t = np.asarray(t_s, dtype=float).ravel()
        return np.column_stack([np.interp(t, self.time_s, self.table[:, c]) for c in range(6)])

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:
        """Position, velocity and acceleration at time ``t``."""
        return tuple(float(v) for v in self.sample([t])[0])  # type: ignore[return-value]


_TABLE_PERIOD_S = 1e-3  # the replayed path is tabulated at 1 kHz (finer than any log here)


@dataclass(frozen=True)
class LoggedCarrier(LoggedParticipant):
    """A logged participant of the pick-and-place task: the logged movement laid onto the
    transfer from the start target over the cylinder to the end target."""

    task: ClassVar[str] = "pick_and_place"
    modes: ClassVar[tuple[str, ...]] = ("position", "force")

    @property
    def carries_load(self) -> bool:
        """Whether the hand's feedforward carries the expected object (the carrier's internal
        model): yes, except for a force-driven hand, whose force is the log's."""
        return self.config.mode != "force"

    @staticmethod
    def _frame(start: tuple[float, float], via: tuple[float, float],
               end: tuple[float, float]) -> TaskFrame:
        axes = np.array([SCENE_X_AXIS, SCENE_Y_AXIS, PLANE_NORMAL], dtype=float)
        return TaskFrame("pick_and_place", 3, float(end[0] - start[0]),
                         float(via[1] - start[1]), axes)

    @classmethod
    def frame_of(cls, params: Any) -> TaskFrame:
        return cls._frame(*scene_path(params.environment, params.task))

    def handle_track(self, samples: Mapping[str, np.ndarray]) -> tuple[tuple[str, ...], np.ndarray]:
        """The handle's recorded displacement from its start along the transfer and up (scene,
        samples x 2), from a trial's recorded samples."""

        handle = np.column_stack([np.asarray(samples[f"handle_{a}_m"], dtype=float)
                                  for a in "xyz"])
        axes = np.array([SCENE_X_AXIS, SCENE_Y_AXIS], dtype=float)
        return ("along", "up"), (handle - handle[0]) @ axes.T

    def reach(self, start: tuple[float, float], via: tuple[float, float],
              end: tuple[float, float], rng: np.random.Generator,
              movement_time_range: tuple[float, float] = (0.0, math.inf), *,
              object_mass: float = 0.0, gravity: float = 9.81, substeps: int = 1) -> LoggedPath:
        """This trial's replayed transfer (scene, m), in the interface of
        :meth:`~study.participants.carrier.CarrierParticipant.reach`; ``rng`` is not drawn
        from, and the logged pace is kept (``movement_time_range`` does not clip it)."""
        replay = self.replay(self._frame(start, via, end))
        stop = max(replay.end_s, settled_movement_time(replay)) + 0.5
        t = np.arange(0.0, stop + _TABLE_PERIOD_S, _TABLE_PERIOD_S)
        disp, vel, acc = (a[:, :2] for a in replay.motion(t))
        if self.config.mode == "position" and replay.force_n is not None:
            m_h, b, k = (float(self.traits[name]) for name in HAND_TRAITS)
            # the carrier's hand: F = K (x_eq - x) + B (v_eq - v) + (m_h + m) a_eq
            # + (m + m_h) g up - m_h g up - m_h a, its feedforward carrying the expected object
            drive = impedance_drive(_TABLE_PERIOD_S, disp, vel, replay.force(t, hold=True)[:, :2],
                                    m_h, b, k, substeps=substeps)
            drive[:, 1] -= object_mass * gravity
            disp, vel, acc = equilibrium_path(_TABLE_PERIOD_S, drive, m_h + object_mass, b, k)
        table = np.column_stack([start[0] + disp[:, 0], start[1] + disp[:, 1], vel, acc])
        force = None
        if self.config.mode == "force":
            world = np.array([SCENE_X_AXIS, SCENE_Y_AXIS, PLANE_NORMAL], dtype=float)
            force = replay.force(t, hold=True) @ world  # along, up, normal -> world
        return LoggedPath((float(start[0]), float(start[1])), (float(end[0]), float(end[1])),
                          settled_movement_time(replay), t, table, force)
