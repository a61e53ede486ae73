"""Tests of the optimal-posture stage (study.control.posture; 003, Sect. 4).

References: the dynamically consistent null space (a torque through it gives the handle no
acceleration: J M^-1 tau = 0); the same posture error applied without the projection (the
handle then moves about three times as far); the posture search of study.devices.redundancy
(the stage's targets follow its optima, smoothed).
"""

from __future__ import annotations

import numpy as np
import pytest

from study.control.chain import ControllerChain
from study.control.chain_config import ControllerChainConfig
from study.devices.arm import ArmDevice
from study.devices.arm_config import load_arm_config
from study.devices.models import shipped_models_dir
from tests.helpers import IDEAL_ACTUATORS
from study.devices.redundancy import REGIONS, SPHERE, optimal_redundant_angle, posture_at


@pytest.fixture(scope="module")
def arm():
    """003's arm with ideal actuators: these tests are of the stage (the actuators' delay and lag
    are tested in tests/devices/test_actuators.py)."""
    return ArmDevice(load_arm_config(shipped_models_dir() / "redundant_7dof.yaml",
                                     **IDEAL_ACTUATORS), 100.0)


def _chain(arm, *stages):
    return ControllerChain(ControllerChainConfig.model_validate(
        {"rate_hz": 1000.0, "chain": list(stages)}), arm)


def test_the_posture_torque_moves_no_handle(arm):
    home = arm.handle_position(np.asarray(arm.config.home))
    q = posture_at(arm, home, "joint3", 0.6)
    chain = _chain(arm, {"stage": "optimal_posture", "strategy": "fixed"})
    tau = chain.compute(q, np.zeros(7)).tau.copy()
    accel = np.linalg.solve(arm.mass_matrix(q), tau)
    assert np.linalg.norm(tau) > 0.1  # it pushes the posture back
    assert np.linalg.norm(arm.handle_jacobian(q) @ accel) < 1e-9 * np.linalg.norm(accel)


def test_on_an_arm_without_the_kernels_tree_the_fixed_posture_gives_the_same_torque():
    """Reference: the compiled mass matrices (the shipped arm's tree). The same arm with its
    tree withheld, as an arm with a joint the kernels do not implement has none, takes its
    mass matrices from Pinocchio: the same torque to rounding; the posture search, which needs
    the kernels, is refused on it with one message."""
    device = ArmDevice(load_arm_config(shipped_models_dir() / "redundant_7dof.yaml"), 100.0)
    home = device.handle_position(np.asarray(device.config.home))
    q = np.stack([posture_at(device, home, "joint3", angle) for angle in (-0.4, 0.3, 0.6)])
    qd = np.array([[0.1, -0.2, 0.3, 0.0, 0.05, -0.1, 0.2]] * 3)
    fixed = {"stage": "optimal_posture", "strategy": "fixed"}
    compiled = [_chain(device, fixed).compute(qi, qdi).tau.copy() for qi, qdi in zip(q, qd)]
    device.__dict__["rigid_tree"] = None  # the cached property, withheld
    fallback = [_chain(device, fixed).compute(qi, qdi).tau.copy() for qi, qdi in zip(q, qd)]
    assert np.abs(compiled).max() > 0.1  # the postures are away from home: it pushes back
    np.testing.assert_allclose(fallback, compiled, rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="strategy fixed holds the posture at home on any arm"):
        _chain(device, {"stage": "optimal_posture", "strategy": "optimal"})


def _held(arm, q, torque, seconds=3.0):
    """Simulate the arm held at its handle by the population's mean hand (400 N/m, 10 N s/m):
    the final redundant angle and the handle's largest excursion, m."""
    target = arm.handle_position(q)
    arm.reset(q)
    worst = 0.0
    for _ in range(int(seconds * 1000)):
        q_m, qd_m = arm.sample()
        x = arm.handle_position()
        worst = max(worst, float(np.linalg.norm(x - target)))
        arm.step(torque(q_m, qd_m), -400.0 * (x - target) - 10.0 * (arm.handle_jacobian() @ arm.qd),
                 1e-3)
    return arm.q[2], worst


