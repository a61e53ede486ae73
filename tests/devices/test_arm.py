"""Tests of the simulated arms (study.devices.arm, study.devices.arm_batch) on all shipped models.

Every reference is independent of the code under test: conservation of mechanical energy, the
work-energy theorem (work of constant torques and forces = tau . dq + f . dp), dissipation equal
to the integral of qd' B qd, an adaptive high-order integrator (scipy DOP853) on the same
equations of motion, Pinocchio's RNEA against its ABA / constrained forward dynamics and CRBA,
finite differences of the handle position, the analytic step response of a first-order low-pass,
and plain arithmetic on quantisation and saturation.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson, solve_ivp

from study.devices.arm import ArmDevice
from study.devices.arm_batch import ArmBatch
from study.devices.models import shipped_models_dir
from tests.helpers import IDEAL_ACTUATORS

MODELS = ("phantom_premium", "virtuose_6d_positioning", "redundant_7dof")
PERIOD = 1e-3


def _device(name: str, velocity_filter_hz: float | None = None, **overrides) -> ArmDevice:
    """The shipped model with ideal actuators unless ``overrides`` say otherwise."""
    return ArmDevice.from_file(shipped_models_dir() / f"{name}.yaml", velocity_filter_hz,
                               **{**IDEAL_ACTUATORS, **overrides})


def _frictionless(name: str, **overrides) -> ArmDevice:
    n = len(_device(name).config.joints)
    return _device(name, viscous_friction=(0.0,) * n, damping=(0.0,) * n, **overrides)


def _start(dev: ArmDevice, seed: int) -> None:
    """Reset to a random posture near home, joint speeds up to 2 rad/s."""
    rng = np.random.default_rng(seed)
    home = np.array(dev.config.home)
    dev.reset(home + rng.uniform(-0.3, 0.3, dev.n), rng.uniform(-2.0, 2.0, dev.n))


def _energy(dev: ArmDevice) -> float:
    return dev.kinetic_energy() + dev.potential_energy()


def _run(dev: ArmDevice, duration: float, tau=None, force=None):
    """Step for ``duration``; total and kinetic energy and velocity after every period (index 0:
    the start)."""
    steps = round(duration / PERIOD)
    tau = np.zeros(dev.n) if tau is None else tau
    energy = np.empty(steps + 1)
    kinetic = np.empty(steps + 1)
    qd = np.empty((steps + 1, dev.n))
    for k in range(steps + 1):
        if k:
            assert dev.step(tau, force, PERIOD)
        kinetic[k] = dev.kinetic_energy()
        energy[k], qd[k] = kinetic[k] + dev.potential_energy(), dev.qd
    return energy, kinetic, qd


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize(("variant", "duration"), [("no_gravity", 2.0), ("gravity", 3.0),
                                                   ("gravity_and_springs", 2.0)])
def test_energy_conserved_without_dissipation(name, variant, duration):
    """Reference: conservation of kinetic + potential (gravity, joint springs) energy of a
    conservative mechanical system with no input: E(t) = E(0), over 2-3 s at 1 kHz with the
    model's sub-steps, to 1e-5 of the largest kinetic energy reached."""
    overrides = {}
    if variant == "no_gravity":
        overrides["gravity"] = (0.0, 0.0, 0.0)
    dev = _frictionless(name, **overrides)
    if variant == "gravity_and_springs":
        # Springs of 5 Hz per joint about a rest posture off home.
        diag = np.diag(dev.mass_matrix(dev.config.home))
        dev = _frictionless(name, stiffness=tuple(diag * (2 * np.pi * 5.0) ** 2),
                            rest_angle=tuple(np.array(dev.config.home) + 0.2))
    _start(dev, seed=MODELS.index(name))
    energy, kinetic, _ = _run(dev, duration)
    assert np.abs(energy - energy[0]).max() < 1e-5 * kinetic.max()


