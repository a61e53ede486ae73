"""001's adaptive dynamics cancellation: the regressor form of the arm's dynamics, the least
squares and the recovery of the simulated arm's parameters from a chirp."""

from __future__ import annotations

import numpy as np
import pytest

from study.control.adaptive import RecursiveLeastSquares
from study.control.regressor import BaseRegressor
from study.devices.arm import ArmDevice
from study.devices.models import shipped_models_dir
from tests.helpers import mean_grip, transparency_params


def _phantom(**overrides) -> ArmDevice:
    return ArmDevice.from_file(shipped_models_dir() / "phantom_premium.yaml", None, **overrides)


@pytest.mark.parametrize("model", ["phantom_premium", "redundant_7dof"])
def test_the_regressor_is_the_arms_inverse_dynamics(model) -> None:
    """``Y psi = Y_b beta = M qdd + c + g + B qd + K (q - q_rest)``, Pinocchio's RNEA with the
    device's own passive torques the independent reference (the PHANTOM's parallelogram through
    its joint map, the 7-DOF arm serial)."""
    base = ArmDevice.from_file(shipped_models_dir() / f"{model}.yaml", None)
    n = base.n
    device = ArmDevice.from_file(shipped_models_dir() / f"{model}.yaml", None,
                                 damping=list(np.linspace(0.01, 0.02, n)),
                                 stiffness=list(np.linspace(0.1, 0.3, n)),
                                 rest_angle=list(np.linspace(-0.1, 0.2, n)))
    reg = BaseRegressor(device)
    full = reg.full_parameters(device)
    beta = reg.base_parameters(full)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd, qdd = rng.uniform(-1.0, 1.0, (3, n))
        reference = device.inverse_dynamics(q, qd, qdd) - device.passive_torque(q, qd)
        np.testing.assert_allclose(reg.full(q, qd, qdd) @ full, reference, atol=1e-12)
        np.testing.assert_allclose(reg.base(q, qd, qdd) @ beta, reference, atol=1e-12)
    assert reg.size < len(reg.full_names)
    assert {f"damping.{j}" for j in device.config.joints} <= set(reg.names)


def test_the_phantoms_base_parameters_group_as_001s() -> None:
    """001's appendix groups the PHANTOM's parameters into 12 inertial and gravity terms
    (psi_1..psi_12) plus B and K per joint. The numerical reduction finds the same 12, six groups
    of products of inertia (which 001's model takes as zero: principal axes), and B, K and the
    springs' rest offset per joint; the rotor armature merges into the inertial groups."""
    reg = BaseRegressor(_phantom())
    inertial = [n for n in reg.names if n.split(".")[0] not in
                ("damping", "stiffness", "spring_offset", "armature")]
    products = [n for n in inertial if n.endswith((".Ixy", ".Ixz", ".Iyz"))]
    assert len(inertial) - len(products) == 12
    assert len(products) == 6
    for kind in ("damping", "stiffness", "spring_offset"):
        assert sum(n.startswith(f"{kind}.") for n in reg.names) == 3
    assert not any(n.startswith("armature.") for n in reg.names)


def test_the_stages_kernel_is_its_python_path() -> None:
    """The adaptive stage's compiled tick against the same stage computed in Python with
    Pinocchio's regressor and scipy's Cholesky (the path of an arm the kernels do not
    implement), on a batch of three trials (two gains, one not adapting), 600 ticks of a
    wandering posture and handle force: the same torques and estimates to rounding (the normal
    equations amplify the regressors' 1e-15 differences)."""
    from study.control.chain import ControllerChain
    from study.control.chain_config import ControllerChainConfig

    configs = [ControllerChainConfig.model_validate({"rate_hz": 1000.0, "chain": [
        {"stage": "adaptive_cancellation", "gain": gain, "memory_s": 0.5, "adapt": adapt}]})
        for gain, adapt in ((0.7, True), (0.4, True), (0.7, False))]  # a batch of three trials
    compiled, python = (ControllerChain(configs, _phantom()) for _ in range(2))
    stage = python.stages[0]
    stage._kernel = None
    stage.regressor.kernel_arguments = None
    assert compiled.stages[0]._kernel is not None
    rng = np.random.default_rng(9)
    home = np.asarray(_phantom().config.home, float)
    omega = 2 * np.pi * np.array([1.3, 2.1, 3.4])  # rad/s
    prior = compiled.stages[0].estimate
    tau = np.zeros((3, 3))
    for k in range(600):
        phase = omega * k * 1e-3 + np.arange(3)[:, None]  # (each trial its own motion)
        q, qd = home + 0.3 * np.sin(phase), 0.3 * omega * np.cos(phase)
        force = rng.normal(0.0, 0.5, (3, 3))
        out = [chain.compute(q, qd, sensed_force=force, applied_torque=tau).tau.copy()
               for chain in (compiled, python)]
        np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-9 * np.abs(out[1]).max())
        tau = out[1]
    np.testing.assert_allclose(compiled.stages[0].estimate, stage.estimate, rtol=0,
                               atol=1e-7 * np.abs(stage.estimate).max())
    np.testing.assert_array_equal(compiled.stages[0].estimate[2], prior[2])  # (adapt: false)
    assert np.abs(compiled.stages[0].estimate[0] - prior[0]).max() > 1e-6  # the others adapt


