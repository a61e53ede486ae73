"""Cost of the friction study's trial loop against the library calls it cannot avoid.

A session simulates a participant's virtual trials in lockstep batches (one batch for the 16
virtual trials of a participant of protocols/friction_compensation.yaml, their real trials
first). For that batch, and for one trial of condition C8 alone (a batch of one), this prints:

- the bare library calls a simulated controller step of one trial needs, each with its count
  per step and its cost per single call measured in this process: the arm's RK4 (``pin.aba`` at
  each of the four stages of each sub-step, and the handle Jacobian at each stage for the hand
  force's joint torque ``J(q)^T f``; the first of them also gives the hand the handle's position
  and velocity), the controller's own Pinocchio calls for the protocol's chain (the handle
  Jacobian at the measured state, ``pin.computeGeneralizedGravity`` for a gravity compensation,
  ``pin.rnea`` on the gravity-free model for an inertia compensation), and the scene's pymunk
  calls (the coupling force set on the object and ``Space.step``, timed by replaying the C8
  trial's coupling forces on a fresh scene, so with the trial's contacts but without the scene's
  Python contact callbacks). The batch makes the same calls, the dynamics batched
  (``pin.abaInParallel``, ``pin.rneaInParallel``, cheaper per arm than single calls): the single
  calls' cost is the conservative floor;
- the Pinocchio and pymunk calls the loop really makes per trial step, counted in one run
  (setup included; a batched call counts once per arm), so that calls left out of the bare list
  are visible;
- the cost per trial step, the bare calls' cost and their ratio (rounds of bare calls, batch,
  bare calls, each round's ratio against the mean of the bare calls around it, the median
  round reported, so that the machine's drifting speed does not enter the ratio), the cost of one tick of the
  controller chain alone (one trial, and per trial in the batch), the cost of recording a trial
  as a session does, and the real-time factor with and without recording.

Run: .venv/bin/python benchmarks/trial_loop.py [--quick]
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pinocchio as pin
import pymunk

from study.control.chain import ControllerChain
from study.control.stage_configs import GravityCompensationConfig, ModelBasedCompensationConfig
from study.devices.arm import ArmDevice
from study.environments.pick_place import PickPlaceScene
from study.environments.pick_place_config import SCENE_X_AXIS, SCENE_Y_AXIS
from study.protocol import load_protocol, make_plan
from study.run.session import draw_participant, run_real_trials
from timing import best_of, per_call, recording_cost, sized

PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "friction_compensation.yaml"
_ROUNDS = sized(5, 1)
_COUNTED = ("aba", "abaInParallel", "computeFrameJacobian", "computeGeneralizedGravity", "rnea",
            "rneaInParallel", "forwardDynamics", "framesForwardKinematics", "crba",
            "nonLinearEffects")


def _handle_frame(model: pin.Model, name: str) -> int:
    """The handle frame's id, as the arm and the controller look it up (the body frame first)."""
    body = pin.FrameType.BODY
    return model.getFrameId(name, body) if model.existFrame(name, body) else model.getFrameId(name)


def _count_calls(trial: Callable[[], Any]) -> dict[str, int]:
    """Pinocchio and pymunk calls made by one run of ``trial``, by name."""
    counts = dict.fromkeys((*_COUNTED, "Space.step"), 0)
    originals = {name: getattr(pin, name) for name in _COUNTED}
    space_step = pymunk.Space.step

    def counted(name: str, fn: Callable) -> Callable:
        batched = name.endswith("InParallel")  # (threads, pool, q, ...): one column per arm

        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            counts[name] += args[2].shape[1] if batched else 1
            return fn(*args, **kwargs)
        return wrapper

    try:
        for name, fn in originals.items():
            setattr(pin, name, counted(name, fn))
        pymunk.Space.step = counted("Space.step", space_step)
        trial()
    finally:
        for name, fn in originals.items():
            setattr(pin, name, fn)
        pymunk.Space.step = space_step
    return counts