@pytest.mark.parametrize("name", MODELS)
def test_friction_dissipates_energy_monotonically_and_exactly(name):
    """Reference: dE/dt = -qd' B qd for viscous friction and damping B (the sidecar's values),
    so E decreases monotonically and E(0) - E(T) = integral of qd' B qd dt (Simpson's rule)."""
    dev = _device(name)
    _start(dev, seed=10 + MODELS.index(name))
    energy, kinetic, qd = _run(dev, 2.0)
    b = np.array(dev.config.viscous_friction) + np.array(dev.config.damping)
    power = (qd**2 * b).sum(axis=1)
    dissipated = simpson(power, dx=PERIOD)
    assert dissipated > 0.5 * kinetic[0]
    assert np.diff(energy).max() < 1e-9 * kinetic.max()
    assert energy[0] - energy[-1] == pytest.approx(dissipated, rel=1e-4)


@pytest.mark.parametrize("name", MODELS)
def test_work_of_held_torque_and_hand_force_equals_energy_change(name):
    """Reference: work-energy theorem for inputs held constant: a constant joint torque does work
    tau . (q(T) - q(0)) and a constant world force at the handle f . (p(T) - p(0)); with no
    dissipation E(T) - E(0) equals their sum."""
    dev = _frictionless(name)
    _start(dev, seed=20 + MODELS.index(name))
    home = np.array(dev.config.home)
    m = dev.mass_matrix(home)
    jac = dev.handle_jacobian(home)
    endpoint_mass = np.linalg.inv(jac @ np.linalg.solve(m, jac.T))
    force = endpoint_mass @ np.array([0.5, -0.3, 0.8])          # about 1 m/s^2 at the handle
    tau = m @ np.resize([0.5, -0.4, 0.3], dev.n)                # about 0.5 rad/s^2 per joint
    q0, p0 = dev.q.copy(), dev.handle_position()
    energy, _, _ = _run(dev, 0.5, tau=tau, force=force)
    work = tau @ (dev.q - q0) + force @ (dev.handle_position() - p0)
    scale = (abs(tau @ (dev.q - q0)) + abs(force @ (dev.handle_position() - p0))
             + dev.kinetic_energy())
    assert abs(energy[-1] - energy[0] - work) < 1e-6 * scale


@pytest.mark.parametrize("name", MODELS)
def test_step_matches_adaptive_integrator(name):
    """Reference: scipy's DOP853 (rtol 1e-12) on qdd = forward_dynamics(q, qd, tau, f) with the
    inputs held, against 500 controller periods of step()."""
    dev = _device(name)
    _start(dev, seed=30 + MODELS.index(name))
    q0, qd0 = dev.q.copy(), dev.qd.copy()
    tau = 0.01 * np.resize([1.0, -0.5, 0.7], dev.n)
    force = np.array([0.2, 0.1, -0.3])
    n = dev.n

    def rhs(_t, y):
        return np.concatenate([y[n:], dev.forward_dynamics(y[:n], y[n:], tau, force)])

    sol = solve_ivp(rhs, (0.0, 0.5), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-12,
                    atol=1e-12)
    assert sol.success
    _run(dev, 0.5, tau=tau, force=force)
    np.testing.assert_allclose(dev.q, sol.y[:n, -1], rtol=0, atol=1e-7)
    np.testing.assert_allclose(dev.qd, sol.y[n:, -1], rtol=0, atol=1e-6)


def _states(dev: ArmDevice, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, dev.n), rng.uniform(-3.0, 3.0, dev.n),
               rng.uniform(-10.0, 10.0, dev.n))


