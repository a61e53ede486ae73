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

1. the arm's encoders are read and the velocity estimated (:meth:`~study.devices.arm_batch.ArmBatch.sample`);
2. the controller chain (:class:`~study.control.chain.ControllerChain`: gravity compensation,
   model-based compensation, the object's PD coupling, passivity controller, low-pass) computes
   the joint torques from the measured state and the virtual object's grasp point at the start
   of the tick, with the virtual guide (:class:`~study.tasks.pick_and_place.guide.HandleGuide`), a
   spring-damper along the normal of the plane of the transfer about the plane, on the measured
   handle state (004's device is free in 3-D and the participant keeps the motion in a vertical
   plane; here the scene is that plane, so the guide keeps the handle in it); the sum is
   saturated at the joints' torque limits;
3. the pick-and-place scene (:class:`~study.environments.pick_place.PickPlaceScene`) advances one tick
   with the coupling's force on the object (``force_object`` taken into the scene plane) held;
4. the arm advances one tick with the command held (zero-order hold), pushed by the
   participant's hand: at each of the device's ``substeps`` the hand's muscle force is computed
   from the arm's true state and the hand's equilibrium point at that time, then held over one
   fourth-order Runge-Kutta step of the arm (:meth:`~study.devices.arm_batch.ArmBatch.step`).

The hand (:mod:`study.participants.carrier`) is a Cartesian mass-damper-spring about a moving
equilibrium point, with the feedforward force of the real object's dynamics. Its mass moves with
the handle, so it is simulated as part of the arm: a point mass at the handle frame added to the
simulated arm's Pinocchio model (the controller keeps its own, unchanged model of the arm). The
muscles push with ``K (x_eq - x) + B (v_eq - v) + (m_h + m) a_eq + (m_h + h(t) m) g`` (the hand's
own weight and the part ``h(t)`` of the expected object's it still holds, see Set-down). The recorded hand force is the force of the hand on the
handle, the mean over the tick from the hand's momentum balance,
``muscle force - m_h g - m_h (v(k+1) - v(k)) / T``. (Treating the hand's inertial force
explicitly, from the last acceleration, would be unstable: the hand is heavier than the arm at
its handle.)

The participant's motor interface: ``participant.reach(start, via, end, rng,
movement_time_range, *, object_mass, gravity, substeps)`` gives the planned path (an object with
``sample(times)``, ``at(t)``, ``duration``, ``start``, ``end``; a logged participant's path
needs the object's mass and the arm's sub-steps to rebuild its command); a plan with
``pushes(times)`` adds that force (world, N) to the hand's (a force-driven logged hand); a plan
with ``held(times)`` gives its own held fraction of the weight (an array of the times' shape, in
[0, 1]; a logged hand whose log already shows its release), otherwise the carrier's set-down
applies; and a participant whose ``carries_load`` is false has no feedforward of the object
(default true).

The equilibrium point is the planned path of the object's centre (minimum-jerk, start -> above
the cylinder -> end target, :class:`~study.participants.carrier.ViaPointReach`) carried by the
handle's offset from the object at the start: the grasp height above the object's centre plus
the static stretch of the coupling under the object's weight ``m g / K``, so that at the start
the handle holds the object, just lifted off the table, in equilibrium (the stretch is let go
with the weight at the set-down: ``h(t) m g / K``). The trial lasts the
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
object, so the object follows the planned path. At the planned touchdown the object rests on the
table: from then on its hand force is statics, the hand's upward push at the table's height
(mean over the tick), while that is below the weight (above it, the object lifts off); an object
that sinks into the table before it (by more than the scene's ``collision_slop``) lands, an
inelastic impact. The handle fields hold the real handle's (the object's grasp point); the
device's fields are NaN.

Set-down (both settings). The hand's feedforward holds the expected object's weight until the
planned touchdown, then lets the table take it over ``task.release_s``
(:func:`~study.participants.carrier.held_fraction`): through the arm the hand lowers its
equilibrium point by the coupling's stretch as it lets go, so that the table carries the weight
and the coupling relaxes, as the real hand lets go of the real object.