def main() -> None:
    protocol = load_protocol(PROTOCOL)
    task = protocol.task
    questions = list(protocol.questions)
    participant = draw_participant(protocol, 0)
    planned = make_plan(protocol).for_participant(0)
    # The session's real trials give each virtual trial its reference.
    _, pending = run_real_trials(protocol, participant, questions, planned, None)
    virtual = [t for _, t, _ in pending]
    references = [r for _, _, r in pending]
    batch_params = [protocol.trial_params(t.condition) for t in virtual]
    # the physics (the answers, drawn after it from the same generators, are not timed)
    simulate, simulate_batch = task.simulator(), task.batch_simulator()

    def batch():
        return simulate_batch(batch_params, participant,
                              [np.random.default_rng(t.seed) for t in virtual], references)

    batch_results = batch()
    batch_steps = sum(r.n_samples for r in batch_results)
    made = _count_calls(batch)

    condition = protocol.conditions[-1]
    params = protocol.trial_params(condition)
    ctrl, env = params.controller, params.environment

    def trial():
        return simulate(params, participant, np.random.default_rng(2), reference=references[0])

    result = trial()
    n = result.n_samples
    loop = best_of(trial, 3)

    # The simulated arm (the hand's mass at the handle) and the controller's model of it.
    substeps = params.device.substeps
    arm = ArmDevice(params.device.model_copy(update={"substeps": 1}), ctrl.velocity_filter_hz)
    arm.add_handle_mass(float(participant.traits["hand_mass"]))
    sim, sim_data = arm.model, arm.model.createData()
    controller_arm = ArmDevice(params.device, ctrl.velocity_filter_hz)
    ctl = controller_arm.model
    ctl_data = ctl.createData()
    kinetic = pin.Model(ctl)
    kinetic.gravity = pin.Motion.Zero()
    kinetic_data = kinetic.createData()
    frame = _handle_frame(sim, params.device.handle_frame)
    world = pin.LOCAL_WORLD_ALIGNED
    q = np.array(params.device.home, dtype=float) + 0.1  # device joints
    v = np.full(arm.n, 0.2)
    tau = np.full(arm.n, 0.1)
    # Pinocchio's coordinates theta = S q (a closed chain or remapped arm has more joints than
    # the device's: the Virtuose's drive joint) and the device torques placed on its motors
    theta, theta_d, tau_pin = arm.joint_map @ q, arm.joint_map @ v, arm._place @ tau
    closed = arm._constraint.shape[0] > 0
    constraint, loop_drift = arm._constraint, arm._constraint_drift
    gravity_stages = sum(isinstance(s, GravityCompensationConfig) for s in ctrl.chain)
    inertia_stages = sum(isinstance(s, ModelBasedCompensationConfig)
                         and (s.inertia_gain > 0.0 or s.coriolis) for s in ctrl.chain)

    # The scene: the trial's coupling forces replayed on a fresh scene. With the object's
    # collision type cleared the contacts are the same but the scene's callbacks do not run.
    samples = result.samples
    ex, ey = SCENE_X_AXIS, SCENE_Y_AXIS
    forces = []
    for k in range(n):
        f0, f1, f2 = (-float(samples[f"force_coupling_{a}_n"][k]) for a in "xyz")
        forces.append((f0 * ex[0] + f1 * ex[1] + f2 * ex[2], f0 * ey[0] + f1 * ey[1] + f2 * ey[2]))
    replay = PickPlaceScene(env)
    h_scene = ctrl.period_s / env.substeps

    def fresh_scene() -> None:
        replay.reset()
        replay.object_shape.collision_type = 0

    def replay_scene() -> None:
        body, space = replay.body, replay.space
        for f in forces:
            for _ in range(env.substeps):
                body.force = f
                space.step(h_scene)

    fresh_scene()
    path = []  # the object after each replayed tick; the trial records it at the next tick's start
    for f in forces[:-1]:
        for _ in range(env.substeps):
            replay.body.force = f
            replay.space.step(h_scene)
        path.append(tuple(replay.body.position))
    drift = float(np.abs(np.array(path) - np.column_stack(
        [samples["object_x_m"][1:], samples["object_y_m"][1:]])).max()) if path else 0.0
    body = replay.body
    timing_loop = per_call(lambda: None)  # the per-call overhead of per_call's own loop

    def cost(fn: Callable[[], Any]) -> float:
        return max(per_call(fn) - timing_loop, 0.0)

    def measure_bare() -> list[tuple[str, int, float, str]]:
        """(name, calls per step, cost per call in s, what for) of each bare library call."""
        scene_steps = best_of(replay_scene, 5, setup=fresh_scene) / (n * env.substeps)
        fresh_scene()
        force_set = cost(lambda: setattr(body, "force", (0.0, 1.0)))
        if closed:  # the loop as the constraint C theta_dd = 0
            dynamics = ("pin.forwardDynamics (closed chain)", 4 * substeps,
                        cost(lambda: pin.forwardDynamics(sim, sim_data, theta, theta_d, tau_pin,
                                                         constraint, loop_drift)),
                        "arm: constrained forward dynamics at each RK4 stage")
        else:
            dynamics = ("pin.aba", 4 * substeps,
                        cost(lambda: pin.aba(sim, sim_data, theta, theta_d, tau_pin)),
                        "arm: forward dynamics at each RK4 stage")
        return [
            dynamics,
            ("pin.computeFrameJacobian", 4 * substeps,
             cost(lambda: pin.computeFrameJacobian(sim, sim_data, theta, frame, world)),
             "arm: J(q)^T f_hand at each RK4 stage (the first: the hand's handle state too)"),
            ("pin.computeFrameJacobian", 1,
             cost(lambda: pin.computeFrameJacobian(ctl, ctl_data, theta, frame, world)),
             "controller: handle Jacobian and position at the measured state"),
            ("pin.computeGeneralizedGravity", gravity_stages,
             cost(lambda: pin.computeGeneralizedGravity(ctl, ctl_data, theta)),
             "controller: gravity compensation"),
            ("pin.rnea (gravity-free model)", inertia_stages,
             cost(lambda: pin.rnea(kinetic, kinetic_data, theta, theta_d, tau_pin)),
             "controller: inertia compensation M qdd + C qd"),
            ("pymunk Body.force (set)", env.substeps, force_set,
             "scene: the coupling force on the object (cleared by every step)"),
            ("pymunk Space.step", env.substeps, max(scene_steps - force_set, 0.0),
             "scene: replaying the trial's coupling forces (its contacts, no callbacks)"),
        ]

    # Rounds of bare calls, batch, bare calls: the machine's speed drifts (by half on this
    # shared machine, within seconds), so each round's ratio takes the batch against the mean
    # of the bare calls just before and just after it; the ratio reported is the median round.
    def bare_per_step(bare_list: list[tuple[str, int, float, str]]) -> float:
        return sum(count * each for _, count, each, _ in bare_list)

    rounds = []
    before = measure_bare()
    for _ in range(_ROUNDS):
        batch_time = best_of(batch, 1)
        after = measure_bare()
        rounds.append((batch_time / batch_steps / (0.5 * (bare_per_step(before) + bare_per_step(after))),
                       batch_time, before, after))
        before = after
    rounds.sort(key=lambda r: r[0])
    ratios = [r[0] for r in rounds]
    batch_ratio, batch_loop, before, after = rounds[len(rounds) // 2]
    bare_list = [(name, count, 0.5 * (each_before + each_after), what)  # the median round's
                 for (name, count, each_before, what), (_, _, each_after, _)
                 in zip(before, after)]
    bare = bare_per_step(bare_list) * n

    # The controller chain alone: one tick at the posture above, the object 1 mm below the
    # handle; one trial, and the 16 trials of the batch with their conditions' chains.
    chain = ControllerChain(ctrl, controller_arm, object_mass_kg=env.object_mass)
    x_o = controller_arm.handle_position(q) + np.array([0.0, 0.0, -0.001])
    v_o = np.array([0.05, 0.0, 0.0])
    chain_tick = cost(lambda: chain.compute(q, v, x_o, v_o))  # device joints
    trials = len(batch_params)
    chains = ControllerChain([p.controller for p in batch_params], controller_arm,
                             object_mass_kg=env.object_mass)
    qs, vs = np.tile(q, (trials, 1)), np.tile(v, (trials, 1))
    x_os, v_os = np.tile(x_o, (trials, 1)), np.tile(v_o, (trials, 1))
    batch_tick = cost(lambda: chains.compute(qs, vs, x_os, v_os)) / trials

    rec = recording_cost(task, result, 5)
    per_step = bare / n
    batch_sim_s = sum(r.duration_s for r in batch_results)

    sim_s = result.duration_s
    print(f"participant 1: {trials} virtual trials in one batch, {batch_steps} trial steps "
          f"({batch_sim_s:.1f} s simulated), status "
          + ", ".join(sorted({r.status for r in batch_results})))
    print(f"one trial alone: {condition.name}, {n} steps ({sim_s:.3f} s simulated), status "
          f"{result.status}")
    print("bare library calls per step (what a simulated step needs; cost per single call "
          "measured here):")
    for name, count, each, what in bare_list:
        print(f"  {name:30s} x{count:<2d} {each * 1e6:6.2f} us  {what}")
    if drift > 1e-9:
        print(f"  (the scene replay left the trial's object path by {drift:.1e} m)")
    print("calls the batch makes per trial step (setup included; batched calls per arm): "
          + ", ".join(f"{name} {count / batch_steps:.2f}" for name, count in made.items()
                      if count))
    print(f"bare calls per step          {per_step * 1e6:8.1f} us")
    print(f"batch: step per trial        {batch_loop / batch_steps * 1e6:8.1f} us")
    print(f"batch: step / bare calls     {batch_ratio:8.2f}   (target <= 3; median of "
          f"{len(ratios)} rounds, {ratios[0]:.2f} to {ratios[-1]:.2f})")
    print(f"batch: chain per trial tick  {batch_tick * 1e6:8.1f} us  (ControllerChain.compute "
          "alone)")
    print(f"alone: step                  {loop / n * 1e6:8.1f} us")
    print(f"alone: step / bare calls     {loop / n / per_step:8.2f}")
    print(f"alone: chain tick            {chain_tick * 1e6:8.1f} us")
    print(f"recording per step           {rec / n * 1e6:8.1f} us  (+{rec / n / (batch_loop / batch_steps):.0%} "
          "of the batch's step; target <= 25 %)")
    rt = batch_sim_s / batch_loop
    rt_rec = batch_sim_s / (batch_loop + rec / n * batch_steps)
    print(f"real-time factor (batch)     {rt:8.2f} x without recording, {rt_rec:.2f} x with "
          "(trial seconds simulated per second)")
    print(f"real-time factor (alone)     {sim_s / loop:8.2f} x without recording, "
          f"{sim_s / (loop + rec):.2f} x with")


if __name__ == "__main__":
    main()