@pytest.mark.parametrize("name", MODELS)
def test_inverse_and_forward_dynamics_agree(name):
    """Reference: Pinocchio's RNEA (inverse dynamics) against ABA or, for the closed chain, the
    KKT forward dynamics: forward_dynamics(q, qd, rnea(q, qd, qdd) - passive torque) = qdd; and
    RNEA against CRBA: rnea(q, qd, qdd) = M(q) qdd + nonlinear(q, qd), nonlinear(q, 0) = g(q)."""
    dev = _device(name)
    for q, qd, qdd in _states(dev, 25, seed=40 + MODELS.index(name)):
        tau = dev.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(dev.forward_dynamics(q, qd, tau - dev.passive_torque(q, qd)),
                                   qdd, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(tau, dev.mass_matrix(q) @ qdd + dev.nonlinear(q, qd),
                                   rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(dev.nonlinear(q, np.zeros(dev.n)), dev.gravity(q),
                                   rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", MODELS)
def test_mass_matrix_symmetric_positive_and_gives_kinetic_energy(name):
    """Reference: M is symmetric positive definite and 1/2 qd' M qd (CRBA) equals the kinetic
    energy summed over the bodies' spatial velocities plus the rotors' 1/2 J qd^2."""
    dev = _device(name)
    for q, qd, _ in _states(dev, 10, seed=50 + MODELS.index(name)):
        m = dev.mass_matrix(q)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-16)
        assert np.linalg.eigvalsh(m).min() > 0
        assert dev.kinetic_energy(q, qd) == pytest.approx(0.5 * qd @ m @ qd, rel=1e-12)


@pytest.mark.parametrize("name", MODELS)
def test_armature_included_in_mass_matrix(name):
    """Reference: the reflected rotor inertia eta^2 J_m of each motor adds to the diagonal of M
    in motor (device) coordinates: M(shipped) - M(no armature) = diag(armature)."""
    dev = _device(name)
    bare = _device(name, armature=(0.0,) * dev.n)
    for q, _, _ in _states(dev, 5, seed=60):
        np.testing.assert_allclose(dev.mass_matrix(q) - bare.mass_matrix(q),
                                   np.diag(dev.config.armature), rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", MODELS)
def test_handle_jacobian_matches_finite_differences(name):
    """Reference: central differences of handle_position, step 1e-6 rad."""
    dev = _device(name)
    eps = 1e-6
    for q, _, _ in _states(dev, 5, seed=70):
        columns = []
        for i in range(dev.n):
            dq = np.zeros(dev.n)
            dq[i] = eps
            columns.append((dev.handle_position(q + dq) - dev.handle_position(q - dq)) / (2 * eps))
        np.testing.assert_allclose(dev.handle_jacobian(q), np.column_stack(columns), rtol=0,
                                   atol=1e-9)


@pytest.mark.parametrize("name", MODELS)
def test_handle_motion_is_position_and_jacobian_times_velocity(name):
    """Reference: handle_position and handle_jacobian (Pinocchio) at the true state."""
    dev = _device(name)
    for q, qd, _ in _states(dev, 5, seed=71):
        dev.reset(q, qd)
        position, velocity = dev.handle_motion()
        scale = max(1.0, float(np.abs(dev.handle_jacobian(q) @ qd).max()))
        np.testing.assert_allclose(position, dev.handle_position(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(velocity, dev.handle_jacobian(q) @ qd, rtol=0,
                                   atol=1e-12 * scale)


@pytest.mark.parametrize("name", MODELS)
def test_hand_force_acts_through_jacobian_transpose(name):
    """Reference: principle of virtual work; a force f at the handle is the joint torque J^T f."""
    dev = _device(name)
    force = np.array([0.4, -0.7, 0.2])
    for q, qd, _ in _states(dev, 5, seed=80):
        tau = np.full(dev.n, 0.01)
        joint_torque = dev.handle_jacobian(q).T @ force
        np.testing.assert_allclose(dev.forward_dynamics(q, qd, tau, force),
                                   dev.forward_dynamics(q, qd, tau + joint_torque),
                                   rtol=1e-10, atol=1e-10)


def test_zero_hand_force_same_as_none():
    """Reference: a zero force does no work; None and zeros give the same trajectory."""
    a, b = _device("phantom_premium"), _device("phantom_premium")
    for dev in (a, b):
        _start(dev, seed=90)
    for _ in range(20):
        a.step(np.full(3, 0.01), None, PERIOD)
        b.step(np.full(3, 0.01), np.zeros(3), PERIOD)
    np.testing.assert_array_equal(a.q, b.q)


# -- sensing, saturation, divergence ---------------------------------------------------------


@pytest.mark.parametrize("name", MODELS)
def test_encoder_quantisation(name):
    """Reference: an encoder reports whole counts: q_measured / resolution is an integer and
    |q_measured - q| <= resolution / 2."""
    dev = _device(name)
    _start(dev, seed=100)
    res = np.array(dev.config.encoder_resolution)
    for _ in range(50):
        dev.step(np.zeros(dev.n), None, PERIOD)
        qm, _ = dev.sample()
        counts = qm / res
        np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
        assert (np.abs(qm - dev.q) <= res / 2 * (1 + 1e-9)).all()


def test_unfiltered_velocity_is_backward_difference_of_counts():
    """Reference: v(k) = (round(q(k) / r) - round(q(k-1) / r)) r / T."""
    dev = _device("phantom_premium")
    _start(dev, seed=110)
    res = np.array(dev.config.encoder_resolution)
    previous = np.round(dev.q / res) * res
    for _ in range(30):
        dev.step(np.zeros(3), None, PERIOD)
        qm, v = dev.sample()
        expected = (np.round(dev.q / res) * res - previous) / PERIOD
        np.testing.assert_allclose(v, expected, rtol=1e-12, atol=1e-9)
        previous = qm
    np.testing.assert_array_equal(dev.sample()[1], v)  # no time passed: estimate unchanged


def test_filtered_velocity_follows_first_order_step_response():
    """Reference: a first-order low-pass with cut-off f_c driven by a constant velocity w from
    rest reads w (1 - exp(-2 pi f_c t)) at the sample instants. The Virtuose spins about its yaw
    axis with upper arm up and forearm folded down along the axis, a relative equilibrium with
    constant yaw speed (gravity off, no friction), read through a fine encoder (q3 = 0: the
    forearm's absolute angle points it down)."""
    cutoff, w = 20.0, 1.3
    dev = _frictionless("virtuose_6d_positioning", velocity_filter_hz=cutoff,
                        gravity=(0.0, 0.0, 0.0), encoder_resolution=(1e-10,) * 3)
    dev.reset([0.0, np.pi / 2, 0.0], [w, 0.0, 0.0])
    for k in range(1, 101):
        dev.step(np.zeros(3), None, PERIOD)
        _, v = dev.sample()
        assert v[0] == pytest.approx(w * (1 - np.exp(-2 * np.pi * cutoff * k * PERIOD)),
                                     abs=1e-6)
        assert abs(v[1]) < 1e-6 and abs(v[2]) < 1e-6


@pytest.mark.parametrize("name", MODELS)
def test_saturation_clips_each_joint(name):
    """Reference: |tau| <= torque_limit per joint; torques within the limits pass unchanged."""
    dev = _device(name)
    limit = np.array(dev.config.torque_limit)
    np.testing.assert_array_equal(dev.saturate(100 * limit), limit)
    np.testing.assert_array_equal(dev.saturate(-100 * limit), -limit)
    np.testing.assert_array_equal(dev.saturate(0.3 * limit), 0.3 * limit)


@pytest.mark.parametrize("name", MODELS)
def test_divergence_is_reported_and_stops_integration(name):
    """Reference: IEEE arithmetic; a torque of 1e300 N m overflows the state to inf/nan."""
    dev = _device(name)
    assert dev.step(np.zeros(dev.n), None, PERIOD)
    assert not dev.step(np.full(dev.n, 1e300), None, PERIOD)
    assert dev.diverged
    frozen = dev.q.copy()
    assert not dev.step(np.zeros(dev.n), None, PERIOD)
    np.testing.assert_array_equal(dev.q, frozen)
    dev.reset()
    assert not dev.diverged and dev.step(np.zeros(dev.n), None, PERIOD)


@pytest.mark.parametrize("name", MODELS)
def test_batch_of_one_is_the_checked_path(name):
    """Reference: the checked public methods on a twin device. A batch of one arm built from the
    device (its sample, its handle_motion, whose Jacobian the next step reuses, and its step with
    the device's sub-steps) gives the states, encoder readings and handle motion of ``sample``,
    ``handle_position``, ``handle_jacobian @ qd`` and ``step``. The device's own state and step
    are a batch of one too, so for those this checks the sub-stepping and the input checks of
    ``ArmDevice.step``; the handle's position and velocity come from the device's separate
    Pinocchio calls."""
    checked = _device(name, 50.0)
    batch = ArmBatch(checked, 1)
    _start(checked, 3)
    batch.reset(checked.q, checked.qd)
    substeps = checked.config.substeps
    rng = np.random.default_rng(4)
    for _ in range(50):
        tau = rng.uniform(-0.2, 0.2, checked.n)
        force = rng.uniform(-2.0, 2.0, 3)
        q_b, qd_b = batch.sample()
        q_c, qd_c = checked.sample()
        np.testing.assert_array_equal(q_b[0], q_c)
        np.testing.assert_allclose(qd_b[0], qd_c, rtol=1e-13, atol=1e-13)
        position, velocity = batch.handle_motion()
        np.testing.assert_allclose(position[0], checked.handle_position(), rtol=0, atol=1e-15)
        np.testing.assert_allclose(velocity[0], checked.handle_jacobian() @ checked.qd,
                                   rtol=1e-12, atol=1e-15)
        for _ in range(substeps):
            assert batch.step(tau[None], force[None], PERIOD / substeps).all()
        assert checked.step(tau, force, PERIOD)
        np.testing.assert_allclose(batch.q[0], checked.q, rtol=0, atol=1e-13)
        np.testing.assert_allclose(batch.qd[0], checked.qd, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", MODELS)
def test_added_handle_mass_is_simulated_from_the_current_state(name):
    """Reference: conservation of energy, as in test_energy_conserved_without_dissipation, of
    the arm with a point mass at the handle: kinetic + potential energy computed with the mass
    (that of the links plus 1/2 m |v|^2 + m g z of the point) stays constant once it is added
    mid-motion, which it would not if the steps still simulated the arm without it; adding it
    leaves the state, time, encoder reading and velocity estimate as they were."""
    dev = _frictionless(name, velocity_filter_hz=50.0)
    _start(dev, seed=120 + MODELS.index(name))
    for _ in range(50):
        assert dev.step(np.zeros(dev.n), None, PERIOD)
    dev.sample()
    before = (dev.q, dev.qd, dev.q_measured, dev.qd_estimated)
    time = dev.time
    dev.add_handle_mass(0.5)
    for old, new in zip(before, (dev.q, dev.qd, dev.q_measured, dev.qd_estimated)):
        np.testing.assert_array_equal(new, old)
    assert dev.time == time
    energy, kinetic, _ = _run(dev, 1.0)
    assert np.abs(energy - energy[0]).max() < 1e-5 * kinetic.max()


@pytest.mark.parametrize("substeps", [1, 3])
@pytest.mark.parametrize("name", MODELS)
def test_a_step_in_a_grip_is_its_parts_through_step(name, substeps):
    """Reference: the grip written out with the checked public methods on a twin device, part by
    part: the handle's motion, the spring-damper force at the part's midpoint, ``step`` over the
    part. ``step_in_grip`` (one kernel on a closed chain, the same loop through ``step`` on a
    serial arm) gives the same state, bit for bit, with one RK4 sub-step to a part and three,
    through a divergence too (a torque of 1e300 N m): both stop there, at the same last finite
    state."""
    fused, parts = (_device(name, 50.0, substeps=substeps) for _ in range(2))
    for device in (fused, parts):
        _start(device, 5)
    anchor = fused.handle_position() + np.array([0.01, -0.005, 0.0])
    k, b, grips = 300.0, 2.0, 2
    rng = np.random.default_rng(6)
    for tick in range(60):
        tau = rng.uniform(-0.2, 0.2, fused.n) * (1e300 if tick == 50 else 1.0)
        alive = fused.step_in_grip(tau, anchor, k, b, PERIOD, grips)
        h = PERIOD / grips
        for _ in range(grips):
            x, v = parts.handle_motion()
            if not parts.step(tau, -(k * (x + v * (h / 2.0) - anchor) + b * v), h):
                break
        assert alive == (not parts.diverged) == (tick < 50)
        np.testing.assert_array_equal(fused.q, parts.q)
        np.testing.assert_array_equal(fused.qd, parts.qd)
        assert fused.time == parts.time