@pytest.mark.parametrize("model", ["phantom_premium", "virtuose_6d_positioning",
                                   "redundant_7dof"])
def test_the_base_parameters_do_not_turn_on_the_last_bits(model) -> None:
    """The stacked reference regressor perturbed by 1e-12 of itself, ten times: the same
    independent columns (a column-pivoted QR changed its pick for every arm under 1e-14)."""
    from study.control.regressor import _RANK_TOL, _independent_columns

    reg = BaseRegressor(ArmDevice.from_file(shipped_models_dir() / f"{model}.yaml", None))
    w = reg.reference_rows()
    rng = np.random.default_rng(10)
    for _ in range(10):
        noisy = w * (1.0 + 1e-12 * rng.standard_normal(w.shape))
        np.testing.assert_array_equal(_independent_columns(noisy, _RANK_TOL), reg.independent)


def test_recursive_least_squares_without_forgetting_is_the_regularised_batch_solution() -> None:
    rng = np.random.default_rng(7)
    r, n = 6, 400
    truth = rng.normal(size=r)
    prior, prior_sd = np.zeros(r), 3.0
    phis = rng.normal(size=(n, 3, r))
    ys = phis @ truth + 0.01 * rng.normal(size=(n, 3))
    rls = RecursiveLeastSquares(prior, np.eye(r) * prior_sd ** 2, 1.0)
    for phi, y in zip(phis, ys):
        rls.update(phi, y)
    design = np.vstack([phis.reshape(-1, r), np.eye(r) / prior_sd])
    batch, *_ = np.linalg.lstsq(design, np.concatenate([ys.ravel(), prior / prior_sd]),
                                rcond=None)
    np.testing.assert_allclose(rls.estimate, batch, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(rls.estimate, truth, atol=2e-3)


def test_forgetting_returns_unexcited_directions_to_the_prior() -> None:
    """Data on the first parameter only: the second stays at its prior however long it runs,
    and the first settles at the posterior of ``1 / (1 - lambda)`` observations against a prior
    of unit weight."""
    lam = 0.99
    rls = RecursiveLeastSquares(np.array([0.0, 5.0]), np.eye(2), lam)
    for _ in range(5000):
        rls.update(np.array([[1.0, 0.0]]), np.array([2.0]))
    memory = 1.0 / (1.0 - lam)
    np.testing.assert_allclose(rls.estimate, [2.0 * memory / (1.0 + memory), 5.0], rtol=1e-9)
    assert np.all(np.isfinite(rls.covariance))


def _estimate_only_run(duration_s: float, end_hz: float, prior_scale: float):
    """A chirp on the uncompensated PHANTOM model with the adaptive stage estimating behind the
    gravity compensation (gain 0: the run is the ``none`` condition's), and the stage."""
    import study.tasks.transparency_chirp.loop as loop

    from study.control.stage_configs import AdaptiveCancellationConfig

    params = transparency_params("none", overrides=(
        f"task.duration_s={duration_s}", f"task.end_hz={end_hz}"))
    stage = AdaptiveCancellationConfig(gain=0.0, static_gain=0.0, prior_scale=prior_scale,
                                       memory_s=1.0e4)
    chain = params.controller.model_copy(update={"chain": (params.controller.chain[0], stage)})
    params = params.model_copy(update={"controller": chain})
    seen = {}
    original = loop._adaptive

    def keep(c):
        seen["stage"] = original(c)
        return seen["stage"]

    loop._adaptive = keep
    try:
        record = loop.simulate(params, mean_grip(), np.random.default_rng(0))
    finally:
        loop._adaptive = original
    return record, seen["stage"], params


@pytest.mark.reproduction
def test_the_estimate_recovers_the_parameters_a_chirp_excites() -> None:
    """Parameter recovery on a simulated run: the a priori model's masses 30 % low and no joint
    friction, damping or stiffness; after a 20 s chirp the joints' damping (viscous friction and
    001's B) and the inertias the chirp moves are recovered, and the estimate's torque over the
    run's states is within 5 % of the truth's. The chirp at one posture cannot tell gravity's
    first moments from the joint springs (sin q ~ q there): those are reported, not asserted."""
    record, stage, params = _estimate_only_run(20.0, 66.0, prior_scale=0.7)
    reg = stage.regressor
    device = ArmDevice(params.device, None)
    truth = dict(zip(reg.names, reg.base_parameters(reg.full_parameters(device))))
    prior = dict(zip(reg.names, reg.a_priori(device, 0.7)))
    estimate = dict(zip(reg.names, stage.estimate))
    for joint in params.device.joints:
        name = f"damping.{joint}"
        assert prior[name] == 0.0
        assert estimate[name] == pytest.approx(truth[name], rel=0.05), name
    for name in ("crank.Izz", "coupler.Izz"):
        assert abs(estimate[name] - truth[name]) < 0.25 * abs(truth[name] - prior[name]), name
    assert record.measures["estimate_run_error"] < 0.05
