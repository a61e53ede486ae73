"""Tests of the controller chain (study.control) on the shipped arm models.

Every reference is independent of the code under test: the sidecar's friction values and the
closed-form joint-to-handle mapping from the URDF's link lengths, finite differences of the handle
position and of the kinetic energy (Lagrange's equations, Eq. 4 of 004 written out), the felt
damping measured in simulation against the Cartesian damping ``J^-T B J^-1``, the textbook step
response of a second-order system and of a first-order low-pass, hand-computed energy sums, and
the validation rules of the configuration schema. A batch of trials run in lockstep has the
single-trial chains of its configurations, fed the same inputs, for reference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError
from scipy.integrate import solve_ivp

from study.protocol import load_protocol
from study.control.chain import ControllerChain
from study.control.chain_config import ControllerChainConfig, chain_structure
from study.control.couplings import PDCoupling, SpringDamperCoupling
from study.control.filters import LowPass
from study.control.passivity import PassivityController
from study.control.stage_configs import (
    DamperCouplingConfig,
    LowPassConfig,
    ModelBasedCompensationConfig,
    PassivityControllerConfig,
    PDCouplingConfig,
    SpringDamperCouplingConfig,
)
from study.devices.arm import ArmDevice
from study.devices.models import shipped_models_dir
from study.tasks.pick_and_place.guide import HandleGuide
from tests.helpers import IDEAL_ACTUATORS, REPO

MODELS = ("phantom_premium", "virtuose_6d_positioning", "redundant_7dof")
PERIOD = 1e-3
L1 = L2 = 0.35  # Virtuose link lengths, m (virtuose_6d_positioning.urdf)


def _device(name: str = "virtuose_6d_positioning", velocity_filter_hz: float | None = 100.0,
            **overrides) -> ArmDevice:
    """The shipped model with ideal actuators unless ``overrides`` say otherwise."""
    return ArmDevice.from_file(shipped_models_dir() / f"{name}.yaml", velocity_filter_hz,
                               **{**IDEAL_ACTUATORS, **overrides})


def _chain(device: ArmDevice, *stages: dict,
           object_mass_kg: float | None = None) -> ControllerChain:
    config = ControllerChainConfig.model_validate({"rate_hz": 1000, "chain": list(stages)})
    return ControllerChain(config, device, object_mass_kg=object_mass_kg)


def _fd_jacobian(dev: ArmDevice, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    columns = []
    for i in range(dev.n):
        dq = np.zeros(dev.n)
        dq[i] = eps
        columns.append((dev.handle_position(q + dq) - dev.handle_position(q - dq)) / (2 * eps))
    return np.column_stack(columns)


_FRICTION_ONLY = {"inertia_gain": 0.0, "coriolis": False}


# -- model-based compensation (004, Eq. 4) ---------------------------------------------------


@pytest.mark.parametrize("name", MODELS)
def test_joint_friction_compensation_cancels_model_friction_exactly(name):
    """Reference: the sidecar's joint friction and damping B (closed form -B qd, the device's
    passive torque with no springs): with space 'joint' and mu = B the command is +B qd, so
    command + passive torque = 0, for random postures and velocities."""
    dev = _device(name)
    b = np.array(dev.config.viscous_friction) + np.array(dev.config.damping)
    chain = _chain(dev, {"stage": "model_based_compensation", "space": "joint", "mu": b.tolist(),
                         **_FRICTION_ONLY})
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, qd = rng.uniform(-1.0, 1.0, dev.n), rng.uniform(-3.0, 3.0, dev.n)
        out = chain.compute(q, qd)
        np.testing.assert_allclose(out.tau, b * qd, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(out.tau + dev.passive_torque(q, qd), 0.0, atol=1e-14)
        np.testing.assert_allclose(out.tau_damping, out.tau, rtol=0, atol=0)


def test_joint_at_handle_mu_of_3_kg_per_s_is_the_sidecar_friction_at_home():
    """Reference: virtuose_6d_positioning.yaml estimates its joint friction as 3 N s/m at the
    handle through each axis's lever at home, mu r^2: r1 = l1 (yaw), r2 = l1 (the shoulder
    lifts the handle on the upper arm; the forearm keeps its absolute angle), r3 = l2 (URDF
    link lengths). With space 'joint_at_handle' and mu = 3 kg/s on each axis the command
    cancels that friction at home for any velocity."""
    dev = _device()
    r = np.array([L1, L1, L2])
    np.testing.assert_allclose(dev.config.viscous_friction, 3.0 * r**2, rtol=1e-3)
    chain = _chain(dev, {"stage": "model_based_compensation", "space": "joint_at_handle",
                         "mu": [3.0, 3.0, 3.0], **_FRICTION_ONLY})
    rng = np.random.default_rng(2)
    for _ in range(10):
        qd = rng.uniform(-3.0, 3.0, 3)
        out = chain.compute(dev.config.home, qd)
        np.testing.assert_allclose(out.tau, 3.0 * r**2 * qd, rtol=1e-12)
        np.testing.assert_allclose(out.tau + dev.passive_torque(dev.config.home, qd), 0.0,
                                   atol=2e-3 * np.abs(qd).max())


@pytest.mark.parametrize("name, expected", [
    # the forearm's absolute angle: axes 1, 2, 3 move the handle along y, z, x on levers l1,
    # l1, l2, so mu |J_i|^2 on each axis is a damper of mu along its direction
    ("virtuose_6d_positioning", [[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0]]),
    # a motor at the elbow: qd = (vy, vz, vx - vz) / l, levers l, sqrt(2) l, l, power
    # 3 vy^2 + 6 vz^2 + 3 (vx - vz)^2: 9 N s/m upward, -3 N s/m between x and z
    ("virtuose_6d_positioning_serial", [[3.0, 0.0, -3.0], [0.0, 3.0, 0.0], [-3.0, 0.0, 9.0]]),
])
def test_joint_at_handle_damping_at_home_is_the_closed_form(name, expected):
    """Reference: the closed forms in the parameters (the handle Jacobian at home of each
    reading, by hand); the friction stage's torques, taken to the handle as J^-T tau for handle
    velocities v, agree with handle_damping(J) v."""
    from study.control.compensation import handle_damping

    dev = _device(name)
    jac = dev.handle_jacobian(dev.config.home)
    np.testing.assert_allclose(handle_damping(jac, [3.0] * 3, "joint_at_handle"), expected,
                               atol=1e-12)
    chain = _chain(dev, {"stage": "model_based_compensation", "space": "joint_at_handle",
                         "mu": [3.0, 3.0, 3.0], **_FRICTION_ONLY})
    for v in np.eye(3) * 0.2:
        out = chain.compute(dev.config.home, np.linalg.solve(jac, v))
        np.testing.assert_allclose(np.linalg.solve(jac.T, out.tau), np.asarray(expected) @ v,
                                   atol=1e-12)


@pytest.mark.parametrize("name", MODELS[:2])
def test_cartesian_mapping_is_diag_mu_at_any_posture(name):
    """Reference: definition, f = diag(mu) v at the handle whatever the posture."""
    from study.control.compensation import handle_damping

    dev = _device(name)
    rng = np.random.default_rng(4)
    for _ in range(5):
        jac = dev.handle_jacobian(rng.uniform(-0.5, 0.5, 3))
        np.testing.assert_allclose(handle_damping(jac, [1.0, 2.0, 3.0], "cartesian"),
                                   np.diag([1.0, 2.0, 3.0]), atol=1e-10)


@pytest.mark.parametrize("name", MODELS)
def test_cartesian_friction_compensation_is_a_handle_damper(name):
    """Reference: finite-difference handle Jacobian J_fd: the damping force is diag(mu) J_fd qd
    at the handle and the joint torques are J_fd^T of it."""
    dev = _device(name)
    mu = np.array([3.0, 1.5, 0.5])
    chain = _chain(dev, {"stage": "model_based_compensation", "mu": mu.tolist(),
                         **_FRICTION_ONLY})
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = np.array(dev.config.home) + rng.uniform(-0.4, 0.4, dev.n)
        qd = rng.uniform(-2.0, 2.0, dev.n)
        jac = _fd_jacobian(dev, q)
        out = chain.compute(q, qd)
        np.testing.assert_allclose(out.force_damping, mu * (jac @ qd), rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(out.tau, jac.T @ (mu * (jac @ qd)), rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(out.handle_velocity, jac @ qd, rtol=1e-7, atol=1e-9)


def _lagrange_torque(dev: ArmDevice, q, qd, qdd, h: float = 1e-5) -> np.ndarray:
    """d/dt dT/dqd - dT/dq by central differences of the kinetic energy (Eq. 4 without mu)."""
    n = dev.n

    def momentum(qq, vv):  # dT/dqd; T is quadratic in qd, so the difference is exact
        out = np.empty(n)
        for i in range(n):
            e = np.zeros(n)
            e[i] = 1.0
            out[i] = (dev.kinetic_energy(qq, vv + e) - dev.kinetic_energy(qq, vv - e)) / 2.0
        return out

    ddt = (momentum(q + h * qd, qd + h * qdd) - momentum(q - h * qd, qd - h * qdd)) / (2 * h)
    dtdq = np.empty(n)
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        dtdq[i] = (dev.kinetic_energy(q + e, qd) - dev.kinetic_energy(q - e, qd)) / (2 * h)
    return ddt - dtdq


@pytest.mark.parametrize("name", ["virtuose_6d_positioning", "phantom_premium"])
@pytest.mark.parametrize("gain", [1.0, 0.5])
def test_inertial_terms_follow_lagrange_with_the_filtered_acceleration(name, gain):
    """Reference: Eq. 4's d/dt dT/dqd - dT/dq from central differences of the kinetic energy
    alone (no Pinocchio dynamics algorithm), at the true acceleration of a velocity ramp, which
    the filtered backward difference reaches after its transient; inertia_gain scales only the
    acceleration part (the Coriolis part is the same Lagrange expression at qdd = 0)."""
    dev = _device(name)
    chain = _chain(dev, {"stage": "model_based_compensation", "inertia_gain": gain})
    rng = np.random.default_rng(4)
    q = np.array(dev.config.home) + rng.uniform(-0.4, 0.4, dev.n)
    qd0, qdd = rng.uniform(-1.0, 1.0, dev.n), rng.uniform(-5.0, 5.0, dev.n)
    for k in range(300):
        qd = qd0 + qdd * k * PERIOD
        out = chain.compute(q, qd)
    coriolis = _lagrange_torque(dev, q, qd, np.zeros(dev.n))
    inertial = _lagrange_torque(dev, q, qd, qdd) - coriolis
    expected = gain * inertial + coriolis
    np.testing.assert_allclose(out.tau_inertia, expected, rtol=1e-5,
                               atol=1e-6 * np.abs(expected).max())
    np.testing.assert_allclose(out.tau, out.tau_inertia, rtol=0, atol=0)


def _felt_damping(mu, axis: int, force: float = 0.1, duration: float = 0.6,
                  window: float = 0.2) -> float:
    """Push the Virtuose handle along world ``axis`` with a constant force while the hand holds
    the two other axes (stiff spring-damper about the start); force / steady speed, N s/m.

    The joint friction is ten times the sidecar's so the speed settles in about 0.2 s and the
    posture changes by a few millimetres only."""
    dev = _device(viscous_friction=(3.675, 7.35, 3.675))
    stages = [{"stage": "gravity_compensation"}]
    if mu is not None:
        stages.append({"stage": "model_based_compensation", "mu": list(mu), **_FRICTION_ONLY})
    chain = _chain(dev, *stages)
    hold = np.ones(3)
    hold[axis] = 0.0
    start = dev.handle_position()
    steps, tail = round(duration / PERIOD), round(window / PERIOD)
    for k in range(steps):
        if k == steps - tail:
            x_window = dev.handle_position()[axis]
        q, qd = dev.sample()
        out = chain.compute(q, qd)
        x, v = dev.handle_position(), dev.handle_jacobian() @ dev.qd
        f_hand = hold * (3000.0 * (start - x) - 30.0 * v)
        f_hand[axis] = force
        assert dev.step(out.tau, f_hand, PERIOD)
    speed = (dev.handle_position()[axis] - x_window) / window
    return force / speed


@pytest.fixture(scope="module")
def felt_without_compensation():
    return np.array([_felt_damping(None, axis) for axis in range(3)])


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_friction_compensation_lowers_felt_damping_by_mu_on_its_axis(axis,
                                                                    felt_without_compensation):
    """Reference: the felt damping (force / steady speed, measured in simulation with the other
    axes held by the hand) is the diagonal of the Cartesian damping J^-T B J^-1 at home (J from
    finite differences; 30, 30, 90 N s/m); compensating mu = 10 kg/s on one world axis lowers it
    by mu on that axis (within 3 %) and leaves the other axes within 1 %."""
    dev = _device(viscous_friction=(3.675, 7.35, 3.675))
    jinv = np.linalg.inv(_fd_jacobian(dev, np.array(dev.config.home)))
    cartesian = np.diag(jinv.T @ np.diag(dev.config.viscous_friction) @ jinv)
    np.testing.assert_allclose(felt_without_compensation, cartesian, rtol=0.01)
    mu = np.zeros(3)
    mu[axis] = 10.0
    felt = np.array([_felt_damping(mu, i) for i in range(3)])
    drop = felt_without_compensation - felt
    assert drop[axis] == pytest.approx(mu[axis], rel=0.03)
    others = [i for i in range(3) if i != axis]
    np.testing.assert_allclose(felt[others], felt_without_compensation[others], rtol=0.01)


def test_mu_length_must_match_the_axes():
    """Reference: the schema: 'cartesian' has three world axes, joint spaces one value per
    device joint (seven on the 7-DOF arm)."""
    with pytest.raises(ValueError, match="mu: 2 values for the 3 world axes"):
        _chain(_device(), {"stage": "model_based_compensation", "mu": [1.0, 2.0]})
    with pytest.raises(ValueError, match="7 device joints"):
        _chain(_device("redundant_7dof"),
               {"stage": "model_based_compensation", "space": "joint", "mu": [1.0, 2.0, 3.0]})


# -- gravity compensation --------------------------------------------------------------------


@pytest.mark.parametrize("name", MODELS)
def test_gravity_compensation_holds_the_arm_still(name):
    """Reference: a resting arm whose gravity torques are cancelled stays at rest (Newton):
    from random postures, 1 s of closed loop on the true angles leaves the arm exactly where it
    was; on encoder angles the residual (gravity's change within one count) only lets the arm
    wander within a few counts (below 5 per joint, 0.2 mm at the handle: it dithers about the
    start, it does not drift), while the same arm uncompensated falls by centimetres."""
    rng = np.random.default_rng(5 + MODELS.index(name))
    home = np.array(_device(name).config.home)
    for _ in range(3):
        q0 = home + rng.uniform(-0.5, 0.5, home.size)
        arms = {mode: _device(name) for mode in ("exact", "encoder", "free")}
        for arm in arms.values():
            arm.reset(q0)
        chains = {mode: _chain(arms[mode], {"stage": "gravity_compensation"})
                  for mode in ("exact", "encoder")}
        x0 = arms["exact"].handle_position()
        for _ in range(1000):
            exact = arms["exact"]
            assert exact.step(chains["exact"].compute(exact.q, exact.qd).tau, None, PERIOD)
            q, qd = arms["encoder"].sample()
            assert arms["encoder"].step(chains["encoder"].compute(q, qd).tau, None, PERIOD)
            assert arms["free"].step(np.zeros(home.size), None, PERIOD)
        assert np.linalg.norm(arms["exact"].handle_position() - x0) < 1e-12
        assert np.abs(arms["exact"].qd).max() < 1e-12
        resolution = np.array(arms["encoder"].config.encoder_resolution)
        counts = np.abs(arms["encoder"].q - q0) / resolution
        assert counts.max() < 5.0
        assert np.linalg.norm(arms["encoder"].handle_position() - x0) < 2e-4
        assert np.linalg.norm(arms["free"].handle_position() - x0) > 1e-2


# -- virtual couplings -----------------------------------------------------------------------


def test_pd_coupling_force_law_with_mass_normalised_gains():
    """Reference: 004's PD coupling with gains normalised by the object mass, K = m w^2 and
    B = 2 zeta m w: force on the handle K (x_o - x_h) + B (v_o - v_h), the opposite on the
    object, J^T of it in the command (J by finite differences)."""
    dev = _device()
    m, f_n, zeta = 0.47, 8.0, 0.6
    chain = _chain(dev, {"stage": "pd_coupling", "natural_frequency_hz": f_n,
                         "damping_ratio": zeta}, object_mass_kg=m)
    w = 2 * math.pi * f_n
    k, b = m * w**2, 2 * zeta * m * w
    rng = np.random.default_rng(6)
    for _ in range(5):
        q, qd = rng.uniform(-0.4, 0.4, 3), rng.uniform(-1.0, 1.0, 3)
        jac = _fd_jacobian(dev, q)
        x_h, v_h = dev.handle_position(q), jac @ qd
        x_o, v_o = x_h + rng.uniform(-2e-3, 2e-3, 3), rng.uniform(-0.1, 0.1, 3)
        out = chain.compute(q, qd, x_o, v_o)
        assert not out.saturated
        expected = k * (x_o - x_h) + b * (v_o - v_h)
        np.testing.assert_allclose(out.force_coupling, expected, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(out.force_object, -expected, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(out.tau, jac.T @ expected, rtol=1e-6, atol=1e-8)
    # The mass in the stage's own config wins over the environment's.
    own = _chain(dev, {"stage": "pd_coupling", "mass_kg": 2.0}, object_mass_kg=m)
    assert own.stages[0].stiffness == pytest.approx(2.0 * (2 * math.pi * 10.0) ** 2)
    with pytest.raises(ValueError, match="object mass"):
        _chain(dev, {"stage": "pd_coupling"})


@pytest.mark.parametrize("mass", [0.1, 0.47, 2.0])
def test_pd_coupling_gives_every_object_the_same_response(mass):
    """Reference: the step response of m x'' + B x' + K x = 0: with K = m w^2, B = 2 zeta m w
    the object released 1 cm from a still handle overshoots by exp(-pi zeta / sqrt(1 - zeta^2))
    at t = pi / (w sqrt(1 - zeta^2)), whatever its mass (scipy DOP853 on the coupling force)."""
    zeta, f_n = 0.3, 5.0
    coupling = PDCoupling(PDCouplingConfig(natural_frequency_hz=f_n, damping_ratio=zeta), mass)
    zero = np.zeros(3)

    def rhs(_t, y):
        f_handle = coupling.force(zero, zero, y[:3], y[3:])
        return np.concatenate([y[3:], -f_handle / mass])  # the object gets the opposite

    w = 2 * math.pi * f_n
    wd = w * math.sqrt(1 - zeta**2)
    t_peak = math.pi / wd
    sol = solve_ivp(rhs, (0.0, t_peak), [0.01, 0, 0, 0, 0, 0], method="DOP853", rtol=1e-11,
                    atol=1e-13, dense_output=True)
    t = np.linspace(0.5 * t_peak, 1.5 * t_peak, 2001)
    sol2 = solve_ivp(rhs, (0.0, 1.5 * t_peak), [0.01, 0, 0, 0, 0, 0], method="DOP853",
                     rtol=1e-11, atol=1e-13, t_eval=t)
    x = sol2.y[0]
    assert -x.min() / 0.01 == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)),
                                            rel=1e-4)
    assert t[np.argmin(x)] == pytest.approx(t_peak, rel=1e-3)
    assert sol.success


def test_damper_and_spring_damper_couplings():
    """Reference: f_h = B (v_o - v_h) and K (x_o - x_h) + B (v_o - v_h) by hand for given
    states; equal and opposite on the object."""
    dev = _device()
    q, qd = np.array([0.1, 0.2, -0.1]), np.array([0.3, -0.2, 0.1])
    x_h = dev.handle_position(q)
    v_h = dev.handle_jacobian(q) @ qd
    x_o, v_o = x_h + np.array([0.01, -0.02, 0.005]), np.array([0.1, 0.0, -0.2])
    out = _chain(dev, {"stage": "damper_coupling", "damping": 20.0}).compute(q, qd, x_o, v_o)
    np.testing.assert_allclose(out.force_coupling, 20.0 * (v_o - v_h), rtol=1e-12)
    np.testing.assert_allclose(out.force_object, -20.0 * (v_o - v_h), rtol=1e-12)
    out = _chain(dev, {"stage": "spring_damper_coupling", "stiffness": 500.0,
                       "damping": 5.0}).compute(q, qd, x_o, v_o)
    np.testing.assert_allclose(out.force_coupling, 500.0 * (x_o - x_h) + 5.0 * (v_o - v_h),
                               rtol=1e-12)
    with pytest.raises(ValueError, match="virtual object"):
        _chain(dev, {"stage": "damper_coupling", "damping": 1.0}).compute(q, qd)


def test_standalone_stage_methods_broadcast_one_state_to_a_batch():
    """Reference: the force laws by hand: a batch stage given one state (three values) applies
    it to every trial with that trial's gains, and refuses states of another batch size."""
    stiffness = [100.0, 200.0, 300.0]
    coupling = SpringDamperCoupling([SpringDamperCouplingConfig(stiffness=k, damping=0.0)
                                     for k in stiffness])
    dx = np.array([0.01, -0.02, 0.0])
    np.testing.assert_allclose(coupling.force(np.zeros(3), np.zeros(3), dx, np.zeros(3)),
                               np.outer(stiffness, dx), rtol=1e-15)
    with pytest.raises(ValueError):
        coupling.force(np.zeros((2, 3)), np.zeros(3), dx, np.zeros(3))
    observer = PassivityController([PassivityControllerConfig(max_damping=1e6)] * 3, PERIOD)
    v = np.array([0.1, 0.0, 0.0])
    observer.commit(np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), v)
    np.testing.assert_allclose(observer.energy[:, 0], -PERIOD * np.array([0.1, 0.2, -0.1]),
                               rtol=1e-15)
    # a push along v takes 1e-4 J more: the first two trials would go negative and are damped
    # (alpha = -W / (T |v|^2)), the third (1e-4 J in store) is left alone
    f = observer.control(np.array([1.0, 0.0, 0.0]), v)
    w = observer.energy[:2, 0] - PERIOD * 0.1
    np.testing.assert_allclose(f[:2, 0], 1.0 - (-w / (PERIOD * 0.01)) * 0.1, rtol=1e-12)
    np.testing.assert_array_equal(f[:, 1:], np.zeros((3, 2)))
    assert f[2, 0] == 1.0


