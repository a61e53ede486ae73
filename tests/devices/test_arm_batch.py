"""Tests of ArmBatch (study.devices.arm_batch): n arms stepped in lockstep.

The reference is n separate ArmDevices, each one arm of a batch of its own (its stepping and
sensing, tested in test_arm.py against independent references), with one sub-step each, stepped
with step, read with sample, handle_position and handle_jacobian, and driven by the same inputs
as the batch: the arms of one batch do not mix, whether all, some or none of them are active,
diverged or reading their handle motion.
"""

from __future__ import annotations

import numpy as np
import pytest

from study.devices.arm import ArmDevice
from study.devices.arm_batch import ArmBatch
from study.devices.arm_config import load_arm_config
from study.devices.models import shipped_models_dir

MODELS = ("virtuose_6d_positioning", "redundant_7dof", "phantom_premium")
PERIOD = 1e-3
HAND_MASS = 0.3          # kg
FILTER_HZ = 50.0
TOL = 1e-12              # rad, rad/s, m, m/s


def _device(name: str, filter_hz: float | None = FILTER_HZ,
            **overrides) -> tuple[ArmDevice, float]:
    """A device with one sub-step per call and a hand mass, and the model's own sub-step, s."""
    cfg = load_arm_config(shipped_models_dir() / f"{name}.yaml", **overrides)
    dev = ArmDevice(cfg.model_copy(update={"substeps": 1}), filter_hz)
    dev.add_handle_mass(HAND_MASS)
    return dev, PERIOD / cfg.substeps


