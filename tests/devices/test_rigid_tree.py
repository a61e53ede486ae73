"""Tests of study.devices.rigid_tree: the compiled rigid-body terms against Pinocchio.

The reference is a second implementation: Pinocchio's ``crba``, ``nonLinearEffects``,
``computeFrameJacobian`` and, for a closed chain, ``forwardDynamics`` with the loop as a linear
constraint (a KKT solve, where the kernel reduces the dynamics to the device coordinates), on
every shipped arm model with its armature, a hand mass and random states far from home.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from study.devices.arm import ArmDevice
from study.devices.arm_config import load_arm_config
from study.devices.models import shipped_models_dir
from study.devices.rigid_tree import (RigidTree, dynamics_work_size, mapped_dynamics,
                                      joint_torque_regressor, mapped_frame_jacobian,
                                      mapped_handle_motion, mapped_mass_matrices,
                                      solve_frame_position, tree_terms)

MODELS = ("virtuose_6d_positioning", "virtuose_6d_positioning_serial", "redundant_7dof",
          "phantom_premium")
REL = 1e-12


def _device(name: str) -> ArmDevice:
    device = ArmDevice(load_arm_config(shipped_models_dir() / f"{name}.yaml"), None)
    device.add_handle_mass(0.3)
    return device


def _close(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a, b, rtol=0, atol=REL * max(1.0, float(np.abs(b).max())))


@pytest.mark.parametrize("name", MODELS)
def test_terms_equal_pinocchios(name):
    device = _device(name)
    model, data, frame = device.model, device.model.createData(), device._frame
    tree = RigidTree.of(model, frame)
    assert tree is not None
    rng = np.random.default_rng(7)
    for _ in range(20):
        theta, theta_d = rng.uniform(-3, 3, model.nv), rng.uniform(-5, 5, model.nv)
        M, bias, position, J = tree_terms(tree, theta, theta_d)
        reference = pin.crba(model, data, theta)
        _close(M, np.triu(reference) + np.triu(reference, 1).T)
        _close(bias, pin.nonLinearEffects(model, data, theta, theta_d))
        _close(J, pin.computeFrameJacobian(model, data, theta, frame, pin.LOCAL_WORLD_ALIGNED)[:3])
        _close(position, data.oMf[frame].translation)


@pytest.mark.parametrize("name", MODELS)
def test_mapped_dynamics_equal_pinocchios_constrained_dynamics(name):
    """Device-joint accelerations of many arms at once, with and without a hand force, against
    Pinocchio arm by arm in its coordinates theta = S q (KKT with C theta_dd = 0 on a closed
    chain, ABA otherwise); the arms not listed are left as they were."""
    device = _device(name)
    model, data, frame = device.model, device.model.createData(), device._frame
    s, dev_idx, C = device.joint_map, device._dev_idx, device._constraint
    tree = RigidTree.of(model, frame)
    n, dof = 6, device.n
    rng = np.random.default_rng(11)
    q, qd = rng.uniform(-1.5, 1.5, (n, dof)), rng.uniform(-3, 3, (n, dof))
    tau, force = rng.uniform(-2, 2, (n, dof)), rng.uniform(-10, 10, (n, 3))
    for push in (True, False):
        out = np.full((n, dof), 7.0)
        arms = np.array([0, 2, 3, 5])
        mapped_dynamics(*tree.arrays, arms, q, qd, tau, force, push, s, dev_idx, out,
                        np.full(dynamics_work_size(*s.shape), np.nan))  # (contents unused)
        for i in range(n):
            if i not in arms:
                assert (out[i] == 7.0).all()
                continue
            theta, theta_d = s @ q[i], s @ qd[i]
            torque = device._place @ tau[i]
            if push:
                jac = pin.computeFrameJacobian(model, data, theta, frame, pin.LOCAL_WORLD_ALIGNED)
                torque = torque + jac[:3].T @ force[i]
            if C.shape[0]:
                acc = pin.forwardDynamics(model, data, theta, theta_d, torque, C, np.zeros(len(C)))
            else:
                acc = pin.aba(model, data, theta, theta_d, torque)
            _close(out[i], np.array(acc)[dev_idx])


@pytest.mark.parametrize("name", MODELS)
def test_handle_motion_equals_pinocchios(name):
    device = _device(name)
    model, data, frame, s = device.model, device.model.createData(), device._frame, device.joint_map
    tree = RigidTree.of(model, frame)
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-1.5, 1.5, (5, device.n)), rng.uniform(-3, 3, (5, device.n))
    position, velocity = np.empty((5, 3)), np.empty((5, 3))
    mapped_handle_motion(tree.parent, tree.rotation0, tree.translation0, tree.axis, tree.support,
                         tree.frame_body, tree.frame_translation, q, qd, s, position, velocity)
    for i in range(5):
        jac = pin.computeFrameJacobian(model, data, s @ q[i], frame, pin.LOCAL_WORLD_ALIGNED)
        _close(position[i], data.oMf[frame].translation)
        _close(velocity[i], jac[:3] @ (s @ qd[i]))


@pytest.mark.parametrize("name", MODELS)
def test_the_ticks_jacobian_equals_pinocchios(name):
    """What a controller tick takes of Pinocchio (:mod:`study.control.chain`): the handle's
    position and its linear Jacobian in device coordinates, ``J(S q) S``."""
    device = _device(name)
    model, data, frame, s = device.model, device.model.createData(), device._frame, device.joint_map
    tree = RigidTree.of(model, frame)
    theta = np.random.default_rng(4).uniform(-1.5, 1.5, (5, device.n)) @ s.T
    position, jacobian = np.empty((5, 3)), np.empty((5, 3, device.n))
    mapped_frame_jacobian(tree.parent, tree.rotation0, tree.translation0, tree.axis,
                          tree.support, tree.frame_body, tree.frame_translation, theta, s,
                          position, jacobian)
    for i in range(5):
        jac = pin.computeFrameJacobian(model, data, theta[i], frame, pin.LOCAL_WORLD_ALIGNED)
        _close(position[i], data.oMf[frame].translation)
        _close(jacobian[i], jac[:3] @ s)


@pytest.mark.parametrize("name", MODELS)
def test_the_joint_torque_regressor_equals_pinocchios(name):
    """``computeJointTorqueRegressor`` at random states far from home (gravity included)."""
    device = _device(name)
    model, data, tree = device.model, device.model.createData(), device.rigid_tree
    nb = model.nv
    rng = np.random.default_rng(8)
    for _ in range(4):
        theta, theta_d, theta_dd = rng.uniform(-2.0, 2.0, (3, nb))
        out = np.empty((nb, 10 * nb))
        joint_torque_regressor(tree.parent, tree.rotation0, tree.translation0, tree.axis,
                               tree.gravity, theta, theta_d, theta_dd, out)
        _close(out, pin.computeJointTorqueRegressor(model, data, theta, theta_d, theta_dd))


@pytest.mark.parametrize("name", MODELS)
def test_the_mass_matrices_in_device_coordinates_equal_pinocchios(name):
    """``S^T crba(S q) S`` at random states (``ArmDevice.mass_matrix``)."""
    device = _device(name)
    q = np.random.default_rng(5).uniform(-1.5, 1.5, (4, device.n))
    out = np.empty((4, device.n, device.n))
    mapped_mass_matrices(*device.rigid_tree.arrays, q, device.joint_map, out)
    for i in range(4):
        _close(out[i], device.mass_matrix(q[i]))


@pytest.mark.parametrize("name", MODELS)
def test_the_position_solve_puts_pinocchios_handle_on_the_target(name):
    """Damped least squares from a posture to the handle position of another one 0.2 rad away,
    the first joint held: Pinocchio's forward kinematics of the result is on the target, the
    Jacobian left behind is Pinocchio's there, and the held joint has not moved."""
    device = _device(name)
    rng = np.random.default_rng(7)
    for _ in range(5):
        start = np.asarray(device.config.home, float) + rng.uniform(-0.3, 0.3, device.n)
        goal = start + rng.uniform(-0.2, 0.2, device.n)
        goal[0] = start[0]
        target = device.handle_position(goal)
        q, jacobian = start.copy(), np.empty((3, device.n))
        distance = solve_frame_position(*device.rigid_tree.kinematics, device.joint_map,
                                        target, 0, q, 50, 1e-12, jacobian)
        assert distance < 1e-12
        assert np.linalg.norm(device.handle_position(q) - target) < 1e-12
        _close(jacobian, device.handle_jacobian(q))
        assert q[0] == start[0]


