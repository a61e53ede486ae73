"""One trial of the pick-and-place task of the friction-compensation study, real or virtual.

The protocol of ``004_c3ba82d0c61c859a.txt`` (Sect. 3.2, Fig. 7, Tables 1 and 2): a 0.47 kg
object is carried from one target to another over an 8 cm cylinder, for real (the real object,
held by a replica of the device's handle) before every virtual trial (the virtual object,
through a Haption Virtuose whose friction is compensated with ``mu`` per axis, Eq. 4), and after
each virtual trial the participant rates its realism and the load it took compared with the real
one.

Virtual trial. Before the movement the participant grasps the handle, the arm at rest with the
handle at the object's grasp point: the controller runs on that state until its low-pass stages
have settled (10 time constants; the arm does not move, the passivity observer books nothing).
Then, each controller tick (rate ``controller.rate_hz``):

1. the arm's encoders are read and the velocity estimated (:meth:`~study.sim.arm.ArmBatch.sample`);
2. the controller chain (:class:`~study.sim.controllers.ControllerChain`: gravity compensation,
   model-based compensation, the object's PD coupling, passivity controller, low-pass) computes
   the joint torques from the measured state and the virtual object's grasp point at the start
   of the tick, with the virtual guide (:class:`~study.sim.controllers.HandleGuide`), a
   spring-damper along the normal of the plane of the transfer about the plane, on the measured
   handle state (004's device is free in 3-D and the participant keeps the motion in a vertical
   plane; here the scene is that plane, so the guide keeps the handle in it); the sum is
   saturated at the joints' torque limits;
3. the pick-and-place scene (:class:`~study.sim.pick_place.PickPlaceScene`) advances one tick
   with the coupling's force on the object (``force_object`` taken into the scene plane) held;
4. the arm advances one tick with the command held (zero-order hold), pushed by the
   participant's hand: at each of the device's ``substeps`` the hand's muscle force is computed
   from the arm's true state and the hand's equilibrium point at that time, then held over one
   fourth-order Runge-Kutta step of the arm (:meth:`~study.sim.arm.ArmBatch.step`).

The hand (:mod:`study.participants.carrier`) is a Cartesian mass-damper-spring about a moving
equilibrium point, with the feedforward force of the real object's dynamics. Its mass moves with
the handle, so it is simulated as part of the arm: a point mass at the handle frame added to the
simulated arm's Pinocchio model (the controller keeps its own, unchanged model of the arm). The
muscles push with ``K (x_eq - x) + B (v_eq - v) + (m_h + m) a_eq + (m_h + m) g`` (the hand's own
weight and the expected object's). The recorded hand force is the force of the hand on the
handle, the mean over the tick from the hand's momentum balance,
``muscle force - m_h g - m_h (v(k+1) - v(k)) / T``. (Treating the hand's inertial force
explicitly, from the last acceleration, would be unstable: the hand is heavier than the arm at
its handle.)

The equilibrium point is the planned path of the object's centre (minimum-jerk, start -> above
the cylinder -> end target, :class:`~study.participants.carrier.ViaPointReach`) carried by the
handle's offset from the object at the start: the grasp height above the object's centre plus
the static stretch of the coupling under the object's weight ``m g / K``, so that at the start
the handle holds the object, just lifted off the table, in equilibrium. The trial lasts the
movement time plus ``task.hold_s``, at most ``task.time_limit_s`` (status ``time_limit``). It
stops as ``unstable`` (no ratings) when the simulation diverges: a non-finite state, the handle
or the object faster than 5 m/s, or the handle farther than 0.6 m from its start.

Real trial. The participant carries the real object along a path drawn in the same way (the
same generator draws give the same path): no device, the hand's impedance and feedforward drive
the hand and the object, one rigid mass ``m_h + m`` in the plane (gravity acts on the object;
the hand's own weight is carried by the muscles in both settings and cancels). The integrator is
the classical fourth-order Runge-Kutta method at the controller rate with the equilibrium point
evaluated in continuous time; the recorded hand force is the mean force of the hand on the
object over each tick, ``m (v(k+1) - v(k)) / T + m g``. The feedforward is exact for the real
object, so the object follows the planned path. The handle fields hold the real handle's (the
object's grasp point); the device's fields are NaN.

Measures (:data:`FRICTION_MEASURES`). Table 2 of 004: ``dist_damping_*``, ``dist_inertia_*``,
``dist_object_*``, the mean over the trial of ``|F_HI,i - F_c,i|`` per world axis ``i`` between
the HI control effort ``F_HI`` (004's ``F*_v``, Fig. 8) and its damping compensation, inertia
compensation and force-on-the-virtual-object components (the ``force_damping``,
``force_inertia`` and ``force_coupling`` of :class:`~study.sim.controllers.ChainOutput`, before
the low-pass). ``F_HI`` (sample fields ``force_hi_*_n``) is the handle force of the command sent to
the arm (``force_command_*_n``, after saturation) less the arm's gravity compensation and the
guide: 004 does not count the arm's weight in its effort (the Z-axis distances of its Table 2,
about 4.6 N for the compensations and 0.6 N for the object, leave only the object's 4.6 N weight
in ``F*_v``), and its device needs no guide. Without a low-pass or saturation it is the sum of
the damping, inertia, object and passivity-controller forces. The participant's side:
``effort_n``, the mean magnitude of the hand force during the movement (the hold adds the same
static weight to both settings), ``peak_force_n``, and the force profile
:data:`~study.participants.carrier.PROFILE_MEASURES`, from which ``effort_ratio`` and
``profile_mismatch`` against the reference trial's measures are computed
(:func:`~study.participants.carrier.reference_features`). Device measures are NaN in real
trials, comparison measures without a reference.

Lockstep batches. The virtual trials of one participant are physically independent (each has
its own arm, object and planned path; the real trial before each only enters its ratings), and a
numpy or Pinocchio call costs about a microsecond whether it works on one trial or sixteen, so
:func:`run_pick_place_batch` steps them together: the arms are one
:class:`~study.sim.arm.ArmBatch` (batched forward dynamics), the chains one batch
:class:`~study.sim.controllers.ControllerChain` (each trial its own parameters), the objects share
one pymunk space in which they never touch, and the hands and the planned paths (computed for the
whole trial before it starts) are arrays. What stays per trial is the handle Jacobians. A trial
that ends (its ticks done, or unstable) is frozen while the others go on; its result is the one
it has alone (:func:`run_pick_place`, a batch of one), to rounding. Each tick's samples go into a
preallocated table (ticks x trials x fields), cut to each trial's length at the end.
``benchmarks/trial_loop.py`` measures the loop against the library calls it cannot avoid.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
    model_validator,
)

from study.participants.carrier import (
    PROFILE_BINS,
    PROFILE_MEASURES,
    CarrierParticipant,
    reference_features,
)
from study.participants.synthetic import Question
from study.sim.arm import DEVICE_MODEL_DIR, ArmBatch, ArmDevice, ArmDeviceConfig, load_arm_config
from study.sim.controllers import (
    ControllerChain,
    ControllerChainConfig,
    HandleGuide,
    chain_structure,
)
from study.sim.kernels import kernel
from study.sim.pick_place import (
    PLANE_NORMAL,
    SCENE_X_AXIS,
    SCENE_Y_AXIS,
    PickPlaceConfig,
    PickPlaceScene,
)
from study.sim.trial import TrialResult

__all__ = [
    "DEFAULT_CHAIN",
    "FRICTION_MEASURES",
    "FRICTION_STATE_FIELDS",
    "PAPER_CONDITIONS",
    "FrictionTrialParams",
    "PickPlaceTask",
    "default_params",
    "handle_start",
    "run_pick_place",
    "run_pick_place_batch",
]

_SPEED_LIMIT_M_S = 5.0  # far beyond a hand-held transfer (peak speed well under 1 m/s)
_TRAVEL_LIMIT_M = 0.6  # twice the transfer: a handle this far from its start has run away
_IK_TOLERANCE_M = 1e-12


class PickPlaceTask(BaseModel):
    """Carry the object from the start target over the cylinder to the end target, then hold."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: Literal["pick_and_place"] = Field(description="Task kind.")
    via_height: float = Field(0.04, gt=0, allow_inf_nan=False, description=(
        "Planned clearance of the object's bottom over the cylinder's top at the apex of the "
        "transfer, m (estimate: 004 gives none; the path's minimum-jerk shape leaves about 2 cm "
        "over the cylinder's edges)."))
    movement_time_range_s: tuple[float, float] = Field((0.8, 3.0), description=(
        "Shortest and longest movement time, s: the participant's pace is clipped to it "
        "(estimate: a comfortable transfer, neither hurried nor dawdling)."))
    hold_s: float = Field(0.5, ge=0, allow_inf_nan=False, description=(
        "Time the object is held on the end target after the movement, s."))
    time_limit_s: float = Field(5.0, gt=0, allow_inf_nan=False, description="Longest trial, s.")
    grasp_height: float = Field(0.01, allow_inf_nan=False, description=(
        "Height of the grasp point (the handle) above the object's centre, m (estimate: with "
        "the default table the handle then starts 1 cm from the device's home height, see "
        "study.sim.pick_place)."))
    plane_offset: float | None = Field(None, allow_inf_nan=False, description=(
        "Position of the transfer plane along its normal (world x), m; null: the handle's at "
        "the device's home posture."))
    guide_stiffness: float = Field(500.0, ge=0, allow_inf_nan=False, description=(
        "Stiffness of the virtual guide that holds the handle in the plane, N/m (estimate; "
        "K T / 2 = 0.25 N s/m at 1 kHz, far below the arm's and the hand's damping, Colgate's "
        "passivity bound)."))
    guide_damping: float = Field(5.0, ge=0, allow_inf_nan=False, description=(
        "Damping of the virtual guide, N s/m (estimate)."))

    @field_validator("movement_time_range_s")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        lo, hi = v
        if not (0.0 < lo <= hi and math.isfinite(hi)):
            raise ValueError(f"movement_time_range_s must be 0 < shortest <= longest, found "
                             f"{list(v)}")
        return v