def _starts(dev: ArmDevice, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n postures near home and joint speeds up to 1 rad/s, (n, dof) each."""
    rng = np.random.default_rng(seed)
    home = np.array(dev.config.home)
    return home + rng.uniform(-0.3, 0.3, (n, dev.n)), rng.uniform(-1.0, 1.0, (n, dev.n))


def _twins(name: str, n: int, seed: int, **options):
    """A batch of n arms and n reference devices at the same n start states."""
    dev, h = _device(name, **options)
    q0, qd0 = _starts(dev, n, seed)
    batch = ArmBatch(dev, n)
    batch.reset(q0, qd0)
    singles = []
    for i in range(n):
        single, _ = _device(name, **options)
        single.reset(q0[i], qd0[i])
        singles.append(single)
    return batch, singles, h


def _assert_same(batch: ArmBatch, singles: list[ArmDevice], arms=None) -> None:
    arms = range(batch.n) if arms is None else arms
    q, qd = batch.q, batch.qd
    for i in arms:
        np.testing.assert_allclose(q[i], singles[i].q, rtol=0, atol=TOL)
        np.testing.assert_allclose(qd[i], singles[i].qd, rtol=0, atol=TOL)


class _Drive:
    """Per-arm inputs from the reference devices' readings: a joint damper on the velocity
    estimate plus a torque bias, and a hand spring-damper pulling each handle to its own target
    (a few cm from where it starts)."""

    def __init__(self, singles: list[ArmDevice], seed: int) -> None:
        rng = np.random.default_rng(seed)
        n, dof = len(singles), singles[0].n
        self.bias = rng.uniform(-0.02, 0.02, (n, dof))
        self.targets = np.array([s.handle_position() for s in singles])
        self.targets += rng.uniform(-0.03, 0.03, (n, 3))
        self.stiffness = rng.uniform(100.0, 300.0, n)[:, None]   # N/m

    def torque(self, qd_estimated: np.ndarray) -> np.ndarray:
        return self.bias - 0.002 * qd_estimated

    def force(self, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        return self.stiffness * (self.targets - position) - 2.0 * velocity


# Joint springs (none of the shipped models has any) about a posture off home, and the raw
# backward difference for a velocity estimate.
SPRINGS = {"stiffness": (2.0, 3.0, 1.5), "rest_angle": (0.1, -0.2, 0.15), "filter_hz": None}


@pytest.mark.parametrize(("name", "options"), [(name, {}) for name in MODELS]
                         + [("virtuose_6d_positioning", SPRINGS)],
                         ids=[*MODELS, "virtuose_springs_unfiltered"])
def test_non_interference_batch_equals_separate_devices(name, options):
    """Non-interference, not a correctness reference; against n ArmDevices with one sub-step each (step, sample, handle_position,
    handle_jacobian @ qd), given the batch's inputs: q, qd, the encoder readings and velocity
    estimates, and the handle motion agree to 1e-12 over 300 sub-steps, free handle for the
    first 20, the batch's handle motion read before every other step (its Jacobians reused by
    the step) and between them not; on the three shipped arms, and on the Virtuose with joint
    springs and an unfiltered velocity estimate."""
    n = 5
    batch, singles, h = _twins(name, n, seed=MODELS.index(name), **options)
    drive = _Drive(singles, seed=10 + MODELS.index(name))
    got, expected = [], []   # per step: q, qd, q_measured, qd_estimated, position, velocity

    def record(values, q, qd, qm, qd_est, position, velocity):
        values.append(np.concatenate([np.ravel(x) for x in (q, qd, qm, qd_est, position,
                                                            velocity)]))

    for k in range(300):
        readings = [s.sample() for s in singles]
        q_measured, qd_estimated = batch.sample()
        tau = drive.torque(np.array([r[1] for r in readings]))
        force = None
        if k % 2 == 0 or k < 20:
            motion = [(s.handle_position(), s.handle_jacobian() @ s.qd) for s in singles]
            position, velocity = batch.handle_motion()
            record(got, batch.q, batch.qd, q_measured, qd_estimated, position, velocity)
            record(expected, [s.q for s in singles], [s.qd for s in singles],
                   [r[0] for r in readings], [r[1] for r in readings],
                   [m[0] for m in motion], [m[1] for m in motion])
            if k >= 20:
                force = drive.force(position.copy(), velocity.copy())
        elif k >= 20:   # no handle_motion: the step takes its first stage's Jacobian itself
            force = drive.force(np.array([s.handle_position() for s in singles]),
                                np.array([s.handle_jacobian() @ s.qd for s in singles]))
        for i, s in enumerate(singles):
            assert s.step(tau[i], None if force is None else force[i], h)
        assert batch.step(tau, force, h).all()
    _assert_same(batch, singles)
    np.testing.assert_allclose(np.array(got), np.array(expected), rtol=0, atol=TOL)
    assert not batch.diverged.any()
    np.testing.assert_allclose(batch.time, 300 * h, rtol=1e-12)
    # The arms did move apart and the hand pulled.
    assert np.ptp(batch.q, axis=0).max() > 0.1
    assert np.abs(batch.qd).max() > 0.05


@pytest.mark.parametrize("name", ["virtuose_6d_positioning", "phantom_premium"])
def test_inactive_arm_keeps_its_state_and_resumes(name):
    """Reference: an inactive arm's state, time and encoder readings do not change; the active
    arms follow their reference devices, and the paused arm, once active again, follows a
    reference device that simply was not stepped while it was paused."""
    n = 4
    batch, singles, h = _twins(name, n, seed=20)
    drive = _Drive(singles, seed=21)
    active = np.ones(n, dtype=bool)
    force = np.zeros((n, 3))
    for k in range(120):
        paused = 40 <= k < 80
        active[1] = not paused
        q_before, qd_before, time_before = batch.q, batch.qd, batch.time
        qm_before = batch.sample()[0][1].copy() if paused else None
        if k % 2 == 0:   # else the force is held and the step takes all its Jacobians
            position, velocity = batch.handle_motion()
            force = drive.force(position.copy(), velocity.copy())
        tau = drive.torque(batch.qd)
        for i, s in enumerate(singles):
            if active[i]:
                assert s.step(tau[i], force[i], h)
        assert batch.step(tau, force, h, active).all()
        if paused:
            np.testing.assert_array_equal(batch.q[1], q_before[1])
            np.testing.assert_array_equal(batch.qd[1], qd_before[1])
            assert batch.time[1] == time_before[1]
            q_measured, _ = batch.sample()
            np.testing.assert_array_equal(q_measured[1], qm_before)
        _assert_same(batch, singles)
    assert batch.time[1] == pytest.approx(80 * h, rel=1e-12)


@pytest.mark.parametrize("name", ["virtuose_6d_positioning", "phantom_premium"])
def test_diverging_arm_is_reported_and_frozen(name):
    """Reference: IEEE arithmetic (an infinite torque makes the state non-finite within the
    step, 1e300 N m overflows it within a few) and the reference devices for the other arms: a
    diverging arm is reported not alive, keeps its last finite state and stays frozen after the
    torque is gone; the other arms are unaffected; reset revives it."""
    n = 4
    batch, singles, h = _twins(name, n, seed=30)
    drive = _Drive(singles, seed=31)
    blown = {2: np.inf, 3: 1e300}
    frozen = {}
    for k in range(40):
        position, velocity = batch.handle_motion()
        force = drive.force(position.copy(), velocity.copy())
        tau = drive.torque(batch.qd)
        if 10 <= k < 20:
            for i, value in blown.items():
                tau[i] = value
        q_before, qd_before = batch.q, batch.qd
        for i in (0, 1):
            assert singles[i].step(tau[i], force[i], h)
        alive = batch.step(tau, force, h)
        for i in blown:
            if not alive[i] and i not in frozen:
                frozen[i] = (q_before[i], qd_before[i])
        assert alive[:2].all()
        np.testing.assert_array_equal(alive, ~batch.diverged)
        _assert_same(batch, singles, arms=(0, 1))
    assert sorted(frozen) == [2, 3]
    assert np.isfinite(batch.q).all() and np.isfinite(batch.qd).all()
    for i, (q, qd) in frozen.items():
        np.testing.assert_array_equal(batch.q[i], q)
        np.testing.assert_array_equal(batch.qd[i], qd)
    q_measured, qd_estimated = batch.sample()
    assert np.isfinite(q_measured).all() and np.isfinite(qd_estimated).all()
    batch.reset(singles[0].q)
    assert not batch.diverged.any()
    assert batch.step(np.zeros((n, batch.dof)), None, h).all()


def test_reset_broadcasts_and_model_is_a_snapshot():
    """Reference: a device with the same hand mass. reset((dof,)) puts every arm at the same
    state, which then moves identically; a mass added to the device after the batch was built
    does not reach the batch (the device itself then moves with it). The arrays the batch hands
    out of its buffers are read-only."""
    dev, h = _device("virtuose_6d_positioning")
    reference, _ = _device("virtuose_6d_positioning")
    batch = ArmBatch(dev, 3)
    dev.add_handle_mass(1.0)
    q0, qd0 = _starts(reference, 1, seed=40)
    batch.reset(q0[0], qd0[0])
    for device in (reference, dev):
        device.reset(q0[0], qd0[0])
    force = np.array([1.0, -0.5, 2.0])
    for _ in range(50):
        for device in (reference, dev):
            assert device.step(np.array([0.01, 0.0, -0.01]), force, h)
        batch.step(np.tile([0.01, 0.0, -0.01], (3, 1)), np.tile(force, (3, 1)), h)
    q = batch.q
    np.testing.assert_array_equal(q[0], q[1])
    np.testing.assert_array_equal(q[0], q[2])
    np.testing.assert_allclose(q[0], reference.q, rtol=0, atol=TOL)
    assert np.abs(dev.q - reference.q).max() > 1e-4
    with pytest.raises(ValueError):
        batch.reset(np.zeros((2, 3)))
    alive = batch.step(np.zeros((3, 3)), None, h)
    for array in (alive, *batch.sample(), *batch.handle_motion()):
        assert not array.flags.writeable


def test_a_step_with_no_live_arm_changes_nothing():
    """Reference: the documented mask: with every arm inactive (the last trials of a batch have
    ended) a step with a hand force integrates nothing and reports every arm alive."""
    dev, h = _device("virtuose_6d_positioning")
    batch = ArmBatch(dev, 3)
    q0 = batch.q
    alive = batch.step(np.zeros((3, dev.n)), np.ones((3, 3)), h, np.zeros(3, dtype=bool))
    assert alive.all()
    np.testing.assert_array_equal(batch.q, q0)