def test_without_a_guide_the_guide_force_is_zero_whatever_the_state():
    """Reference: no guide, no force: a non-finite handle velocity does not reach the guide's
    force, nor the command through it."""
    dev = _device()
    out = _chain(dev, {"stage": "gravity_compensation"}).compute(
        np.array([0.1, 0.2, 0.3]), np.array([np.inf, 0.0, 0.0]))
    np.testing.assert_array_equal(out.force_guide, np.zeros(3))
    assert np.isfinite(out.tau).all() and not out.saturated


def test_table_2_components_add_up_to_the_total_effort():
    """Reference: linearity of J^T: with no low-pass and no saturation the handle forces of
    gravity, damping and inertia compensation, coupling and passivity controller add up to
    F_HI, and J^T F_HI is the joint command (J by finite differences)."""
    dev = _device()
    chain = _chain(dev, {"stage": "gravity_compensation"},
                   {"stage": "model_based_compensation", "mu": [3.0, 3.0, 0.0]},
                   {"stage": "pd_coupling"}, {"stage": "passivity_controller"},
                   object_mass_kg=0.47)
    amplitude, w = np.array([0.2, -0.1, 0.3]), 2 * math.pi * 2.0
    q0 = np.array([0.1, -0.2, 0.2])
    x_o = dev.handle_position(q0) + 0.002
    for k in range(100):  # a smooth joint motion, q consistent with qd
        t = k * PERIOD
        q, qd = q0 + amplitude / w * math.sin(w * t), amplitude * math.cos(w * t)
        out = chain.compute(q, qd, x_o, np.zeros(3))
        assert not out.saturated
        total = (out.force_gravity + out.force_damping + out.force_inertia + out.force_coupling
                 + out.force_passivity)
        np.testing.assert_allclose(out.force_total, total, rtol=1e-10, atol=1e-10)
    assert np.abs(out.force_inertia).max() > 0 and np.abs(out.force_coupling).max() > 0
    np.testing.assert_allclose(_fd_jacobian(dev, q).T @ out.force_total, out.tau, rtol=1e-6,
                               atol=1e-7)