class FrictionTrialParams(BaseModel):
    """Everything a trial of the friction study needs, after factor levels and overrides."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    device: ArmDeviceConfig
    controller: ControllerChainConfig
    environment: PickPlaceConfig
    task: PickPlaceTask

    @model_validator(mode="after")
    def _movement_fits_the_time_limit(self) -> FrictionTrialParams:
        if self.task.movement_time_range_s[0] > self.task.time_limit_s:
            raise ValueError(f"task.time_limit_s ({self.task.time_limit_s} s) is shorter than "
                             f"the shortest movement ({self.task.movement_time_range_s[0]} s)")
        return self

    @model_serializer(mode="wrap")
    def _sequences_as_lists(self, handler: SerializerFunctionWrapHandler) -> dict:
        """Dump sequences (the chain, mu, per-joint lists) as lists, as a protocol writes them,
        so that a factor path such as ``controller.chain[1].mu[0]`` indexes the dumped tree."""
        return _as_lists(handler(self))


def _as_lists(value):
    """``value`` with every tuple turned into a list, recursively."""
    if isinstance(value, dict):
        return {k: _as_lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_lists(v) for v in value]
    return value


DEFAULT_CHAIN: tuple[dict, ...] = (
    {"stage": "gravity_compensation"},
    {"stage": "model_based_compensation", "mu": [0.0, 0.0, 0.0], "space": "joint_at_handle"},
    {"stage": "pd_coupling", "natural_frequency_hz": 10.0, "damping_ratio": 0.7},
    {"stage": "passivity_controller"},
    {"stage": "low_pass", "cutoff_hz": 100.0},
)
"""Controller chain of 004 Sect. 3.1 (Figs. 3, 5, 6): the arm's weight compensated, Eq. 4 with
``mu`` per device axis in kg/s (``joint_at_handle``: 3 kg/s cancels the arm's modelled friction
at home, see ``device_models/virtuose_6d_positioning.yaml``), the mass-normalised PD coupling,
the passivity controller, and a low-pass on the sum (cut-off an estimate: 004 gives none). A
factor binds ``controller.chain[1].mu[i]``."""

PAPER_CONDITIONS: tuple[tuple[float, float, float], ...] = tuple(
    (3.0 * a, 3.0 * b, 3.0 * c) for a, b, c in
    ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1), (1, 1, 1)))
"""``mu`` (kg/s) of the eight conditions of 004 Table 1, in its order (mu_i = 3 kg/s)."""

_AXES = "xyz"
FRICTION_STATE_FIELDS: tuple[tuple[str, str], ...] = (
    *((f"handle_{a}_m", f"Handle position (true), world {a}, m") for a in _AXES),
    *((f"handle_v{a}_m_s", f"Handle velocity (true), world {a}, m/s") for a in _AXES),
    ("object_x_m", "Object centre, scene x (along the transfer), m"),
    ("object_y_m", "Object centre, scene y (up), m"),
    *((f"hand_target_{a}_m", f"Equilibrium point of the hand impedance, world {a}, m")
      for a in _AXES),
    *((f"hand_force_{a}_n", f"Force of the hand on the handle, mean over the tick, world {a}, N")
      for a in _AXES),
    *((f"force_hi_{a}_n",
       (f"F_HI, 004's HI control effort (Fig. 8, Table 2): the command's handle force less the "
        f"arm's gravity compensation and the guide, world {a}, N")) for a in _AXES),
    *((f"force_damping_{a}_n",
       f"Friction (damping) compensation, Eq. 4 mu term, at the handle, world {a}, N")
      for a in _AXES),
    *((f"force_inertia_{a}_n",
       f"Inertia compensation, Eq. 4 M qdd + C qd, at the handle, world {a}, N") for a in _AXES),
    *((f"force_coupling_{a}_n",
       (f"Force on the virtual object (004 Table 2) as rendered on the handle: the coupling's "
        f"force on the handle, world {a}, N")) for a in _AXES),
    *((f"force_passivity_{a}_n", f"Damping force of the passivity controller, world {a}, N")
      for a in _AXES),
    *((f"force_gravity_{a}_n", f"Gravity compensation of the arm at the handle, world {a}, N")
      for a in _AXES),
    *((f"force_guide_{a}_n", f"Virtual guide holding the handle in the plane, world {a}, N")
      for a in _AXES),
    *((f"force_command_{a}_n",
       (f"Handle force of the joint command sent to the arm (saturated): F_HI + gravity "
        f"compensation + guide, world {a}, N")) for a in _AXES),
    ("passivity_alpha_n_s_m", "Damping added by the passivity controller, N s/m"),
)
"""Per-sample fields of the arm state topic, with units (the same in real trials, where the
device's fields are NaN and the handle is the real object's). Fig. 8 of 004 is drawn from
``force_{hi,damping,inertia,coupling}_{axis}_n``."""

_FIELD = {name: i for i, (name, _) in enumerate(FRICTION_STATE_FIELDS)}
_HX, _HV, _OX = _FIELD["handle_x_m"], _FIELD["handle_vx_m_s"], _FIELD["object_x_m"]
_TX, _FH = _FIELD["hand_target_x_m"], _FIELD["hand_force_x_n"]
_FT, _FD, _FI, _FO = (_FIELD["force_hi_x_n"], _FIELD["force_damping_x_n"],
                      _FIELD["force_inertia_x_n"], _FIELD["force_coupling_x_n"])
_FP, _FG, _FGD, _FC = (_FIELD["force_passivity_x_n"], _FIELD["force_gravity_x_n"],
                       _FIELD["force_guide_x_n"], _FIELD["force_command_x_n"])
_ALPHA = _FIELD["passivity_alpha_n_s_m"]

FRICTION_MEASURES: tuple[str, ...] = (
    *(f"dist_{c}_{a}" for c in ("damping", "inertia", "object") for a in _AXES),
    "effort_n",
    "peak_force_n",
    "movement_time_s",
    "placed",
    "passivity_active_s",
    "saturation_s",
    "effort_ratio",
    "profile_mismatch",
    *PROFILE_MEASURES,
)
"""Summary measures of a trial, in ``trials.csv`` order: 004 Table 2 (``dist_*``, N; NaN in real
trials), mean hand force during the movement (N), peak hand force (N), movement time (s), object
placed on the end target at the end (1/0), time the passivity controller acted (s), time the
command was saturated (s), effort ratio and force-profile mismatch against the reference trial
(NaN without one) and the force profile (N)."""


def default_params(mu: tuple[float, float, float] = (0.0, 0.0, 0.0),
                   **sections: dict) -> FrictionTrialParams:
    """Parameters of one condition of 004 on the shipped Virtuose model.

    Parameters
    ----------
    mu : tuple of float
        Friction compensated per device axis, kg/s (004 Table 1: 0 or 3 each).
    **sections : dict
        Fields replacing the defaults, per section: ``device``, ``controller`` (``chain``
        replaces the whole chain), ``environment``, ``task``.
    """
    device = load_arm_config(DEVICE_MODEL_DIR / "virtuose_6d_positioning.yaml",
                             **sections.get("device", {}))
    chain = [dict(stage) for stage in DEFAULT_CHAIN]
    chain[1]["mu"] = [float(m) for m in mu]
    controller = {"rate_hz": 1000.0, "chain": chain, **sections.get("controller", {})}
    environment = {"type": "pick_and_place", **sections.get("environment", {})}
    task = {"type": "pick_and_place", **sections.get("task", {})}
    return FrictionTrialParams.model_validate({"device": device.model_dump(),
                                               "controller": controller,
                                               "environment": environment, "task": task})


def _scene_path(env: PickPlaceConfig, task: PickPlaceTask) -> tuple[tuple[float, float], ...]:
    """Start, via point and end of the object's centre, scene coordinates, m."""
    rest = env.rest_height
    apex = env.cylinder_top + task.via_height + 0.5 * env.object_height
    return (env.start, rest), (env.cylinder_position, apex), (env.end, rest)