def test_a_joint_the_kernels_do_not_implement_keeps_pinocchio():
    """A prismatic joint: no tree (the arm batch then steps the arm with Pinocchio)."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    model.appendBodyToJoint(joint, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    frame = model.addFrame(pin.Frame("tip", joint, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert RigidTree.of(model, frame) is None


@pytest.mark.parametrize("name", ["virtuose_6d_positioning", "phantom_premium"])
def test_a_batch_steps_the_same_with_the_kernels_and_with_pinocchio(name, monkeypatch):
    """The arm batch of a closed chain, 200 RK4 steps with a hand force and motor torques, with
    the kernels and with the arm-by-arm Pinocchio path they replace (as for a joint the kernels
    do not implement)."""
    from study.devices import arm_batch

    runs = []
    for tree in (True, False):
        if not tree:
            monkeypatch.setattr(arm_batch.RigidTree, "of", classmethod(lambda cls, m, f: None))
        device = _device(name)
        batch = arm_batch.ArmBatch(device, 3)
        assert (batch._tree is not None) == tree
        home = np.array(device.config.home)
        batch.reset(home + np.array([[0.1, -0.2, 0.3], [0.0, 0.1, -0.1], [-0.3, 0.2, 0.0]]))
        for k in range(200):
            batch.step(np.full((3, device.n), 0.05 * np.sin(0.01 * k)),
                       np.array([[1.0, -2.0, 0.5]] * 3), 1e-3, np.array([True, k % 2 == 0, True]))
        runs.append((batch.q, batch.qd, batch.handle_motion()[0].copy()))
    for a, b in zip(*runs):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