def test_saturation_is_booked_on_the_port():
    """Reference: the torque limits of the sidecar: a command beyond them is clipped joint by
    joint, and the port force booked by the observer is what the clipped command delivers:
    model torques + J^T f_port = saturated command."""
    dev = _device()
    chain = _chain(dev, {"stage": "gravity_compensation"},
                   {"stage": "spring_damper_coupling", "stiffness": 5000.0, "damping": 0.0},
                   {"stage": "passivity_controller"})
    q = np.array([0.1, 0.2, 0.3])
    out = chain.compute(q, np.zeros(3), dev.handle_position(q) + np.array([0.0, 0.0, 0.2]),
                        np.zeros(3))
    assert out.saturated
    np.testing.assert_allclose(out.tau, dev.saturate(out.tau_requested), rtol=0, atol=0)
    np.testing.assert_allclose(out.tau_gravity + dev.handle_jacobian(q).T @ out.force_port,
                               out.tau, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("name, q", [
    ("virtuose_6d_positioning", [0.1, 0.2, 0.3]),
    ("virtuose_6d_positioning", [0.1, 0.3, math.pi / 2]),  # elbow straight: J has rank 2
    ("virtuose_6d_positioning", [0.0, 0.0, -math.pi / 2]),  # det(J) is exactly zero
    ("redundant_7dof", None),
    ("redundant_7dof", [0.0] * 7),  # det(J J^T) is exactly zero
])
def test_force_map_is_the_pseudo_inverse_of_the_jacobian_transpose(name, q):
    """Reference: numpy's SVD pseudo-inverse: the chain's force map ``P`` (the handle force of a
    joint torque) is ``pinv(J^T)`` at a regular posture of the three-joint arm (``J^-T``), at its
    singular posture (least squares) and on the seven-joint arm (``(J J^T)^-1 J``), with ``J``
    the device's own handle Jacobian; the gravity torques' handle force is ``P tau_g``."""
    dev = _device(name)
    if q is None:
        q = np.asarray(dev.config.home, dtype=float) + np.linspace(0.1, 0.4, dev.n)
    q = np.asarray(q, dtype=float)
    jac = dev.handle_jacobian(q)
    out = _chain(dev, {"stage": "gravity_compensation"}).compute(q, np.zeros(q.size))
    expected = np.linalg.pinv(jac.T)
    np.testing.assert_allclose(out.force_map, expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(out.force_gravity, expected @ out.tau_gravity, rtol=1e-9,
                               atol=1e-9)


# -- passivity observer and controller -------------------------------------------------------


def test_observer_energy_of_a_known_sequence():
    """Reference: E = T sum -f(k) v(k) computed by hand for a passive four-sample sequence (the
    controller never acts on it)."""
    pc = PassivityController(PassivityControllerConfig(), PERIOD)
    forces = [(-2.0, 0.0, 0.0), (-1.0, 1.0, 0.0), (0.5, 0.0, -1.0), (0.0, -4.0, 2.0)]
    speeds = [(0.5, 0.0, 0.0), (0.2, -0.1, 0.0), (0.1, 0.3, 0.4), (0.0, 0.25, -0.5)]
    # -f . v per sample: 1.0, 0.3, 0.35, 2.0 W
    for f, v in zip(forces, speeds):
        out = pc.control(f, v)
        np.testing.assert_array_equal(out, f)
        pc.commit(out, v)
    assert pc.energy[0] == pytest.approx(PERIOD * (1.0 + 0.3 + 0.35 + 2.0), rel=1e-14)
    per_axis = PassivityController(PassivityControllerConfig(mode="per_axis"), PERIOD)
    for f, v in zip(forces, speeds):
        per_axis.commit(f, v)
    # x: 1.0 + 0.2 - 0.05 + 0; y: 0 + 0.1 + 0 + 1.0; z: 0 + 0 + 0.4 + 1.0
    np.testing.assert_allclose(per_axis.energy, PERIOD * np.array([1.15, 1.1, 1.4]), rtol=1e-14)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-20, 20),
                          st.floats(0.01, 1.0), st.floats(-1, 1), st.floats(-1, 1),
                          st.floats(-1, 1)), min_size=1, max_size=60),
       st.sampled_from(["port", "per_axis"]))