def _coupling_sags(chain: ControllerChain, env: PickPlaceConfig) -> np.ndarray:
    """Static stretch of the couplings holding the object's weight, m, per trial of the chain's
    batch (0 without a spring)."""
    stiffness = chain.coupling_stiffness
    weight = env.object_mass * env.gravity
    return np.divide(weight, stiffness, out=np.zeros(chain.trials), where=stiffness > 0.0)


def handle_start(device: ArmDevice, target: np.ndarray) -> np.ndarray:
    """Joint angles that put the handle at ``target`` (world, m): damped Newton from home.

    Raises
    ------
    ValueError
        If the target is out of the arm's reach.
    """
    q = np.array(device.config.home, dtype=float)
    target = np.asarray(target, dtype=float)
    for _ in range(100):
        error = target - device.handle_position(q)
        if float(error @ error) < _IK_TOLERANCE_M ** 2:
            return q
        jac = device.handle_jacobian(q)
        q = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-10 * np.eye(3), error)
    raise ValueError(f"the handle cannot reach {target.tolist()} (closest "
                     f"{device.handle_position(q).tolist()})")


class _Hands:
    """The participant's hand on the arm's handle, one per trial of a batch: its mass is part of
    the simulated arm (a point mass at the handle, added by the trial loop), its muscles push
    with impedance and feedforward along the planned paths.

    The muscle force is ``K (x_eq - x) + B (v_eq - v) + m_ff a_eq + support``; its planned part
    ``K x_eq + B v_eq + m_ff a_eq + support`` is computed for the whole trial before it starts
    (the paths are planned), so each sub-step only adds ``-(K x + B v)``. Vectors are world axes,
    m, N, one row per trial.

    Parameters
    ----------
    traits : dict
        The participant's traits (hand mass, damping, stiffness).
    object_mass, gravity : float
        The real object's mass (kg, the feedforward) and gravity (m/s^2).
    origins : numpy.ndarray
        Each trial's equilibrium point at the path's start, world, m (trials x 3).
    scene_origin : tuple of float
        The path's start, scene coordinates, m.
    paths : numpy.ndarray
        The planned paths at every sub-step (sub-steps x trials x 6: x, y, vx, vy, ax, ay,
        scene; :meth:`~study.participants.carrier.ViaPointReach.sample`).
    """

    def __init__(self, traits: dict, object_mass: float, gravity: float, origins: np.ndarray,
                 scene_origin: tuple[float, float], paths: np.ndarray) -> None:
        self.m = float(traits["hand_mass"])
        self.b = float(traits["hand_damping"])
        self.k = float(traits["hand_stiffness"])
        up = np.asarray(SCENE_Y_AXIS, dtype=float)
        m_ff = self.m + object_mass  # feedforward: the hand and the real object,
        # and the real object's weight and the hand's own, up
        support = (object_mass + self.m) * gravity * up
        self.hand_weight = -self.m * gravity * up
        axes = np.array([SCENE_X_AXIS, SCENE_Y_AXIS], dtype=float)  # scene x, y in world, 2 x 3
        self.targets = (paths[..., 0:2] - np.asarray(scene_origin, dtype=float)) @ axes + origins
        """Equilibrium points at every sub-step, m (sub-steps x trials x 3)."""
        self._planned = (self.targets * self.k + (paths[..., 2:4] @ axes) * self.b
                         + (paths[..., 4:6] @ axes) * m_ff + support)
        self.force = np.zeros(origins.shape)
        """Muscle forces of the last :meth:`update`, N (held over a sub-step)."""

    def update(self, substep: int, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Muscle forces at sub-step ``substep`` of the trial (the index into the paths) for the
        handles' true states: :attr:`force`, N."""
        _muscle_force(position, velocity, self.k, self.b, self._planned[substep], self.force)
        return self.force


def _settle_ticks(ctrl: ControllerChainConfig) -> int:
    """Ticks for the chain's low-pass stages to settle on a constant input (10 time
    constants of the slowest), at least one."""
    cutoffs = [stage.cutoff_hz for stage in ctrl.chain if getattr(stage, "stage", "") == "low_pass"]
    if not cutoffs:
        return 1
    return max(1, math.ceil(10.0 / (2.0 * math.pi * min(cutoffs)) * ctrl.rate_hz))


def _batch_key(params: FrictionTrialParams) -> tuple:
    """Trials with equal keys run in one lockstep batch: the same arm, scene and task, and
    controller chains of the same structure and settling time (their other parameters may
    differ)."""
    return (params.device.model_dump_json(), params.environment.model_dump_json(),
            params.task.model_dump_json(), chain_structure(params.controller),
            _settle_ticks(params.controller))


def _run_virtual(batch: list[FrictionTrialParams], participant: CarrierParticipant,
                 reaches: list, ticks: list[int]) -> list[tuple[str, np.ndarray, bool, int]]:
    """The closed loops of a batch of virtual trials (one :func:`_batch_key`), in lockstep;
    returns per trial its status (``ok`` or ``unstable``), the sample table (fields x ticks),
    'placed' and the number of ticks with a saturated command.

    Each trial has its own controller chain parameters, planned path, number of ticks and
    scene; the arm's, the chain's and the scene's arithmetic is done for all trials at once,
    the handle Jacobians trial by trial. A trial that ends (its ticks done, or unstable) is
    frozen: its arm is no longer integrated, its object no longer observed, its rows no longer
    recorded (its chain's arithmetic goes on with the batch, unused).
    """
    first = batch[0]
    ctrl, env, task = first.controller, first.environment, first.task
    period = ctrl.period_s
    substeps = first.device.substeps
    h = period / substeps
    trials = len(batch)
    # The controller's model of the arm, and the simulated arm that the hand's mass joins.
    arm_model = ArmDevice(first.device, ctrl.velocity_filter_hz)
    device = ArmDevice(first.device.model_copy(update={"substeps": 1}), ctrl.velocity_filter_hz)
    ex, ey, en = (np.asarray(a, dtype=float) for a in (SCENE_X_AXIS, SCENE_Y_AXIS, PLANE_NORMAL))
    plane = (float(arm_model.handle_position(arm_model.config.home) @ en)
             if task.plane_offset is None else float(task.plane_offset))
    kg, bg = task.guide_stiffness, task.guide_damping
    guide = HandleGuide(en, plane, kg, bg) if kg > 0.0 or bg > 0.0 else None
    chain = ControllerChain([p.controller for p in batch], arm_model,
                            object_mass_kg=env.object_mass, guide=guide)
    scene = PickPlaceScene(env, trials)  # one object per trial, in one space
    sx, sy = env.start, env.rest_height
    offsets = task.grasp_height + _coupling_sags(chain, env)  # per trial
    origins = en * plane + ex * sx + np.outer(sy + offsets, ey)
    n_max = max(ticks)
    # the planned paths at every sub-step of every tick, t = k T + j h: (ticks x substeps) x
    # trials x 6
    times = np.add.outer(np.arange(n_max) * period, np.arange(substeps) * h).ravel()
    paths = np.stack([reach.sample(times) for reach in reaches], axis=1)
    device.add_handle_mass(float(participant.traits["hand_mass"]))  # before the batch copies it
    hands = _Hands(participant.traits, env.object_mass, env.gravity, origins, (sx, sy), paths)
    arms = ArmBatch(device, trials)
    arms.reset(np.array([handle_start(arm_model, o) for o in origins]))
    chain.reset()

    scene_axes = np.array([ex, ey])  # 2 x 3: world -> scene rows
    grasp_offset = en * plane + ey * task.grasp_height
    travel2, speed2 = _TRAVEL_LIMIT_M ** 2, _SPEED_LIMIT_M_S ** 2
    m_h = hands.m
    per_tick = 1.0 / period
    objects = np.zeros((trials, 5))  # x, y, angle, vx, vy of each object (scene)
    x_o, v_o = np.zeros((trials, 3)), np.zeros((trials, 3))  # their grasp points, world
    scene_force = np.zeros((trials, 2))  # the couplings' force on each object, scene x, y

    # The participant grasps the handle before the movement: the controller runs on the arm at
    # rest until its low-pass has settled (the arm does not move; the observer books nothing).
    q_rest, qd_rest = arms.sample()
    _grasp_points(scene.sample, scene_axes, grasp_offset, objects, x_o, v_o)
    for _ in range(_settle_ticks(ctrl)):
        chain.compute(q_rest, qd_rest, x_o, v_o)

    fields = len(FRICTION_STATE_FIELDS)
    table = np.full((n_max, trials, fields), np.nan)
    length = np.array(ticks)  # rows each trial ends with
    unstable = np.zeros(trials, dtype=bool)
    active = np.ones(trials, dtype=bool)
    saturated_ticks = np.zeros(trials, dtype=np.int64)
    f_sum = np.zeros((trials, 3))  # the mean muscle force over the last tick
    previous_v = np.zeros((trials, 3))  # v(k) of the last tick: its hand force needs v(k+1)
    awaiting_hand_force = active.copy()  # the trials whose last row awaits its hand force
    alive = np.ones(trials, dtype=bool)  # active in this tick and their arms not diverged
    running = trials  # how many are active
    out = chain.output
    for k in range(n_max):
        qm, qde = arms.sample()
        _grasp_points(scene.sample, scene_axes, grasp_offset, objects, x_o, v_o)
        chain.compute(qm, qde, x_o, v_o)
        tau_cmd = out.tau
        if np.count_nonzero(out.saturated):
            saturated_ticks += out.saturated & active
        np.matmul(out.force_object, scene_axes.T, out=scene_force)
        scene.step(scene_force, period)
        row = table[k]
        xh, vh = row[:, _HX:_HX + 3], row[:, _HV:_HV + 3]  # the handle at the tick's start
        np.copyto(alive, active)
        for j in range(substeps):
            x_true, v_true = arms.handle_motion()
            f_hand = hands.update(k * substeps + j, x_true, v_true)
            if j == 0:
                xh[...] = x_true
                vh[...] = v_true
                if k > 0:  # the last tick's mean hand force, from v(k+1) (before f_sum moves on)
                    _finish_hand_force(table[k - 1], previous_v, f_sum, vh, m_h,
                                       hands.hand_weight, per_tick,
                                       awaiting_hand_force)
                f_sum[...] = f_hand
            else:
                f_sum += f_hand
            alive &= arms.step(tau_cmd, f_hand, h, alive)
        previous_v = vh
        if substeps > 1:
            f_sum *= 1.0 / substeps  # the mean muscle force over the tick
        still = _record_tick(row, objects, hands.targets[k * substeps], chain.force_parts,
                             chain.port_parts, out.force_guide, out.passivity_alpha, origins,
                             alive, travel2, speed2, k, length, unstable, active,
                             awaiting_hand_force)
        if still < running:
            for i in np.flatnonzero(awaiting_hand_force & ~active).tolist():
                scene.freeze(i)  # its object's state stays as the trial ended
            running = still
            if not running:
                break
    _, vh = arms.handle_motion()
    rows_last = np.maximum(length - 1, 0)
    last = table[rows_last, np.arange(trials)]  # a copy: written back below
    _finish_hand_force(last, previous_v, f_sum, vh, m_h, hands.hand_weight, per_tick,
                       awaiting_hand_force)
    table[rows_last, np.arange(trials)] = last
    results = []
    for i in range(trials):
        status = "unstable" if unstable[i] else "ok"
        rows = np.ascontiguousarray(table[:length[i], i].T)
        placed = status != "unstable" and _placed(scene, i, env)
        results.append((status, rows, placed, int(saturated_ticks[i])))
    return results


@kernel
def _record_tick(rows, objects, targets, force_parts, port_parts, force_guide, alpha, origins,
                 alive, travel2, speed2, tick, length, unstable, active, awaiting):
    """The rest of tick ``tick``'s rows (trials x fields; the handle's state is in) from the
    scene and the chain's outputs, and the trials' stability: a trial whose arm diverged, whose
    handle left the workspace (``travel2``, m^2, from its origin), whose handle or object moved
    faster than ``sqrt(speed2)`` m/s or whose object or command is not finite is unstable and
    ends at this tick. Updates ``unstable``, ``length`` (rows each trial ends with),
    ``awaiting`` (the trials this tick's rows belong to: their hand force comes at the next
    tick) and ``active``; returns how many trials remain active."""
    still = 0
    for i in range(rows.shape[0]):
        row = rows[i]
        row[_OX] = objects[i, 0]
        row[_OX + 1] = objects[i, 1]
        for a in range(3):
            total, gravity, guide = force_parts[i, 3, a], force_parts[i, 0, a], force_guide[i, a]
            row[_TX + a] = targets[i, a]
            row[_FT + a] = total - gravity - guide  # F_HI
            row[_FD + a] = force_parts[i, 1, a]
            row[_FI + a] = force_parts[i, 2, a]
            row[_FO + a] = port_parts[i, 0, a]
            row[_FP + a] = port_parts[i, 1, a]
            row[_FG + a] = gravity
            row[_FGD + a] = guide
            row[_FC + a] = total
        row[_ALPHA] = alpha[i]
        travel = speed = 0.0
        for a in range(3):
            d = row[_HX + a] - origins[i, a]
            travel += d * d
            speed += row[_HV + a] * row[_HV + a]
        object_speed = objects[i, 3] * objects[i, 3] + objects[i, 4] * objects[i, 4]
        finite = np.isfinite(objects[i, 0] + objects[i, 1]
                             + (force_parts[i, 3, 0] + force_parts[i, 3, 1] + force_parts[i, 3, 2]))
        stable = (alive[i] and travel < travel2 and speed < speed2 and object_speed < speed2
                  and finite)
        was_active = active[i]
        awaiting[i] = was_active
        if was_active and not stable:
            unstable[i] = True
            length[i] = tick + 1
        active[i] = was_active and stable and tick + 1 < length[i]
        still += active[i]
    return still


@kernel
def _finish_hand_force(rows, velocity, muscle, velocity_next, m_h, hand_weight, per_tick, which):
    """Mean force of the hand on the handle over a tick, from the hand's momentum balance:
    ``mean muscle force + hand weight - m_h (v(k+1) - v(k)) / T``, into ``rows`` (trials x
    fields) for the trials in ``which``."""
    for i in range(rows.shape[0]):
        if which[i]:
            for a in range(3):
                rows[i, _FH + a] = (muscle[i, a] + hand_weight[a]
                                    - (velocity_next[i, a] - velocity[i, a]) * (m_h * per_tick))


@kernel
def _muscle_force(position, velocity, k, b, planned, out):
    """The hand's muscle forces ``planned - (K x + B v)`` (:class:`_Hands`) into ``out``, N."""
    for i in range(position.shape[0]):
        for a in range(3):
            out[i, a] = position[i, a] * -k - velocity[i, a] * b + planned[i, a]


@kernel
def _grasp_points(sample, axes, offset, objects, position, velocity):
    """The objects' states (the scene's sample rows: x, y, angle, vx, vy) into ``objects``, and
    their grasp points' positions and velocities in world axes (``axes``: scene x, y as world
    rows; ``offset``: the grasp point's world offset)."""
    for i in range(sample.shape[0]):
        for c in range(5):
            objects[i, c] = sample[i, c]
        for a in range(3):
            position[i, a] = sample[i, 0] * axes[0, a] + sample[i, 1] * axes[1, a] + offset[a]
            velocity[i, a] = sample[i, 3] * axes[0, a] + sample[i, 4] * axes[1, a]


def _placed(scene: PickPlaceScene, trial: int, env: PickPlaceConfig) -> bool:
    """Past the cylinder, set down on the end target and at rest (a trial of the scene's batch).

    The table need not carry the whole weight: the hand may still hold part of it through the
    coupling's spring when the movement ends."""
    state = scene.task_state(trial)
    x, y, _, vx, vy = scene.sample[trial, :5].tolist()
    bottom = y - 0.5 * env.object_height
    return bool(state.passed_cylinder and abs(x - env.end) <= env.target_tolerance
                and bottom - env.table_height <= env.lift_threshold
                and math.hypot(vx, vy) <= env.placed_speed)


def _run_real(params: FrictionTrialParams, participant: CarrierParticipant, reach,
              n: int) -> tuple[np.ndarray, bool]:
    """A real trial: the hand carries the real object along ``reach``; returns the sample table
    and 'placed'."""
    ctrl, env, task = params.controller, params.environment, params.task
    period = ctrl.period_s
    traits = participant.traits
    m_h = float(traits["hand_mass"])
    b, k = float(traits["hand_damping"]), float(traits["hand_stiffness"])
    m = env.object_mass
    g = env.gravity
    m_total = m_h + m
    m_ff = m_h + m  # feedforward: the hand and the real object's expected mass
    w_ff = m * g  # and its expected weight
    ex, ey, en = SCENE_X_AXIS, SCENE_Y_AXIS, PLANE_NORMAL
    if task.plane_offset is None:
        device = ArmDevice(params.device, None)  # only for the plane's position
        plane = float(device.handle_position(device.config.home) @ np.asarray(en))
    else:
        plane = float(task.plane_offset)
    grasp = task.grasp_height
    at = reach.at

    def acceleration(t: float, x: float, y: float, vx: float, vy: float) -> tuple[float, float]:
        # (m_h + m) a = k (x_eq - x) + b (v_eq - v) + feedforward - m g (gravity on the object)
        px, py, pvx, pvy, pax, pay = at(t)
        return ((k * (px - x) + b * (pvx - vx) + m_ff * pax) / m_total,
                (k * (py - y) + b * (pvy - vy) + m_ff * pay + w_ff - m * g) / m_total)

    rows = np.full((n, len(FRICTION_STATE_FIELDS)), np.nan)
    x, y = reach.start
    vx = vy = 0.0
    half = 0.5 * period
    s6 = period / 6.0
    for kk in range(n):
        t = kk * period
        target = at(t)
        a1 = acceleration(t, x, y, vx, vy)
        x2, y2, vx2, vy2 = x + half * vx, y + half * vy, vx + half * a1[0], vy + half * a1[1]
        a2 = acceleration(t + half, x2, y2, vx2, vy2)
        x3, y3, vx3, vy3 = x + half * vx2, y + half * vy2, vx + half * a2[0], vy + half * a2[1]
        a3 = acceleration(t + half, x3, y3, vx3, vy3)
        x4, y4 = x + period * vx3, y + period * vy3
        vx4, vy4 = vx + period * a3[0], vy + period * a3[1]
        a4 = acceleration(t + period, x4, y4, vx4, vy4)
        x_new = x + s6 * (vx + 2.0 * (vx2 + vx3) + vx4)
        y_new = y + s6 * (vy + 2.0 * (vy2 + vy3) + vy4)
        vx_new = vx + s6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
        vy_new = vy + s6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
        # Mean force of the hand on the object over the tick (impulse balance on the object).
        fx = m * (vx_new - vx) / period
        fy = m * (vy_new - vy) / period + m * g
        row = rows[kk]
        for i in range(3):
            row[_HX + i] = en[i] * plane + ex[i] * x + ey[i] * (y + grasp)
            row[_HV + i] = ex[i] * vx + ey[i] * vy
            row[_TX + i] = en[i] * plane + ex[i] * target[0] + ey[i] * (target[1] + grasp)
            row[_FH + i] = ex[i] * fx + ey[i] * fy
        row[_OX] = x
        row[_OX + 1] = y
        x, y, vx, vy = x_new, y_new, vx_new, vy_new
    table = np.ascontiguousarray(rows.T)
    placed = (abs(x - env.end) <= env.target_tolerance
              and abs(y - env.rest_height) <= env.lift_threshold
              and math.hypot(vx, vy) <= env.placed_speed)
    return table, placed


def _measures(table: np.ndarray, period: float, movement_ticks: int, movement_time: float,
              placed: bool, real: bool, saturated_ticks: int, direction: float,
              reference: dict[str, float] | None) -> dict[str, float]:
    """Summary measures of a trial from its sample table (:data:`FRICTION_MEASURES`)."""
    n = table.shape[1]
    hand = table[_FH:_FH + 3]
    magnitude = np.sqrt(np.einsum("ij,ij->j", hand, hand))
    moving = min(movement_ticks, n)
    out: dict[str, float] = {}
    effort = table[_FT:_FT + 3]
    for name, start in (("damping", _FD), ("inertia", _FI), ("object", _FO)):
        dist = (np.full(3, np.nan) if real or n == 0
                else np.mean(np.abs(effort - table[start:start + 3]), axis=1))
        for i, a in enumerate(_AXES):
            out[f"dist_{name}_{a}"] = float(dist[i])
    out["effort_n"] = float(np.mean(magnitude[:moving])) if moving else math.nan
    out["peak_force_n"] = float(np.max(magnitude)) if n else math.nan
    out["movement_time_s"] = float(movement_time)
    out["placed"] = 1.0 if placed else 0.0
    if real:
        out["passivity_active_s"] = out["saturation_s"] = math.nan
    else:
        out["passivity_active_s"] = float(np.count_nonzero(table[_ALPHA] > 0.0)) * period
        out["saturation_s"] = saturated_ticks * period
    out["effort_ratio"] = out["profile_mismatch"] = math.nan
    along = SCENE_X_AXIS
    up = SCENE_Y_AXIS
    h_force = direction * (along[0] * hand[0] + along[1] * hand[1] + along[2] * hand[2])
    v_force = up[0] * hand[0] + up[1] * hand[1] + up[2] * hand[2]
    for b in range(PROFILE_BINS):
        lo = (b * movement_ticks) // PROFILE_BINS
        hi = min(((b + 1) * movement_ticks) // PROFILE_BINS, n)
        if hi > lo:
            out[f"profile_h{b + 1}_n"] = float(np.mean(h_force[lo:hi]))
            out[f"profile_v{b + 1}_n"] = float(np.mean(v_force[lo:hi]))
        else:
            out[f"profile_h{b + 1}_n"] = out[f"profile_v{b + 1}_n"] = math.nan
    if reference is not None:
        out["effort_ratio"], out["profile_mismatch"] = reference_features(out, reference)
    return {name: out[name] for name in FRICTION_MEASURES}


def run_pick_place(params: FrictionTrialParams, participant: CarrierParticipant,
                   questions: list[Question], rng: np.random.Generator, *,
                   kind: str = "virtual",
                   reference: dict[str, float] | None = None) -> TrialResult:
    """Simulate one trial and collect the participant's answers.

    Parameters
    ----------
    params : FrictionTrialParams
        Device, controller chain, scene and task of this trial.
    participant : CarrierParticipant
        Who performs it.
    questions : list of Question
        The questionnaire answered after a virtual trial.
    rng : numpy.random.Generator
        The trial's own generator: the planned path first (lift height, pace), then perceptual
        and rating noise.
    kind : {"virtual", "real"}
        Through the haptic arm, or with the real object (no device, no answers).
    reference : dict, optional
        Measures of the real trial before this virtual one; the answers compare with it, and
        without it there are none.

    Returns
    -------
    TrialResult
        Samples of :data:`FRICTION_STATE_FIELDS`, measures of :data:`FRICTION_MEASURES`.
    """
    if kind not in ("virtual", "real"):
        raise ValueError(f"kind must be 'virtual' or 'real', found {kind!r}")
    if kind == "real":
        reach, n, status = _plan(params, participant, rng)
        table, placed = _run_real(params, participant, reach, n)
        return _result(params, participant, questions, rng, "real", None, reach,
                       (status, table, placed, 0))
    return run_pick_place_batch([params], participant, questions, [rng], [reference])[0]


def run_pick_place_batch(params: list[FrictionTrialParams], participant: CarrierParticipant,
                         questions: list[Question], rngs: list[np.random.Generator],
                         references: list[dict[str, float] | None]) -> list[TrialResult]:
    """Simulate virtual trials of one participant in lockstep batches and collect the answers.

    The trials are physically independent (each its own arm, scene and planned path); those
    with the same arm, scene, task and controller structure (:func:`_batch_key`) run as one
    batch, each with its own chain parameters. Every trial's result is what
    :func:`run_pick_place` gives for it alone, to rounding (the batch evaluates some of a trial's
    arithmetic through other routines: Pinocchio's batched dynamics).

    Parameters
    ----------
    params : list of FrictionTrialParams
        The trials' parameters.
    participant : CarrierParticipant
        Who performs them.
    questions : list of Question
        The questionnaire answered after each trial.
    rngs : list of numpy.random.Generator
        Each trial's own generator (as for :func:`run_pick_place`).
    references : list of dict or None
        Measures of the real trial before each one.

    Returns
    -------
    list of TrialResult
        In the order of ``params``.
    """
    plans = [_plan(p, participant, rng) for p, rng in zip(params, rngs)]
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(params):
        groups.setdefault(_batch_key(p), []).append(i)
    runs: list = [None] * len(params)
    for members in groups.values():
        loops = _run_virtual([params[i] for i in members], participant,
                             [plans[i][0] for i in members], [plans[i][1] for i in members])
        for i, (status, table, placed, saturated) in zip(members, loops):
            runs[i] = (status if status == "unstable" else plans[i][2], table, placed, saturated)
    return [_result(p, participant, questions, rng, "virtual", reference, plan[0], run)
            for p, rng, reference, plan, run in zip(params, rngs, references, plans, runs)]


def _plan(params: FrictionTrialParams, participant: CarrierParticipant,
          rng: np.random.Generator) -> tuple[object, int, str]:
    """The trial's planned path (drawn from its generator), its number of ticks and its status
    so far (``time_limit`` when the movement and hold outlast the limit)."""
    env, task = params.environment, params.task
    period = params.controller.period_s
    start, via, end = _scene_path(env, task)
    reach = participant.reach(start, via, end, rng, task.movement_time_range_s)
    n = round((reach.duration + task.hold_s) / period)
    t_max = round(task.time_limit_s / period)
    if n > t_max:
        return reach, t_max, "time_limit"
    return reach, n, "ok"


def _result(params: FrictionTrialParams, participant: CarrierParticipant,
            questions: list[Question], rng: np.random.Generator, kind: str,
            reference: dict[str, float] | None, reach,
            run: tuple[str, np.ndarray, bool, int]) -> TrialResult:
    """Measures and answers of a simulated trial."""
    status, table, placed, saturated_ticks = run
    ctrl, env = params.controller, params.environment
    period = ctrl.period_s
    movement_ticks = round(reach.duration / period)
    direction = 1.0 if env.end > env.start else -1.0
    measures = _measures(table, period, movement_ticks, reach.duration, placed, kind == "real",
                         saturated_ticks, direction, reference)
    samples = {name: table[i] for i, (name, _) in enumerate(FRICTION_STATE_FIELDS)}
    ratings: dict[str, int | None]
    if kind == "real" or status == "unstable":
        ratings = {q.name: None for q in questions}
    else:
        ratings = participant.rate(measures, questions, rng)
    return TrialResult(status, ctrl.period_ns, samples, measures, ratings)