Measures (:data:`FRICTION_MEASURES`). Table 2 of 004: ``dist_damping_*``, ``dist_inertia_*``,
``dist_object_*``, the mean over the trial's samples (movement and hold; ``dist_*_movement``: over
the movement only) of ``|F_HI,i - F_c,i|`` per world axis ``i`` between
the HI control effort ``F_HI`` (004's ``F*_v``, Fig. 8) and its damping compensation, inertia
compensation and force-on-the-virtual-object components (the ``force_damping``,
``force_inertia`` and ``force_coupling`` of :class:`~study.control.tick.ChainOutput`, before
the low-pass). ``F_HI`` (sample fields ``force_hi_*_n``) is the handle force of the command sent to
the arm (``force_command_*_n``, after saturation) less the arm's gravity compensation and the
guide: 004 does not count the arm's weight in its effort (the Z-axis distances of its Table 2,
about 4.6 N for the compensations and 0.6 N for the object, leave only the object's 4.6 N weight
in ``F*_v``), and its device needs no guide. Without a low-pass or saturation it is the sum of
the damping, inertia, object and passivity-controller forces. The participant's side:
``effort_n``, the felt effort of the movement: the sum over the scene's three directions (along
the transfer, up, across the plane) of the mean absolute hand force along that direction during
the movement (:func:`~study.participants.carrier.reference_features` says why per direction;
the hold is left out: the object rests on the table in both settings), ``peak_force_n``, and the force profile
:data:`~study.participants.carrier.PROFILE_MEASURES`, from which ``effort_ratio`` and
``profile_mismatch`` against the reference trial's measures are computed
(:func:`~study.participants.carrier.reference_features`). Device measures are NaN in real
trials, comparison measures without a reference.