def test_controller_keeps_observed_energy_within_one_sample_of_zero(samples, mode):
    """Reference: Hannaford and Ryu's bound: with the cap and floor not binding, the energy the
    controller leaves is never negative (to rounding), the energy before its action is never
    below -T |f . v| of that sample, and the observer equals the hand-computed sum of the forces
    delivered."""
    pc = PassivityController(PassivityControllerConfig(mode=mode, velocity_floor=1e-6,
                                                       max_damping=1e12), PERIOD)
    booked = np.zeros(3 if mode == "per_axis" else 1)
    for fx, fy, fz, speed, dx, dy, dz in samples:
        direction = np.array([dx, dy, dz])
        if mode == "per_axis" or not np.linalg.norm(direction) > 1e-6:
            direction = np.sign(direction) + (direction == 0)  # every axis moving
        v = speed * direction / np.linalg.norm(direction)
        f = np.array([fx, fy, fz])
        before = pc.energy.copy()
        sample = -PERIOD * (f * v if mode == "per_axis" else np.array([f @ v]))
        assert (before + sample >= -np.abs(sample) - 1e-15).all()
        out = pc.control(f, v)
        pc.commit(out, v)
        booked += -PERIOD * (out * v if mode == "per_axis" else np.array([out @ v]))
        assert (pc.energy >= -1e-12 * (1 + np.abs(sample).max())).all()
    np.testing.assert_allclose(pc.energy, booked, rtol=1e-12, atol=1e-15)


def _active_port_run(with_controller: bool, duration: float = 0.5):
    """Virtuose with a deliberately active virtual element: a damper coupling to an 'object'
    reported at twice the handle velocity, i.e. a negative damper of -40 N s/m on the handle."""
    dev = _device()
    stages = [{"stage": "gravity_compensation"}, {"stage": "damper_coupling", "damping": 40.0}]
    if with_controller:
        stages.append({"stage": "passivity_controller", "max_damping": 500.0})
    chain = _chain(dev, *stages)
    dev.reset(qd=[0.4, 0.3, -0.3])
    kinetic0 = dev.kinetic_energy()
    port_energy, observed, worst_sample = 0.0, [], 0.0
    for _ in range(round(duration / PERIOD)):
        q, qd = dev.sample()
        v_h = dev.handle_jacobian(q) @ qd
        out = chain.compute(q, qd, dev.handle_position(q), 2.0 * v_h)
        port_energy -= PERIOD * float(out.force_port @ out.handle_velocity)
        worst_sample = max(worst_sample, PERIOD * abs(float(out.force_coupling @ v_h)))
        observed.append((port_energy, out.passivity_energy))
        assert dev.step(out.tau, None, PERIOD)
    return np.array(observed), kinetic0, dev.kinetic_energy(), worst_sample


