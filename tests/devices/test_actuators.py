"""Tests of an arm's actuators (study.devices.arm_batch.ArmBatch): the command delay and the
amplifiers' lag of ``command_delay_samples`` and ``amplifier_bandwidth_hz``.

The reference is a batch with ideal actuators driven by the torques the actuators should
deliver, computed independently: the command sequence shifted by the delay (the first command
before it: the actuators start as if the controller had given it before the trial), and the
first-order lag's exact mean over each sub-step from its closed form ``u + (x0 - u)
e^(-t / tau)`` for a command ``u`` held from ``t = 0`` with the output at ``x0``. A batch with
the actuators and its reference must then move identically (the same arithmetic on the same
torques).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.devices.arm import ArmDevice
from study.devices.arm_batch import ArmBatch
from study.devices.arm_config import load_arm_config
from study.devices.models import shipped_models_dir
from tests.helpers import IDEAL_ACTUATORS

MODELS = ("virtuose_6d_positioning", "redundant_7dof", "phantom_premium")
PERIOD = 1e-3
TICKS = 40


def _batch(name: str, n: int, **actuators) -> tuple[ArmBatch, ArmDevice]:
    """A batch of the shipped model with the given actuators (ideal ones otherwise)."""
    cfg = load_arm_config(shipped_models_dir() / f"{name}.yaml", **{**IDEAL_ACTUATORS, **actuators})
    device = ArmDevice(cfg, 50.0)
    batch = ArmBatch(device, n)
    rng = np.random.default_rng(7)
    home = np.array(cfg.home)
    batch.reset(home + rng.uniform(-0.2, 0.2, (n, device.n)))
    return batch, device


def _commands(device: ArmDevice, n: int) -> np.ndarray:
    """A torque command per tick and arm, (TICKS, n, dof), well inside the limits."""
    limit = np.asarray(device.config.torque_limit)
    return np.random.default_rng(3).uniform(-0.2, 0.2, (TICKS, n, device.n)) * limit


@pytest.mark.parametrize("name", MODELS)
def test_a_delayed_command_is_the_command_of_that_many_periods_ago(name):
    n, delay = 3, 2
    delayed, device = _batch(name, n, command_delay_samples=delay)
    ideal, _ = _batch(name, n)
    substeps = device.config.substeps
    commands = _commands(device, n)
    for k in range(TICKS):
        delayed.sample()
        ideal.sample()
        late = commands[k - delay] if k >= delay else commands[0]
        for _ in range(substeps):
            delayed.step(commands[k], None, PERIOD / substeps)
            ideal.step(late, None, PERIOD / substeps)
    assert np.array_equal(delayed.q, ideal.q) and np.array_equal(delayed.qd, ideal.qd)
    delayed.reset()  # the commands waiting are forgotten: the next one fills them again
    for k in (5, 6):
        delayed.sample()
        delayed.step(commands[k], None, PERIOD)
    held, _ = _batch(name, n)
    held.reset()
    for _ in range(2):
        held.sample()
        held.step(commands[5], None, PERIOD)
    assert np.array_equal(delayed.q, held.q) and np.array_equal(delayed.qd, held.qd)


@pytest.mark.parametrize("name", MODELS)
def test_the_amplifiers_deliver_the_exact_mean_of_their_first_order_lag(name):
    n, bandwidth = 2, 400.0
    tau = 1.0 / (2.0 * math.pi * bandwidth)
    lagged, device = _batch(name, n, amplifier_bandwidth_hz=bandwidth)
    ideal, _ = _batch(name, n)
    substeps = device.config.substeps
    h = PERIOD / substeps
    commands = _commands(device, n)
    output = commands[0].copy()  # the amplifiers' torque at the sub-step's start
    for k in range(TICKS):
        lagged.sample()
        ideal.sample()
        for _ in range(substeps):
            u = commands[k]
            # closed form over the sub-step: x(t) = u + (x0 - u) e^(-t/tau)
            mean = u + (output - u) * (tau / h) * (1.0 - math.exp(-h / tau))
            output = u + (output - u) * math.exp(-h / tau)
            lagged.step(u, None, h)
            ideal.step(mean, None, h)
    np.testing.assert_allclose(lagged.q, ideal.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(lagged.qd, ideal.qd, rtol=0, atol=1e-10)


def test_with_a_grip_the_delay_and_the_lag_hold_too():
    """``step_in_grip`` (the transparency task's advance) takes its torque through the same
    actuators: a delayed and lagged batch equals an ideal one driven by the lagged torque of
    the shifted commands."""
    name, n, bandwidth, delay = "phantom_premium", 2, 300.0, 1
    tau = 1.0 / (2.0 * math.pi * bandwidth)
    real, device = _batch(name, n, command_delay_samples=delay, amplifier_bandwidth_hz=bandwidth)
    ideal, _ = _batch(name, n)
    substeps, grips = device.config.substeps, 4
    h = PERIOD / grips / substeps
    x0 = real.handle_motion()[0].copy()
    commands = _commands(device, n)
    output = commands[0].copy()
    k_grip, b_grip = np.full(n, 300.0), np.full(n, 2.0)
    for k in range(TICKS):
        real.sample()
        ideal.sample()
        real.step_in_grip(commands[k], x0, k_grip, b_grip, PERIOD / grips, grips, substeps)
        u = commands[k - delay] if k >= delay else commands[0]
        for part in range(grips):
            xs, vs = ideal.handle_motion()
            force = -(k_grip[:, None] * (xs + vs * (PERIOD / grips / 2.0) - x0)
                      + b_grip[:, None] * vs)
            for _ in range(substeps):
                mean = u + (output - u) * (tau / h) * (1.0 - math.exp(-h / tau))
                output = u + (output - u) * math.exp(-h / tau)
                ideal.step(mean, force, h)
    np.testing.assert_allclose(real.q, ideal.q, rtol=0, atol=1e-12)


def test_an_arm_held_by_gravity_compensation_starts_at_rest():
    """Reference: Newton (the test of the ideal arm in tests/control/test_controllers.py). With
    the shipped 7-DOF arm's delay and lag, the torque that holds the arm against gravity is
    there from the start: the arm stays where it was, as with ideal actuators (an empty delay
    line would let it sag at centimetres per second)."""
    cfg = load_arm_config(shipped_models_dir() / "redundant_7dof.yaml")
    assert cfg.command_delay_samples and cfg.amplifier_bandwidth_hz
    device = ArmDevice(cfg, None)
    batch = ArmBatch(device, 1)
    batch.reset()
    hold = device.gravity(np.asarray(cfg.home))
    for _ in range(50):
        batch.sample()
        for _ in range(cfg.substeps):
            batch.step(hold[None, :], None, PERIOD / cfg.substeps)
    assert np.abs(batch.qd).max() < 1e-9 and np.abs(batch.q - cfg.home).max() < 1e-9


def test_stepping_without_sampling_still_takes_the_commands():
    """The first period opens at :meth:`reset`; a caller that steps without sampling opens the
    next ones with ``next_period`` and gets its commands through the delay."""
    n, delay = 1, 1
    real, device = _batch("phantom_premium", n, command_delay_samples=delay)
    ideal, _ = _batch("phantom_premium", n)
    commands = _commands(device, n)
    for k in range(5):
        real.next_period()
        real.step(commands[k], None, PERIOD)
        ideal.step(commands[k - 1] if k else commands[0], None, PERIOD)
    assert np.array_equal(real.q, ideal.q)


@pytest.mark.parametrize("field, value, fragment", [
    ("command_delay_samples", -1, "greater than or equal to 0"),
    ("command_delay_samples", 1.5, "valid integer"),
    ("amplifier_bandwidth_hz", 0.0, "greater than 0"),
])
def test_bad_actuator_parameters_are_refused(field, value, fragment):
    with pytest.raises(ValueError, match=fragment):
        load_arm_config(shipped_models_dir() / "phantom_premium.yaml", **{field: value})


def test_an_arm_devices_step_is_one_period_of_its_actuators():
    """``ArmDevice.step`` covers one controller period, sampled or not: with a delay of one
    period its second step moves the arm with its first command."""
    cfg = load_arm_config(shipped_models_dir() / "redundant_7dof.yaml",
                          command_delay_samples=1, amplifier_bandwidth_hz=None)
    ideal_cfg = cfg.model_copy(update={"command_delay_samples": 0})
    delayed, ideal = ArmDevice(cfg, None), ArmDevice(ideal_cfg, None)
    commands = _commands(delayed, 1)[:3, 0]
    for k, command in enumerate(commands):
        assert delayed.step(command, None, PERIOD)
        assert ideal.step(commands[k - 1] if k else command, None, PERIOD)
    assert np.array_equal(delayed.q, ideal.q) and np.array_equal(delayed.qd, ideal.qd)