Lockstep batches. The virtual trials of one participant are physically independent (each has
its own arm, object and planned path; the real trial before each only enters its ratings), and a
numpy or Pinocchio call costs about a microsecond whether it works on one trial or sixteen, so
:func:`simulate_batch` steps them together: the arms are one
:class:`~study.devices.arm_batch.ArmBatch` (batched forward dynamics), the chains one batch
:class:`~study.control.chain.ControllerChain` (each trial its own parameters), the objects share
one pymunk space in which they never touch, and the hands and the planned paths (computed for the
whole trial before it starts) are arrays. What stays per trial is the handle Jacobians. A trial
that ends (its ticks done, or unstable) is frozen while the others go on; its result is the one
it has alone (:func:`simulate`, a batch of one), to rounding. Each tick's samples go into a
preallocated table (ticks x trials x fields), cut to each trial's length at the end.
``benchmarks/trial_loop.py`` measures the loop against the library calls it cannot avoid.
"""

from __future__ import annotations

import math

import numpy as np

from study.control.chain import ControllerChain
from study.control.chain_config import ControllerChainConfig, chain_structure
from study.devices.arm import ArmDevice
from study.devices.arm_batch import ArmBatch
from study.environments.pick_place import PickPlaceScene
from study.environments.pick_place_config import (PLANE_NORMAL, SCENE_X_AXIS, SCENE_Y_AXIS,
                                                  PickPlaceConfig)
from study.kernels import kernel
from study.participants.carrier import (PROFILE_BINS, CarrierParticipant, held_fraction,
                                       reference_features)
from study.tasks.pick_and_place.fields import FRICTION_MEASURES, FRICTION_STATE_FIELDS
from study.tasks.pick_and_place.guide import HandleGuide
from study.environments.pick_place_config import scene_path
from study.tasks.pick_and_place.params import FrictionTrialParams
from study.tasks.result import TrialRecord

__all__ = ["handle_start", "simulate", "simulate_batch"]

_FIELD = {name: i for i, (name, _) in enumerate(FRICTION_STATE_FIELDS)}
_HX, _HV, _OX = _FIELD["handle_x_m"], _FIELD["handle_vx_m_s"], _FIELD["object_x_m"]
_TX, _FH = _FIELD["hand_target_x_m"], _FIELD["hand_force_x_n"]
_FT, _FD, _FI, _FO = (_FIELD["force_hi_x_n"], _FIELD["force_damping_x_n"],
                      _FIELD["force_inertia_x_n"], _FIELD["force_coupling_x_n"])
_FP, _FG, _FGD, _FC = (_FIELD["force_passivity_x_n"], _FIELD["force_gravity_x_n"],
                       _FIELD["force_guide_x_n"], _FIELD["force_command_x_n"])
_ALPHA = _FIELD["passivity_alpha_n_s_m"]

PASSIVITY_ACTIVE_N = 1e-3
"""Force of the passivity controller above which a tick counts as one it acted in, N: far above
what rounding leaves after the controller has brought the observer's energy back to zero
(about 1e-12 N) and below what a hand feels (tens of mN); in one run of the shipped friction
study (10 participants) the controller's force was 5 mN or more in every tick it acted, and the
count was the same with any floor below that."""


_SPEED_LIMIT_M_S = 5.0  # far beyond a hand-held transfer (peak speed well under 1 m/s)
_TRAVEL_LIMIT_M = 0.6  # twice the transfer: a handle this far from its start has run away
_IK_TOLERANCE_M = 1e-12
_RESTING_SPEED_M_S = 1e-3  # a real object this slow at the table at touchdown is set down (its
# momentum, under 2 mN s with the hand, is what the contact takes without an impact)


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
        The mass the feedforward expects to carry (kg: the real object's, or 0 for a hand that
        carries no expected load) and gravity (m/s^2).
    origins : numpy.ndarray
        Each trial's equilibrium point at the path's start, world, m (trials x 3).
    scene_origin : tuple of float
        The path's start, scene coordinates, m.
    paths : numpy.ndarray
        The planned paths at every sub-step (sub-steps x trials x 6: x, y, vx, vy, ax, ay,
        scene; :meth:`~study.participants.carrier.ViaPointReach.sample`).
    pushes : numpy.ndarray, optional
        Force the hand adds beyond its impedance at every sub-step, world, N (sub-steps x
        trials x 3): a force-driven logged hand's.
    held : numpy.ndarray, optional
        Fraction of the expected object's weight the feedforward supports at every sub-step
        (sub-steps x trials; :func:`held_fraction`); 1 throughout by default.
    sags : numpy.ndarray, optional
        Each trial's coupling stretch under the object's weight, m, included in ``origins``:
        the equilibrium point is lowered by ``(1 - held) sag`` as the weight is let go.
    """

    def __init__(self, traits: dict, object_mass: float, gravity: float, origins: np.ndarray,
                 scene_origin: tuple[float, float], paths: np.ndarray,
                 pushes: np.ndarray | None = None, held: np.ndarray | None = None,
                 sags: np.ndarray | None = None) -> None:
        self.m = float(traits["hand_mass"])
        self.b = float(traits["hand_damping"])
        self.k = float(traits["hand_stiffness"])
        up = np.asarray(SCENE_Y_AXIS, dtype=float)
        m_ff = self.m + object_mass  # feedforward: the hand and the real object,
        # and the real object's weight (as far as the hand still holds it) and the hand's own, up
        fraction = np.ones(paths.shape[:2]) if held is None else held
        support = (object_mass * fraction[..., None] + self.m) * gravity * up
        self.hand_weight = -self.m * gravity * up
        axes = np.array([SCENE_X_AXIS, SCENE_Y_AXIS], dtype=float)  # scene x, y in world, 2 x 3
        self.targets = (paths[..., 0:2] - np.asarray(scene_origin, dtype=float)) @ axes + origins
        """Equilibrium points at every sub-step, m (sub-steps x trials x 3)."""
        if sags is not None and held is not None:
            self.targets = self.targets - ((1.0 - held) * sags)[..., None] * up
        self._planned = (self.targets * self.k + (paths[..., 2:4] @ axes) * self.b
                         + (paths[..., 4:6] @ axes) * m_ff + support)
        if pushes is not None:
            self._planned = self._planned + pushes
        self.force = np.zeros(origins.shape)
        """Muscle forces of the last :meth:`update`, N (held over a sub-step)."""

    def update(self, substep: int, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Muscle forces at sub-step ``substep`` of the trial (the index into the paths) for the
        handles' true states: :attr:`force`, N."""
        _muscle_force(position, velocity, self.k, self.b, self._planned[substep], self.force)
        return self.force


def _held(reach, times: np.ndarray, release_s: float) -> np.ndarray:
    """Fraction of the expected object's weight the hand's feedforward supports at ``times``:
    the plan's own (``reach.held(times)``, a logged hand whose log already shows its release)
    or the carrier's set-down (:func:`~study.participants.carrier.held_fraction`)."""
    own = getattr(reach, "held", None)
    if own is None:
        return held_fraction(times, reach.duration, release_s)
    fraction = np.asarray(own(times), dtype=float)
    if fraction.shape != np.shape(times) or not np.all((fraction >= 0.0) & (fraction <= 1.0)):
        raise ValueError(f"{type(reach).__name__}.held must give one fraction in [0, 1] per "
                         f"time ({np.shape(times)}), gave shape {fraction.shape}")
    return fraction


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
    sags = _coupling_sags(chain, env)  # per trial
    offsets = task.grasp_height + sags
    origins = en * plane + ex * sx + np.outer(sy + offsets, ey)
    n_max = max(ticks)
    # the planned paths at every sub-step of every tick, t = k T + j h: (ticks x substeps) x
    # trials x 6
    times = np.add.outer(np.arange(n_max) * period, np.arange(substeps) * h).ravel()
    paths = np.stack([reach.sample(times) for reach in reaches], axis=1)
    device.add_handle_mass(float(participant.traits["hand_mass"]))  # before the batch copies it
    pushes = _pushes(reaches, times)
    load = env.object_mass if getattr(participant, "carries_load", True) else 0.0
    held = np.stack([_held(reach, times, task.release_s) for reach in reaches], axis=1)
    hands = _Hands(participant.traits, load, env.gravity, origins, (sx, sy), paths, pushes,
                   held, sags if load > 0.0 else None)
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


def _pushes(reaches: list, times: np.ndarray) -> np.ndarray | None:
    """The force the hands add beyond their impedance at ``times``, world, N (times x trials x
    3), from plans that have one (a force-driven logged hand's ``pushes``); None if none has."""
    forces = [getattr(reach, "pushes", lambda t: None)(times) for reach in reaches]
    if all(f is None for f in forces):
        return None
    return np.stack([np.zeros((times.size, 3)) if f is None else f for f in forces], axis=1)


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
    load = m if getattr(participant, "carries_load", True) else 0.0
    m_ff = m_h + load  # feedforward: the hand and the real object's expected mass
    touchdown, release = reach.duration, task.release_s
    rest = env.rest_height  # the table under the object: a unilateral support

    # the held fraction at every half tick, where the Runge-Kutta stages evaluate it
    held_grid = _held(reach, np.arange(2 * n + 1) * (0.5 * period), release)

    def held_at(times: np.ndarray) -> np.ndarray:  # (np.rint rounds half to even, as round)
        index = np.rint(times / (0.5 * period)).astype(np.intp)
        return np.where(times <= touchdown, 1.0, held_grid[np.minimum(index, 2 * n)])

    ex, ey, en = SCENE_X_AXIS, SCENE_Y_AXIS, PLANE_NORMAL
    if task.plane_offset is None:
        device = ArmDevice(params.device, None)  # only for the plane's position
        plane = float(device.handle_position(device.config.home) @ np.asarray(en))
    else:
        plane = float(task.plane_offset)
    grasp = task.grasp_height
    half = 0.5 * period
    # The hand's path and held fraction where the Runge-Kutta stages of tick kk evaluate them, at
    # t = kk T, t + T/2 and t + T (the times the loop's own sums give: ``reach.sample`` equals
    # ``reach.at`` bit for bit), and a force-driven hand's push there (scene axes, N).
    ticks = np.arange(n) * period
    stage_times = (ticks, ticks + half, ticks + period)
    paths = np.stack([np.asarray(reach.sample(times), dtype=float) for times in stage_times])
    held = np.stack([load * g * held_at(times) for times in stage_times])
    pushes = getattr(reach, "pushes", None)
    push = np.zeros((3, n, 2))
    has_push = pushes is not None and pushes(np.zeros(1)) is not None  # a force-driven hand
    if has_push:
        scene = np.array([SCENE_X_AXIS, SCENE_Y_AXIS], dtype=float)
        for s, times in enumerate(stage_times):
            for kk, t in enumerate(times.tolist()):
                push[s, kk] = scene @ pushes(np.array([t]))[0]
    rows = np.full((n, len(FRICTION_STATE_FIELDS)), np.nan)
    x, y, vx, vy = _real_trial(
        paths, held, push, has_push, float(reach.start[0]), float(reach.start[1]),
        np.array([k, b, m_ff, m_total, m, g, touchdown, rest, env.collision_slop,
                  _RESTING_SPEED_M_S, period, plane, grasp]),
        np.array([en, ex, ey], dtype=float), np.array([_HX, _HV, _TX, _FH, _OX]), rows)
    table = np.ascontiguousarray(rows.T)
    placed = (abs(x - env.end) <= env.target_tolerance
              and abs(y - env.rest_height) <= env.lift_threshold
              and math.hypot(vx, vy) <= env.placed_speed)
    return table, placed


@kernel
def _real_trial(paths, held, push, has_push, x, y, constants, directions, columns, rows):
    """The real trial's loop (:func:`_run_real`): RK4 of the hand and the real object on the
    table, one row of ``rows`` per tick; returns the final ``x, y, vx, vy`` (scene, m, m/s).

    ``paths[s, kk]`` is the hand's planned path (x, y, vx, vy, ax, ay) at stage ``s`` (t, t +
    T/2, t + T) of tick ``kk``, ``held[s, kk]`` the feedforward of the held weight (N) and
    ``push[s, kk]`` a force-driven hand's push (N, with ``has_push``); ``constants`` holds k, b,
    m_ff, m_h + m, m, g, the touchdown time, the table's height, the collision slop, the resting
    speed, T, the plane's offset and the grasp height; ``directions`` the plane's normal and the
    scene's x and y axes (world); ``columns`` the first column of the handle's position, its
    velocity, the hand's target, the hand's force and the object's position. The operations are
    those of the Python loop it replaces, in its order."""
    k, b, m_ff, m_total, m, g = (constants[0], constants[1], constants[2], constants[3],
                                 constants[4], constants[5])
    touchdown, rest, slop, resting_speed = constants[6], constants[7], constants[8], constants[9]
    period, plane, grasp = constants[10], constants[11], constants[12]
    hx, hv, tx, fh, ox = columns[0], columns[1], columns[2], columns[3], columns[4]
    half = 0.5 * period
    s6 = period / 6.0
    weights = (1 / 6, 4 / 6, 1 / 6)
    vx = 0.0
    vy = 0.0
    resting = False
    n = rows.shape[0]
    for kk in range(n):
        t = kk * period
        if (not resting and t >= touchdown and abs(y - rest) <= slop
                and abs(vy) <= resting_speed):
            resting = True  # set down at the planned touchdown
        lift = 0.0
        if resting:
            # the hand's upward force on the object is statics: its muscles at the table's
            # height, averaged over the tick (Simpson); above the weight it lifts off
            total = 0.0
            for s in range(3):
                p = paths[s, kk]
                ay = (k * (p[1] - rest) + b * (p[3] - 0.0) + m_ff * p[5] + held[s, kk]
                      - m * g) / m_total
                if has_push:
                    ay = ay + push[s, kk, 1] / m_total
                total += weights[s] * ay
            lift = m_total * total + m * g
            resting = lift <= m * g
            if resting:
                y, vy = rest, 0.0
        ax1, ay1 = _real_acceleration(paths[0, kk], held[0, kk], push[0, kk], has_push, k, b,
                                      m_ff, m_total, m, g, x, y, vx, vy)
        x2, y2, vx2, vy2 = x + half * vx, y + half * vy, vx + half * ax1, vy + half * ay1
        ax2, ay2 = _real_acceleration(paths[1, kk], held[1, kk], push[1, kk], has_push, k, b,
                                      m_ff, m_total, m, g, x2, y2, vx2, vy2)
        x3, y3, vx3, vy3 = x + half * vx2, y + half * vy2, vx + half * ax2, vy + half * ay2
        ax3, ay3 = _real_acceleration(paths[1, kk], held[1, kk], push[1, kk], has_push, k, b,
                                      m_ff, m_total, m, g, x3, y3, vx3, vy3)
        x4, y4 = x + period * vx3, y + period * vy3
        vx4, vy4 = vx + period * ax3, vy + period * ay3
        ax4, ay4 = _real_acceleration(paths[2, kk], held[2, kk], push[2, kk], has_push, k, b,
                                      m_ff, m_total, m, g, x4, y4, vx4, vy4)
        x_new = x + s6 * (vx + 2.0 * (vx2 + vx3) + vx4)
        y_new = y + s6 * (vy + 2.0 * (vy2 + vy3) + vy4)
        vx_new = vx + s6 * (ax1 + 2.0 * (ax2 + ax3) + ax4)
        vy_new = vy + s6 * (ay1 + 2.0 * (ay2 + ay3) + ay4)
        # Mean force of the hand on the object over the tick (impulse balance on the object).
        fx = m * (vx_new - vx) / period
        if resting:  # the table holds it: statics (the horizontal motion goes on)
            y_new, vy_new, fy = rest, 0.0, lift
        elif y_new < rest - slop:  # it lands (sinking further than the scene's contacts let
            # shapes overlap): the table stops it and the hand, an inelastic impact
            table_impulse = m_total * max(-vy_new, 0.0)
            y_new, vy_new = rest, max(vy_new, 0.0)
            fy = m * (vy_new - vy) / period + m * g - table_impulse / period
            resting = True
        else:
            fy = m * (vy_new - vy) / period + m * g
        target = paths[0, kk]
        for i in range(3):
            en, ex, ey = directions[0, i], directions[1, i], directions[2, i]
            rows[kk, hx + i] = en * plane + ex * x + ey * (y + grasp)
            rows[kk, hv + i] = ex * vx + ey * vy
            rows[kk, tx + i] = en * plane + ex * target[0] + ey * (target[1] + grasp)
            rows[kk, fh + i] = ex * fx + ey * fy
        rows[kk, ox] = x
        rows[kk, ox + 1] = y
        x, y, vx, vy = x_new, y_new, vx_new, vy_new
    return x, y, vx, vy


@kernel
def _real_acceleration(p, w_ff, push, has_push, k, b, m_ff, m_total, m, g, x, y, vx, vy):
    """(m_h + m) a = k (x_eq - x) + b (v_eq - v) + feedforward - m g (gravity on the object);
    the feedforward ``w_ff`` holds the expected weight until the set-down releases it; a
    force-driven hand adds its push."""
    ax = (k * (p[0] - x) + b * (p[2] - vx) + m_ff * p[4]) / m_total
    ay = (k * (p[1] - y) + b * (p[3] - vy) + m_ff * p[5] + w_ff - m * g) / m_total
    if has_push:
        ax = ax + push[0] / m_total
        ay = ay + push[1] / m_total
    return ax, ay


def _measures(table: np.ndarray, period: float, movement_ticks: int, movement_time: float,
              placed: bool, real: bool, saturated_ticks: int, direction: float,
              reference: dict[str, float] | None) -> dict[str, float]:
    """Summary measures of a trial from its sample table (:data:`FRICTION_MEASURES`)."""
    n = table.shape[1]
    hand = table[_FH:_FH + 3]
    magnitude = np.sqrt(np.einsum("ij,ij->j", hand, hand))
    moving = min(movement_ticks, n)
    # the felt effort: the push along each direction of the scene counted on its own
    directions = np.array([SCENE_X_AXIS, SCENE_Y_AXIS, PLANE_NORMAL], dtype=float)
    per_direction = np.abs(directions @ hand[:, :moving])
    out: dict[str, float] = {}
    effort = table[_FT:_FT + 3]
    for name, start in (("damping", _FD), ("inertia", _FI), ("object", _FO)):
        gap = np.abs(effort - table[start:start + 3])
        whole = np.full(3, np.nan) if real or n == 0 else np.mean(gap, axis=1)
        movement = np.full(3, np.nan) if real or moving == 0 else np.mean(gap[:, :moving], axis=1)
        for i, a in enumerate("xyz"):
            out[f"dist_{name}_{a}"] = float(whole[i])
            out[f"dist_{name}_{a}_movement"] = float(movement[i])
    out["effort_n"] = (float(np.sum(np.mean(per_direction, axis=1))) if moving
                       else math.nan)
    out["peak_force_n"] = float(np.max(magnitude)) if n else math.nan
    out["movement_time_s"] = float(movement_time)
    out["placed"] = 1.0 if placed else 0.0
    if real:
        out["passivity_active_s"] = out["saturation_s"] = math.nan
    else:
        damping = np.sqrt(np.einsum("ij,ij->j", table[_FP:_FP + 3], table[_FP:_FP + 3]))
        out["passivity_active_s"] = float(np.count_nonzero(damping > PASSIVITY_ACTIVE_N)) * period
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


def simulate(params: FrictionTrialParams, participant: CarrierParticipant,
             rng: np.random.Generator, *, kind: str = "virtual",
             reference: dict[str, float] | None = None) -> TrialRecord:
    """Simulate one trial: its samples and measures (the participant answers from them, see
    :meth:`~study.participants.carrier.CarrierParticipant.rate`).

    Parameters
    ----------
    params : FrictionTrialParams
        Device, controller chain, scene and task of this trial.
    participant : CarrierParticipant
        Who performs it.
    rng : numpy.random.Generator
        The trial's own generator: the planned path (lift height, pace; the answers' perceptual
        and rating noise come after, from the same generator).
    kind : {"virtual", "real"}
        Through the haptic arm, or with the real object (no device).
    reference : dict, optional
        Measures of the real trial before this virtual one: the comparison measures
        (``effort_ratio``, ``profile_mismatch``) are computed against it, and are NaN without
        it.

    Returns
    -------
    TrialRecord
        Samples of :data:`~study.tasks.pick_and_place.fields.FRICTION_STATE_FIELDS`, measures
        of :data:`~study.tasks.pick_and_place.fields.FRICTION_MEASURES`.
    """
    if kind not in ("virtual", "real"):
        raise ValueError(f"kind must be 'virtual' or 'real', found {kind!r}")
    if kind == "real":
        reach, n, status = _plan(params, participant, rng)
        table, placed = _run_real(params, participant, reach, n)
        return _record(params, "real", None, reach, (status, table, placed, 0))
    return simulate_batch([params], participant, [rng], [reference])[0]


def simulate_batch(params: list[FrictionTrialParams], participant: CarrierParticipant,
                   rngs: list[np.random.Generator],
                   references: list[dict[str, float] | None]) -> list[TrialRecord]:
    """Simulate virtual trials of one participant in lockstep batches.

    The trials are physically independent (each its own arm, scene and planned path); those
    with the same arm, scene, task and controller structure (:func:`_batch_key`) run as one
    batch, each with its own chain parameters. Every trial's result is what
    :func:`simulate` gives for it alone, to rounding (the batch evaluates some of a trial's
    arithmetic through other routines: Pinocchio's batched dynamics).

    Parameters
    ----------
    params : list of FrictionTrialParams
        The trials' parameters.
    participant : CarrierParticipant
        Who performs them.
    rngs : list of numpy.random.Generator
        Each trial's own generator (as for :func:`simulate`).
    references : list of dict or None
        Measures of the real trial before each one.

    Returns
    -------
    list of TrialRecord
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
    return [_record(p, "virtual", reference, plan[0], run)
            for p, reference, plan, run in zip(params, references, plans, runs)]


def _plan(params: FrictionTrialParams, participant: CarrierParticipant,
          rng: np.random.Generator) -> tuple[object, int, str]:
    """The trial's planned path (drawn from its generator), its number of ticks and its status
    so far (``time_limit`` when the movement and hold outlast the limit)."""
    env, task = params.environment, params.task
    period = params.controller.period_s
    start, via, end = scene_path(env, task)
    reach = participant.reach(start, via, end, rng, task.movement_time_range_s,
                              object_mass=env.object_mass, gravity=env.gravity,
                              substeps=params.device.substeps)
    n = round((reach.duration + task.hold_s) / period)
    t_max = round(task.time_limit_s / period)
    if n > t_max:
        return reach, t_max, "time_limit"
    return reach, n, "ok"


def _record(params: FrictionTrialParams, kind: str, reference: dict[str, float] | None, reach,
            run: tuple[str, np.ndarray, bool, int]) -> TrialRecord:
    """Samples and measures of a simulated trial."""
    status, table, placed, saturated_ticks = run
    ctrl, env = params.controller, params.environment
    period = ctrl.period_s
    movement_ticks = round(reach.duration / period)
    direction = 1.0 if env.end > env.start else -1.0
    measures = _measures(table, period, movement_ticks, reach.duration, placed, kind == "real",
                         saturated_ticks, direction, reference)
    samples = {name: table[i] for i, (name, _) in enumerate(FRICTION_STATE_FIELDS)}
    return TrialRecord(status, ctrl.period_ns, samples, measures)