def test_active_element_controlled_port_stays_passive():
    """Reference: energy bookkeeping by hand, E = -T sum f_port . v_h from the chain's outputs:
    uncontrolled, the negative damper pumps energy into the arm (E falls below -0.1 J and the
    kinetic energy grows tenfold); with the passivity controller the port never holds less than
    minus one sample's energy, the observer agrees with the hand sum, and the arm slows down."""
    free, k0, k_free, _ = _active_port_run(False)
    assert free[-1, 0] < -0.1
    assert k_free > 10 * k0
    ctrl, k0, k_ctrl, worst = _active_port_run(True)
    assert ctrl[:, 0].min() >= -worst
    np.testing.assert_allclose(ctrl[:, 1], ctrl[:, 0], rtol=1e-9, atol=1e-12)
    assert k_ctrl < k0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-0.01, 0.01)] * 6), min_size=2, max_size=40),
       st.floats(100.0, 50000.0), st.sampled_from(["port", "per_axis"]))
def test_coupling_observer_books_the_sampled_springs_generated_energy(steps, stiffness, mode):
    """Reference: the discrete energy identity of a sampled spring, by algebra. With the force
    ``f_h = K r(k)`` (``r = x_o - x_h``) held over each tick and ``f_o = -f_h``, the work taken
    in is ``sum K r(k) (r(k+1) - r(k)) = 1/2 K (r(n)^2 - r(0)^2) - 1/2 K sum dr^2``; with the
    spring's starting energy credited the observer must hold ``1/2 K r(n)^2 - 1/2 K sum dr^2``
    (per axis: the same per component), for arbitrary moves of both ends."""
    pc = PassivityController(PassivityControllerConfig(observe="coupling", mode=mode,
                                                       enabled=False), PERIOD, stiffness)
    x_h, x_o = np.array([0.1, -0.2, 0.3]), np.array([0.1, -0.2, 0.2995])
    generated = np.zeros(3)
    for step in steps:
        pc.observe(x_h, x_o)
        f_h = stiffness * (x_o - x_h)
        pc.hold(f_h, -f_h, x_h, x_o)
        r0 = x_o - x_h
        x_h = x_h + np.array(step[:3])
        x_o = x_o + np.array(step[3:])
        generated += 0.5 * stiffness * (x_o - x_h - r0) ** 2
    pc.observe(x_h, x_o)
    expected = 0.5 * stiffness * (x_o - x_h) ** 2 - generated
    if mode == "port":
        expected = np.array([expected.sum()])
    np.testing.assert_allclose(pc.energy, expected, rtol=1e-9, atol=1e-15)


def test_device_observer_starts_with_the_energy_the_coupling_holds():
    """Reference: 004 Eq. 1, passivity against the stored energy E_0: the device port's
    observer starts with the coupling spring's 1/2 K r^2 (here 0.5 mJ), and the spring giving
    it back to the handle (the handle moving with the held force, 0.4 mJ) leaves E >= 0, so
    the controller does not act; a chain without an object starts from zero."""
    dev = _device()
    chain = _chain(dev, {"stage": "spring_damper_coupling", "stiffness": 1000.0, "damping": 0.0},
                   {"stage": "passivity_controller", "max_damping": 1e9})
    q = np.array(dev.config.home, dtype=float)
    x_h = dev.handle_position(q)
    x_o = x_h + np.array([0.0, 0.0, 0.001])
    chain.compute(q, np.zeros(3), x_o, np.zeros(3))
    (pc,) = [stage for stage in chain.stages if isinstance(stage, PassivityController)]
    assert pc.energy[0] == pytest.approx(0.5 * 1000.0 * 1e-6, rel=1e-9)
    jac = dev.handle_jacobian(q)
    v = np.array([0.0, 0.0, 0.4])  # with the spring's 1 N pull, 0.4 mJ over the tick
    out = chain.compute(q, np.linalg.solve(jac, v), x_o, np.zeros(3))
    assert out.passivity_alpha == 0.0
    assert pc.energy[0] == pytest.approx(0.5 * 1000.0 * 1e-6 - PERIOD * 1.0 * 0.4, rel=1e-6)
    bare = _chain(dev, {"stage": "passivity_controller"})
    bare.compute(q, np.zeros(3))
    (pc,) = [stage for stage in bare.stages if isinstance(stage, PassivityController)]
    assert pc.energy[0] == 0.0


def test_coupling_controller_damps_the_relative_velocity_on_both_ends():
    """Reference: the controller's law by hand on the coupling's port: with the energy taken in
    ``E``, the coupling force ``f = K r`` and the energy its spring will hold after the tick
    ``1/2 K |r - T v|^2`` (``v = v_h - v_o``), ``W = E - 1/2 K |r - T v|^2 - T f . v`` and
    ``alpha = -W / (T |v|^2)``;
    the handle gets ``f - alpha (v_h - v_o)`` and the object the opposite of it, so that the
    damping is internal to the coupling (it pushes the two ends together in velocity)."""
    dev = _device()
    chain = _chain(dev, {"stage": "spring_damper_coupling", "stiffness": 1000.0, "damping": 0.0},
                   {"stage": "passivity_controller", "observe": "coupling", "max_damping": 1e9})
    q = np.array(dev.config.home, dtype=float)
    x_h = dev.handle_position(q)
    jac = dev.handle_jacobian(q)
    qd = np.linalg.solve(jac, np.array([0.05, 0.0, 0.02]))
    v_h = jac @ qd
    x_o, v_o = x_h + np.array([0.0, 0.0, 0.001]), np.array([-0.1, 0.0, 0.0])
    chain.compute(q, np.zeros(3), x_o, np.zeros(3))  # first tick: books the spring's 1/2 K r^2
    (pc,) = [stage for stage in chain.stages if isinstance(stage, PassivityController)]
    assert pc.energy[0] == pytest.approx(0.5 * 1000.0 * 1e-6, rel=1e-9)
    # the object moved against the held force: 0.5 mJ stored, 0.9 mJ taken out -> a deficit
    x_o2 = x_o + np.array([0.0, 0.0, -0.0009])
    out = chain.compute(q, qd, x_o2, v_o)
    f = 1000.0 * (x_o2 - x_h)
    e = 0.5 * 1000.0 * 1e-6 - (1000.0 * 0.001) * 0.0009
    v = v_h - v_o
    r = x_o2 - x_h
    w = e - 0.5 * 1000.0 * float((r - PERIOD * v) @ (r - PERIOD * v)) - PERIOD * float(f @ v)
    assert w < 0
    alpha = -w / (PERIOD * float(v @ v))
    assert out.passivity_alpha == pytest.approx(alpha, rel=1e-9)
    np.testing.assert_allclose(out.force_passivity, -alpha * v, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out.force_object, -(f - alpha * v), rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="object"):
        chain.compute(q, qd)


def test_velocity_floor_avoids_division_blow_up():
    """Reference: alpha = -W / (T max(v^2, v_floor^2)) by hand: at rest and at 1e-9 m/s the
    added damping is the floor's value, finite, and the force changes by alpha |v| at most;
    max_damping caps it further."""
    floor = 1e-3
    cfg = PassivityControllerConfig(velocity_floor=floor, max_damping=1e12)
    for v in (np.zeros(3), np.array([1e-9, 0.0, 0.0])):
        pc = PassivityController(cfg, PERIOD)
        pc.commit([1.0, 0.0, 0.0], [0.01, 0.0, 0.0])  # E = -1e-5 J: an active past
        f_in = np.array([0.5, 0.0, 0.0])
        out = pc.control(f_in, v)
        w = -1e-5 - PERIOD * float(f_in @ v)
        assert pc.alpha[0] == pytest.approx(-w / (PERIOD * floor**2), rel=1e-9)
        assert np.isfinite(out).all()
        assert np.linalg.norm(out - f_in) <= pc.alpha[0] * np.linalg.norm(v) * (1 + 1e-12)
    capped = PassivityController(PassivityControllerConfig(max_damping=50.0), PERIOD)
    capped.commit([1.0, 0.0, 0.0], [0.01, 0.0, 0.0])
    capped.control([0.0, 0.0, 0.0], [1e-6, 0.0, 0.0])
    assert capped.alpha[0] == 50.0