def test_the_redundant_joint_reaches_home_under_a_held_handle(arm):
    home = arm.handle_position(np.asarray(arm.config.home))
    q = posture_at(arm, home, "joint3", 0.6)
    chain = _chain(arm, {"stage": "gravity_compensation"},
                   {"stage": "optimal_posture", "strategy": "fixed"})
    angle, excursion = _held(arm, q, lambda q_m, qd_m: chain.compute(q_m, qd_m).tau.copy())
    assert abs(angle) < 0.01 and excursion < 0.005
    gravity = _chain(arm, {"stage": "gravity_compensation"})

    def unprojected(q_m, qd_m):  # the same spring-damper on the joint, straight to its motor
        tau = gravity.compute(q_m, qd_m).tau.copy()
        tau[2] += 2.0 * (0.0 - q_m[2]) - 0.1 * qd_m[2]
        return tau
    _, direct = _held(arm, q, unprojected)
    # 6.0 mm against 3.5 mm (6.5 against 1.7 mm when the joints' damping was read as 2 b / T)
    assert direct > 1.5 * excursion


def test_optimal_targets_follow_the_posture_search(arm):
    stage = _chain(arm, {"stage": "optimal_posture"}).stages[0]
    for region, (az, el) in REGIONS.items():
        p, n = SPHERE.contact(az, el)
        best = optimal_redundant_angle(arm, p, n)[0]
        target = float(stage.targets(p[None, :])[0])
        if abs(best) > 1.0:  # (a), (b): the smoothed map keeps the side and most of the angle
            assert np.sign(target) == np.sign(best) and abs(target) > 0.6 * abs(best)
        else:                # (c): home
            assert abs(target - best) < 0.1
    assert _chain(arm, {"stage": "optimal_posture", "strategy": "fixed"}).stages[0].targets(
        np.zeros((2, 3))).tolist() == [0.0, 0.0]


def test_the_stages_kernels_equal_pinocchio_numpy_and_scipy(arm):
    """The compiled stage against the formulas computed from the libraries, trial by trial, at
    random postures and handle positions (some beyond the map's grid, where both extrapolate):
    the map's target by scipy's ``RegularGridInterpolator`` (linear, extrapolating), and the
    torque ``tau_0 - J' Jbar' tau_0`` with Pinocchio's ``crba`` and Jacobian, numpy's ``solve``
    and ``pinv``."""
    from scipy.interpolate import RegularGridInterpolator

    from study.control.posture import MAP_AZIMUTHS, MAP_ELEVATIONS

    n = 6
    chain = ControllerChain([ControllerChainConfig.model_validate({"rate_hz": 1000.0, "chain": [
        {"stage": "optimal_posture", "stiffness": 2.0 + i, "damping": 0.1 * i}]})
        for i in range(n)], arm)
    stage = chain.stages[0]
    rng = np.random.default_rng(3)
    q = np.asarray(arm.config.home, float) + rng.uniform(-0.8, 0.8, (n, 7))
    qd = rng.uniform(-1.0, 1.0, (n, 7))
    output = chain.compute(q, qd)
    x_h = output.handle_position
    lookup = RegularGridInterpolator((MAP_ELEVATIONS, MAP_AZIMUTHS), stage._map,
                                     bounds_error=False, fill_value=None)
    d = x_h - np.asarray(stage.config.sphere_centre)
    points = np.column_stack([np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])),
                              np.arctan2(-d[:, 1], -d[:, 0])])
    np.testing.assert_allclose(stage.target, lookup(points), rtol=0, atol=1e-12)
    beyond = np.array([[1.4, 0.3], [-1.5, -0.2], [0.2, 2.0], [-0.3, -1.9], [1.3, 1.8]])
    e, a = beyond.T  # (elevation, azimuth) beyond the grid's ends: extrapolated
    x = np.asarray(stage.config.sphere_centre) + 0.05 * np.column_stack(
        [-np.cos(e) * np.cos(a), -np.cos(e) * np.sin(a), np.sin(e)])
    np.testing.assert_allclose(stage.targets(x), lookup(beyond), rtol=0, atol=1e-12)
    for i in range(n):
        M, J = arm.mass_matrix(q[i]), arm.handle_jacobian(q[i])
        tau0 = np.zeros(7)
        tau0[2] = (2.0 + i) * (stage.target[i] - q[i, 2]) - 0.1 * i * qd[i, 2]
        minv_jt = np.linalg.solve(M, J.T)
        jbar = minv_jt @ np.linalg.pinv(J @ minv_jt)
        np.testing.assert_allclose(output.tau_requested[i], tau0 - J.T @ (jbar.T @ tau0), rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(tau0).max()))