def test_window_and_forgetting_of_stored_energy():
    """Reference: by hand: a window of N samples holds the sum of the last N sample energies;
    forgetting multiplies stored (positive) energy by exp(-T / tau) per tick and keeps a
    deficit."""
    window = PassivityController(PassivityControllerConfig(window_s=3 * PERIOD), PERIOD)
    energies = [1.0, 2.0, 3.0, 4.0, -5.0]
    for e in energies:
        window.commit([-e / PERIOD, 0.0, 0.0], [1.0, 0.0, 0.0])  # sample energy T (-f v) = e
    assert window.energy[0] == pytest.approx(sum(energies[-3:]), rel=1e-12)
    tau = 0.01
    forget = PassivityController(PassivityControllerConfig(forgetting_time_s=tau), PERIOD)
    forget.commit([-1.0 / PERIOD, 0.0, 0.0], [1.0, 0.0, 0.0])
    for _ in range(9):
        forget.commit([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert forget.energy[0] == pytest.approx(math.exp(-10 * PERIOD / tau), rel=1e-12)
    forget.commit([5.0 / PERIOD, 0.0, 0.0], [1.0, 0.0, 0.0])
    deficit = forget.energy[0]
    assert deficit < 0
    forget.commit([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert forget.energy[0] == deficit


# -- low-pass -------------------------------------------------------------------------------


@pytest.mark.parametrize("cutoff_hz", [5.0, 100.0, 400.0])
def test_low_pass_step_response(cutoff_hz):
    """Reference: the continuous first-order step response 1 - exp(-t / tau), tau = 1 / (2 pi
    f_c), at the samples t = (n + 1) T (input held over the period ending at each sample)."""
    lp = LowPass(LowPassConfig(cutoff_hz=cutoff_hz), PERIOD, 1)
    n = np.arange(200)
    y = np.array([lp.filter(np.ones(1))[0] for _ in n])
    tau = 1 / (2 * math.pi * cutoff_hz)
    np.testing.assert_allclose(y, 1 - np.exp(-(n + 1) * PERIOD / tau), rtol=0, atol=1e-14)


def test_low_pass_in_the_chain_filters_the_command():
    """Reference: 1 - exp(-t / tau) again: gravity compensation switched on at tick 0 behind a
    20 Hz low-pass reaches g(q) (1 - exp(-(n + 1) T / tau)); after reset() the response starts
    over."""
    dev = _device()
    chain = _chain(dev, {"stage": "gravity_compensation"}, {"stage": "low_pass", "cutoff_hz": 20})
    q = np.array([0.2, 0.3, -0.2])
    g = dev.gravity(q)
    tau = 1 / (2 * math.pi * 20)
    for _ in range(2):
        for n in range(50):
            out = chain.compute(q, np.zeros(3))
            np.testing.assert_allclose(out.tau, g * (1 - math.exp(-(n + 1) * PERIOD / tau)),
                                       rtol=1e-12)
        chain.reset()


# -- configuration --------------------------------------------------------------------------


PROTOCOL_BLOCK = """
controller:
  rate_hz: 1000
  chain:
    - {stage: gravity_compensation}
    - {stage: model_based_compensation, mu: [3.0, 0.0, 0.0]}
    - {stage: pd_coupling, natural_frequency_hz: 12, damping_ratio: 0.8}
    - {stage: passivity_controller}
    - {stage: low_pass, cutoff_hz: 100}
"""


def test_chain_parses_from_a_yaml_protocol_and_binds_factors(write_protocol):
    """Reference: the protocol loader (study.protocol.load_protocol) on a protocol with this
    chain: a factor level bound at controller.chain[1].mu[1] reaches the stage, which is told
    apart by its 'stage' key."""
    text = (REPO / "protocols" / "friction_compensation.yaml").read_text()
    head, _, rest = text.partition("\ncontroller:")
    _, _, tail = rest.partition("\nenvironment:")
    protocol = load_protocol(write_protocol(head + "\n" + PROTOCOL_BLOCK.strip() + "\n"
                                            "\nenvironment:" + tail))
    config = protocol.trial_params(protocol.conditions[4]).controller  # C5: mu1 and mu2 on
    kinds = [type(s).__name__ for s in config.chain]
    assert kinds == ["GravityCompensationConfig", "ModelBasedCompensationConfig",
                     "PDCouplingConfig", "PassivityControllerConfig", "LowPassConfig"]
    assert config.chain[1] == ModelBasedCompensationConfig(mu=(3.0, 3.0, 0.0))
    assert config.chain[2] == PDCouplingConfig(natural_frequency_hz=12, damping_ratio=0.8)
    assert config.period_s == pytest.approx(1e-3) and config.period_ns == 1_000_000
    chain = ControllerChain(config, _device(), object_mass_kg=0.47)
    q = np.array([0.1, 0.0, 0.1])
    out = chain.compute(q, np.zeros(3), _device().handle_position(q), np.zeros(3))
    assert np.isfinite(out.tau).all()


@pytest.mark.parametrize("block", [
    {"chain": [{"stage": "low_pass", "cutoff_hz": 100, "order": 2}]},
    {"chain": [{"stage": "friction_compensation", "mu": [1, 2, 3]}]},
    {"chain": [{"cutoff_hz": 100}]},
    {"rate_hz": 1000, "filter": "none"},
    {"chain": [{"stage": "low_pass", "cutoff_hz": -1}]},
    {"chain": [{"stage": "model_based_compensation", "mu": [-1.0, 0.0, 0.0]}]},
    {"chain": [{"stage": "passivity_controller", "window_s": 0.1, "forgetting_time_s": 0.1}]},
    {"chain": [{"stage": "passivity_controller"}, {"stage": "passivity_controller"}]},
])
def test_invalid_configs_rejected(block):
    """Reference: the schema: unknown keys and stages, missing discriminators, negative
    frictions and cut-offs, two memories or two passivity controllers are errors."""
    with pytest.raises(ValidationError):
        ControllerChainConfig.model_validate(block)


def test_configs_are_frozen():
    """Reference: frozen pydantic models refuse assignment."""
    config = ControllerChainConfig.model_validate(yaml.safe_load(PROTOCOL_BLOCK)["controller"])
    with pytest.raises(ValidationError):
        config.rate_hz = 500.0
    with pytest.raises(ValidationError):
        config.chain[0].gain = 0.5
    assert DamperCouplingConfig(damping=1.0).stage == "damper_coupling"


def test_reset_replays_the_same_ticks():
    """Reference: determinism: after reset() the chain gives, bit for bit, what a fresh chain
    gives for the same inputs."""
    dev = _device()
    stages = ({"stage": "model_based_compensation", "mu": [3.0, 3.0, 3.0]},
              {"stage": "pd_coupling"}, {"stage": "passivity_controller", "window_s": 0.01},
              {"stage": "low_pass", "cutoff_hz": 50})
    rng = np.random.default_rng(8)
    inputs = [(rng.uniform(-0.3, 0.3, 3), rng.uniform(-1, 1, 3), rng.uniform(0.3, 0.5, 3),
               rng.uniform(-1, 1, 3)) for _ in range(30)]

    def run(chain):
        return [chain.compute(*x).tau.copy() for x in inputs]

    used = _chain(dev, *stages, object_mass_kg=0.47)
    run(used)
    used.reset()
    np.testing.assert_array_equal(run(used), run(_chain(dev, *stages, object_mass_kg=0.47)))


# -- batches of trials in lockstep -----------------------------------------------------------

_CHAIN_OUTPUTS = ("tau", "tau_requested", "tau_gravity", "tau_damping", "tau_inertia",
                  "force_gravity", "force_damping", "force_inertia", "force_total",
                  "force_coupling", "force_object", "force_passivity", "force_port",
                  "force_guide", "handle_position", "handle_velocity", "handle_jacobian",
                  "force_map", "saturated", "passivity_energy", "passivity_alpha")
"""Every array of a ChainOutput."""

_BATCH_TRIALS = (  # mu per world axis, passivity enabled, coupling f_n (Hz), low-pass f_c (Hz)
    ((3.0, 0.0, 0.0), True, 10.0, 100.0),
    ((0.0, 3.0, 1.0), False, 8.0, 50.0),
    ((1.0, 1.0, 1.0), True, 14.0, 200.0),
    ((0.0, 0.0, 0.0), True, 5.0, 30.0),
    ((5.0, 2.0, 0.5), False, 12.0, 80.0),
)
_SATURATING = 2  # the trial whose object is pulled far from its handle for a few ticks
_TICKS = 100


def _trial_config(mu, enabled: bool, natural_frequency_hz: float, cutoff_hz: float,
                  **passivity) -> ControllerChainConfig:
    """004's chain (gravity, Eq. 4, PD coupling, passivity controller, low-pass) with one
    trial's parameters."""
    return ControllerChainConfig.model_validate({"rate_hz": 1000, "chain": [
        {"stage": "gravity_compensation"},
        {"stage": "model_based_compensation", "mu": list(mu)},
        {"stage": "pd_coupling", "natural_frequency_hz": natural_frequency_hz},
        {"stage": "passivity_controller", "enabled": enabled, **passivity},
        {"stage": "low_pass", "cutoff_hz": cutoff_hz}]})


def _batch_inputs(dev: ArmDevice, trials: int, seed: int, pull: float = 0.1) -> list[tuple]:
    """Per-trial inputs of ``_TICKS`` ticks, ``(q, qd, x_o, v_o)`` each trials x 3: a smooth
    random joint motion per trial (its own posture, amplitudes, frequency and phases, ``q``
    consistent with ``qd``) with noise on the velocity estimate; the object a few millimetres
    from the handle (positions and velocities from ArmDevice, not from the chain), reported at
    2.5 times the handle velocity in ticks 10-39 and 70-99 (the coupling's damper then pushes
    energy into the port: an active environment) and at rest otherwise; trial
    ``_SATURATING``'s object ``pull`` m above its handle in ticks 50-59."""
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-0.3, 0.3, (trials, 3))
    amplitude = rng.uniform(0.2, 0.6, (trials, 3))
    w = 2 * math.pi * rng.uniform(2.0, 6.0, (trials, 1))
    phase = rng.uniform(0.0, 2 * math.pi, (trials, 3))
    inputs = []
    for k in range(_TICKS):
        t = k * PERIOD
        q = q0 + amplitude / w * np.sin(w * t + phase)
        qd = amplitude * np.cos(w * t + phase) + rng.normal(0.0, 0.01, (trials, 3))
        x_h = np.array([dev.handle_position(row) for row in q])
        v_h = np.array([dev.handle_jacobian(a) @ b for a, b in zip(q, qd)])
        x_o = x_h + rng.uniform(-2e-3, 2e-3, (trials, 3))
        v_o = 2.5 * v_h if 10 <= k < 40 or 70 <= k else np.zeros((trials, 3))
        if 50 <= k < 60:
            x_o[_SATURATING] = x_h[_SATURATING] + np.array([0.0, 0.0, pull])
        inputs.append((q, qd, x_o, v_o))
    return inputs


def _batch_and_singles(configs, dev: ArmDevice, inputs, masses, guide=None):
    """Run one batch chain of ``configs`` and one single-configuration chain per trial on the
    same per-trial inputs; every ChainOutput array of every tick, as (ticks x trials x ...)
    arrays, for the batch and for the singles."""
    batch = ControllerChain(configs, dev, object_mass_kg=masses, guide=guide)
    singles = [ControllerChain(c, dev, object_mass_kg=m, guide=guide)
               for c, m in zip(configs, masses)]
    assert batch.trials == len(configs) and all(s.trials == 1 for s in singles)
    got = {name: [] for name in _CHAIN_OUTPUTS}
    expected = {name: [] for name in _CHAIN_OUTPUTS}
    for q, qd, x_o, v_o in inputs:
        out = batch.compute(q, qd, x_o, v_o)
        for name in _CHAIN_OUTPUTS:
            got[name].append(np.array(getattr(out, name)))  # copies: the next tick overwrites
        ticks = [s.compute(q[i], qd[i], x_o[i], v_o[i]) for i, s in enumerate(singles)]
        for name in _CHAIN_OUTPUTS:
            expected[name].append(np.array([np.array(getattr(o, name)) for o in ticks]))
    return ({k: np.array(v) for k, v in got.items()},
            {k: np.array(v) for k, v in expected.items()})


def _assert_batch_equals_singles(got: dict, expected: dict) -> None:
    """Every output to 1e-12 relative, and absolute 1e-12 of the largest magnitude the output
    reaches over the run (a component that cancels to nothing is compared at its field's scale;
    an output the singles give as exactly zero throughout must be zero); ``saturated`` exactly."""
    for name in _CHAIN_OUTPUTS:
        assert got[name].shape == expected[name].shape, name
        if name == "saturated":
            np.testing.assert_array_equal(got[name], expected[name], err_msg=name)
            continue
        scale = float(np.abs(expected[name]).max())
        np.testing.assert_allclose(got[name], expected[name], rtol=1e-12, atol=1e-12 * scale,
                                   err_msg=name)


def test_non_interference_batch_chain_equals_single_chains_of_its_configurations():
    """Non-interference, not a correctness reference; against the single-trial path: five single-configuration chains, each fed its
    trial's joint and object states, give every ChainOutput array of the batch chain of the
    five configurations (mu per axis, passivity controller on or off, coupling frequency and
    low-pass cut-off differing; same stages) over 100 ticks on the Virtuose, to 1e-12. The run
    covers what a batch must keep apart per trial: the controller acting (alpha > 0) in the
    enabled trials while the disabled ones, whose observed energy goes negative too, get no
    damping; ticks with no correction after corrections; saturation in one trial only."""
    dev = _device()
    configs = [_trial_config(*trial) for trial in _BATCH_TRIALS]
    assert len({chain_structure(c) for c in configs}) == 1
    inputs = _batch_inputs(dev, len(configs), seed=21)
    got, expected = _batch_and_singles(configs, dev, inputs, [0.47] * len(configs))
    _assert_batch_equals_singles(got, expected)

    enabled = np.array([trial[1] for trial in _BATCH_TRIALS])
    alpha, energy = expected["passivity_alpha"], expected["passivity_energy"]
    assert (alpha[:, enabled] > 0).any(axis=0).all()  # every enabled trial was corrected
    assert not alpha[:, ~enabled].any()
    assert (energy[:, ~enabled] < 0).any(axis=0).all()  # ... where a deficit had built up
    acting = (alpha > 0).any(axis=1)
    assert (~acting[np.argmax(acting):]).any()  # a tick with no correction after one
    saturated = expected["saturated"]
    assert saturated[:, _SATURATING].any()
    assert not np.delete(saturated, _SATURATING, axis=1).any()
    assert not expected["force_guide"].any()


@pytest.mark.parametrize("mode", ["port", "per_axis"])
def test_non_interference_batch_chain_with_the_coupling_observer_equals_single_chains(mode):
    """Non-interference, not a correctness reference; against the single-trial path, as above, with the passivity observer on the
    coupling's two-port (its damping inside the coupling, the springs' storage known), per-trial
    object masses (the PD gains are normalised by them) and a per-trial forgetting time (null
    in some trials): every ChainOutput array of the batch equals the single chains' to 1e-12;
    the object's force includes the controller's damping, and the controller acts."""
    dev = _device()
    configs = [_trial_config(mu, enabled, f_n, f_c, observe="coupling", mode=mode,
                             forgetting_time_s=None if i % 2 else 0.05)
               for i, (mu, enabled, f_n, f_c) in enumerate(_BATCH_TRIALS)]
    inputs = _batch_inputs(dev, len(configs), seed=22)
    got, expected = _batch_and_singles(configs, dev, inputs, [0.47, 0.2, 1.0, 0.47, 2.0])
    _assert_batch_equals_singles(got, expected)
    enabled = np.array([trial[1] for trial in _BATCH_TRIALS])
    alpha = expected["passivity_alpha"]
    assert (alpha[:, enabled] > 0).any(axis=0).all()
    assert not alpha[:, ~enabled].any()
    np.testing.assert_allclose(expected["force_object"],
                               -(expected["force_coupling"] + expected["force_passivity"]),
                               rtol=1e-12, atol=1e-12)
    assert expected["saturated"][:, _SATURATING].any()


def test_non_interference_batch_chain_with_a_handle_guide_equals_single_chains():
    """Non-interference, not a correctness reference; against the single-trial path, as above, with one HandleGuide (a plane 2 mm off the
    home handle position along world x) given to the batch chain and to each single chain: the
    guide's force, the command that includes it and its saturation equal the singles' to
    1e-12. The guide force is the plane's spring and damper on the measured handle state
    (written out here), and it is not a port force: the batch without the guide, on the same
    inputs, has the same port force and observed energy until saturation, and a command that
    differs by J^T f_guide."""
    dev = _device()
    normal = np.array([1.0, 0.0, 0.0])
    offset = float(dev.handle_position(dev.config.home) @ normal) + 2e-3
    guide = HandleGuide(normal, offset, stiffness=300.0, damping=5.0)
    configs = [_trial_config(*trial) for trial in _BATCH_TRIALS]
    inputs = _batch_inputs(dev, len(configs), seed=23)
    got, expected = _batch_and_singles(configs, dev, inputs, [0.47] * len(configs), guide)
    _assert_batch_equals_singles(got, expected)
    x_h, v_h = expected["handle_position"], expected["handle_velocity"]
    by_hand = -(300.0 * (x_h @ normal - offset) + 5.0 * (v_h @ normal))[..., None] * normal
    np.testing.assert_allclose(expected["force_guide"], by_hand, rtol=1e-12, atol=1e-12)
    assert np.abs(by_hand).max() > 1.0
    # Not a port force: until a trial first saturates (with or without the guide), its port
    # force and observed energy are those of the same batch without the guide, and the command
    # differs from that batch's by J^T f_guide.
    plain, _ = _batch_and_singles(configs, dev, inputs, [0.47] * len(configs))
    saturated = expected["saturated"] | plain["saturated"]
    assert saturated.any() and not saturated[0].any()
    jac = expected["handle_jacobian"]
    guide_torque = np.einsum("tnij,tni->tnj", jac, expected["force_guide"])
    for i in range(len(configs)):
        free = slice(0, int(np.argmax(saturated[:, i])) if saturated[:, i].any() else None)
        np.testing.assert_allclose(expected["force_port"][free, i], plain["force_port"][free, i],
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(expected["passivity_energy"][free, i],
                                   plain["passivity_energy"][free, i], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(
            expected["tau_requested"][free, i] - plain["tau_requested"][free, i],
            guide_torque[free, i], rtol=1e-9, atol=1e-12)


_STRUCTURE_CHANGES = {
    "space": (lambda tree: tree["chain"][1].update(space="joint"), "stage kinds"),
    "stage list": (lambda tree: tree.update(chain=tree["chain"][:-1]), "stages"),
    "stage order": (lambda tree: tree.update(chain=tree["chain"][::-1]), "stages"),
    "observe": (lambda tree: tree["chain"][3].update(observe="coupling"), "stage kinds"),
    "mode": (lambda tree: tree["chain"][3].update(mode="per_axis"), "stage kinds"),
    "window_s": (lambda tree: tree["chain"][3].update(window_s=0.01), "stage kinds"),
    "rate": (lambda tree: tree.update(rate_hz=500), "controller rate"),
    "velocity filter": (lambda tree: tree.update(velocity_filter_hz=50), "velocity filter"),
}


@pytest.mark.parametrize("change", list(_STRUCTURE_CHANGES))
def test_batch_of_different_structures_is_rejected(change):
    """Reference: the documented rule of a batch (chain_structure: rate, velocity filter,
    stages in order, and space, observe, mode and window_s of their stages must agree; the other
    parameters may differ): a trial that differs in one of them gets a ValueError naming what
    must agree, and its chain_structure differs."""
    edit, words = _STRUCTURE_CHANGES[change]
    base = _trial_config(*_BATCH_TRIALS[0])
    tree = base.model_dump()
    edit(tree)
    other = ControllerChainConfig.model_validate(tree)
    assert chain_structure(other) != chain_structure(base)
    with pytest.raises(ValueError, match=f"batch of trials needs the same .*{words}"):
        ControllerChain([base, other], _device(), object_mass_kg=0.47)
    ControllerChain([base, _trial_config(*_BATCH_TRIALS[1])], _device(), object_mass_kg=0.47)


@pytest.mark.parametrize("field,value", [("observe", "coupling"), ("mode", "per_axis"),
                                         ("window_s", 0.01)])
def test_passivity_stage_batch_of_different_kinds_names_the_field(field, value):
    """Reference: the stage's documented rule: a PassivityController batch needs the same
    observe, mode and window_s in every trial; the ValueError names the stage and the field."""
    configs = [PassivityControllerConfig(), PassivityControllerConfig(**{field: value})]
    with pytest.raises(ValueError, match=f"passivity_controller: .*same {field}"):
        PassivityController(configs, PERIOD)
    PassivityController([PassivityControllerConfig(), PassivityControllerConfig(enabled=False,
                                                                                 max_damping=5.0)],
                        PERIOD)


@pytest.mark.parametrize("name, expected", [
    ("virtuose_6d_positioning", {"diag": (3.04, 3.01, 3.00), "xz": -0.23}),
    ("virtuose_6d_positioning_serial", {"diag": (3.53, 3.10, 9.48), "xz": -3.53}),
])
def test_the_readmes_damping_table_at_the_start_posture(name, expected):
    """Reference: the README's table of each reading's handle damping at the friction task's
    start posture (the handle over the start target, the object just lifted: rest height plus
    grasp height plus the coupling's sag), to its printed two decimals; and the arm's
    effective masses it quotes (sideways 1.47 kg and up 1.35 kg at home, 1.2 kg sideways at the
    start; the operational-space inertia (J M^-1 J^T)^-1)."""
    from study.control.compensation import handle_damping
    from study.environments.pick_place_config import PLANE_NORMAL, SCENE_X_AXIS, SCENE_Y_AXIS
    from study.tasks.pick_and_place.loop import handle_start
    from tests.helpers import friction_params

    params = friction_params()
    env, task = params.environment, params.task
    dev = _device(name)
    plane = dev.handle_position(dev.config.home) @ np.array(PLANE_NORMAL)
    sag = env.gravity / (2 * math.pi * 10.0) ** 2  # m g / K with K = m (2 pi 10 Hz)^2
    start = (np.array(PLANE_NORMAL) * plane + np.array(SCENE_X_AXIS) * env.start
             + np.array(SCENE_Y_AXIS) * (env.rest_height + task.grasp_height + sag))
    jac = dev.handle_jacobian(handle_start(dev, start))
    damping = handle_damping(jac, [3.0, 3.0, 3.0], "joint_at_handle")
    np.testing.assert_allclose(np.diag(damping), expected["diag"], atol=0.005)
    assert damping[0, 2] == pytest.approx(expected["xz"], abs=0.005)
    if name == "virtuose_6d_positioning":
        def inertia(q):
            j = dev.handle_jacobian(q)
            return np.diag(np.linalg.inv(j @ np.linalg.solve(dev.mass_matrix(q), j.T)))
        home = inertia(np.zeros(3))
        assert (home[1], home[2]) == pytest.approx((1.47, 1.35), abs=0.005)
        assert inertia(handle_start(dev, start))[1] == pytest.approx(1.2, abs=0.05)
