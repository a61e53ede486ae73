"""Tests of the Z-width (study.stability.zwidth, study.devices.axes, ``study zwidth``) and the
joint-space limits of 003 (study.stability.joint_limits).

References: 003's elbow (damping 0.0035 N m s, stiffness limit 7 N m/rad at 1 kHz, device alone);
Colgate's bound 2 (b - |B|) / T; the exact stability limit of the same linear loop (the spectral
radius of its closed-loop matrix, a second method beside the simulation); the URDF's lower-arm
length d4 = 0.17 m for the Cartesian consequence of the elbow's limit (7 / d4^2).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from study.cli import main
from study.errors import StudyError
from study.stability.joint_limits import cartesian_stiffness_limit, joint_stiffness_limits
from study.stability.verdict import VERDICTS
from study.stability.zwidth import Axis, simulate_zwidth, stability_boundary

ELBOW = Axis("elbow as a 1-DOF joint", inertia=0.001, damping=0.0035, stiffness=0.0,
             encoder_resolution=1e-4, force_limit=1.0, unit="rad")


def test_the_elbow_of_003_renders_7_n_m_per_rad():
    K = np.linspace(0.5, 20.0, 40)
    B = np.linspace(0.0, 0.004, 9)
    z = simulate_zwidth(ELBOW, 1e-3, K, B)
    assert z.K_max[0] == pytest.approx(7.0, rel=0.10)      # simulated, 003's measurement
    assert z.boundary[0] == pytest.approx(7.0, rel=0.01)   # exact limit of the linear loop
    assert z.bound[0] == pytest.approx(7.0)                # Colgate's bound
    step = K[1] - K[0]
    # the simulated boundary follows the exact limit of the loop over B: never above it, below it
    # by at most a grid step and the few percent a run cannot resolve (a point that close to the
    # limit decays too slowly to be told from a limit cycle)
    assert np.all(z.K_max <= z.boundary)
    assert np.all(z.boundary - z.K_max <= step + 0.08 * z.boundary)
    # the device alone gains stiffness with virtual damping (m / b >> T: about 2 (b + B) / T),
    # while the passivity bound, which holds against any passive hand, falls
    assert np.allclose(z.boundary, 2 * (ELBOW.damping + B) / 1e-3, rtol=0.01)
    assert np.all(np.diff(z.bound) <= 0) and np.all(z.bound <= z.boundary + 1e-9)
    # no stable island above K_max: the walls stiffer than the limit all failed
    for i in range(B.size):
        j = int(np.searchsorted(K, z.K_max[i]))
        assert not z.stable[i, j + 1:].any()


def _characteristic_roots(axis: Axis, T: float, K: float, B: float) -> np.ndarray:
    """The closed loop's poles from transfer functions (the independent reference for the state
    model of stability_boundary): the amplifier's lag and the plant ``1 / (m s^2 + b s)`` in
    series, discretised with a zero-order hold by scipy, the command ``delay`` samples late, and
    the wall ``K + B (z - 1) / (T z)`` on the position: ``den z^d T z + num (K T z + B (z - 1))``."""
    from scipy import signal

    tau = axis.amplifier_s
    den_s = np.polymul([axis.inertia, axis.damping, 0.0], [tau, 1.0] if tau else [1.0])
    num_z, den_z, _ = signal.cont2discrete(([1.0], den_s), T, method="zoh")
    num_z = np.trim_zeros(np.ravel(num_z), "f")
    d = axis.delay_samples
    left = np.polymul(np.polymul(den_z, np.r_[1.0, np.zeros(d)]), [T, 0.0])
    right = np.polymul(num_z, [K * T + B, -B])
    return np.roots(np.polyadd(left, right))


@pytest.mark.parametrize("delay, bandwidth_hz", [(1, None), (0, 1000.0), (2, 500.0)])
def test_the_exact_limit_with_a_delay_and_an_amplifier_is_the_loops_pole_crossing(
        delay, bandwidth_hz):
    """stability_boundary with the actuators against the poles of the same loop written as
    transfer functions: inside the unit circle 1 % below the limit, one outside 1 % above; the
    actuators lower the limit, and the simulated grid stays below it."""
    tau = 0.0 if bandwidth_hz is None else 1.0 / (2.0 * np.pi * bandwidth_hz)
    axis = Axis("elbow with actuators", inertia=0.001, damping=0.0035, stiffness=0.0,
                encoder_resolution=1e-4, force_limit=1.0, unit="rad", delay_samples=delay,
                amplifier_s=tau)
    B = np.array([0.0, 0.002])
    limits = stability_boundary(axis, 1e-3, B)
    ideal = stability_boundary(ELBOW, 1e-3, B)
    for b, limit in zip(B, limits):
        assert np.max(np.abs(_characteristic_roots(axis, 1e-3, 0.99 * limit, b))) < 1.0
        assert np.max(np.abs(_characteristic_roots(axis, 1e-3, 1.01 * limit, b))) > 1.0
    assert np.all(limits < ideal)
    z = simulate_zwidth(axis, 1e-3, np.linspace(0.5, 10.0, 20), B, exact=False)
    assert np.all(np.nan_to_num(z.K_max) <= limits)


def test_a_held_handle_and_a_hard_push_are_classified_by_the_exact_limit():
    """The PHANTOM-like device held by the population's mean hand (1.5 kg, 10 N s/m, 400 N/m):
    a wall at half the exact limit settles; at 85 % of it the loop is stable but the quantised
    wall keeps a limit cycle of about one encoder count (the quantisation mode), which the
    verdict calls marginal, not stable; above the limit no wall is stable: with the default push
    its oscillation stays trapped at the quantisation's scale (marginal: the encoder hides
    smaller motion), with pushes up to 70 % of the force limit it grows beyond it, and at twice
    the limit it bounces off. Reference: the exact limit of the linear loop."""
    held = Axis("one_dof held", 1.575, 10.5, 400.0, 3e-5, 8.5)
    limit = stability_boundary(held, 1e-3, np.array([0.0]))[0]
    K = np.array([0.5, 0.85, 1.2, 2.0]) * limit
    expected = {None: ["stable", "marginal", "marginal", "unstable"],
                2.0: ["stable", "marginal", "unstable", "unstable"],
                6.0: ["stable", "marginal", "unstable", "unstable"]}
    for push, verdicts in expected.items():
        z = simulate_zwidth(held, 1e-3, K, np.array([0.0]), push=push)
        assert [VERDICTS[v] for v in z.verdict[0]] == verdicts, push
        assert z.K_max[0] == K[0] and z.K_marginal[0] == K[1:verdicts.count("marginal") + 1].tolist()


def test_damping_beyond_the_sample_rate_has_no_stable_wall():
    """Reference: with B / T far above the device's inertia the backward difference alone makes
    the loop unstable (the exact limit says none is stable; the simulation agrees)."""
    B = np.array([3.0])
    assert np.isnan(stability_boundary(ELBOW, 1e-3, B)[0])
    z = simulate_zwidth(ELBOW, 1e-3, np.array([1.0, 5.0]), B)
    assert not z.stable.any() and np.isnan(z.K_max[0])


def test_a_hand_raises_the_limit():
    held = Axis("elbow held", 0.05, 0.3, 10.0, 1e-4, 1.0, "rad")
    assert stability_boundary(held, 1e-3, np.array([0.0]))[0] > 500


@pytest.mark.parametrize("call, fragment", [
    (lambda: simulate_zwidth(ELBOW, 1e-3, np.array([]), np.array([0.0])), "grid is empty"),
    (lambda: simulate_zwidth(ELBOW, 0.0, np.array([1.0]), np.array([0.0])), "T must be"),
    (lambda: simulate_zwidth(ELBOW, 1e-3, np.array([-1.0]), np.array([0.0])), ">= 0"),
    (lambda: simulate_zwidth(Axis("x", 0.0, 1, 0, 1e-4, 1), 1e-3, [1.0], [0.0]), "inertia"),
])
def test_bad_grids_and_axes_are_refused(call, fragment):
    with pytest.raises(StudyError, match=fragment):
        call()


def test_joint_limits_and_their_cartesian_consequence():
    from study.devices.arm import ArmDevice
    from study.devices.arm_config import load_arm_config
    from study.devices.models import shipped_models_dir

    assert joint_stiffness_limits([0.0205, 0.0145, 0.0035], 1e-3) == pytest.approx([41, 29, 7])
    config = load_arm_config(shipped_models_dir() / "redundant_7dof.yaml")
    device = ArmDevice(config, None)
    J = device.handle_jacobian(np.asarray(config.home))
    from study.devices.axes import arm_joint_limits

    limits = np.asarray(arm_joint_limits(config, 1e-3)["limits"])  # the joints' loops: 41, 29, 7
    k, critical = cartesian_stiffness_limit(J, limits, (1.0, 0.0, 0.0))
    assert config.joints[critical] == "joint4"       # 003: the elbow is the critical joint
    assert k == pytest.approx(7.0 / 0.17**2, rel=1e-3)  # the elbow's limit over its lever d4^2


def test_zwidth_command(tmp_path, capsys):
    plot = tmp_path / "zwidth.png"
    assert main(["zwidth", "--set", "device.damping=0.0035", "device.mass=0.001",
                 "controller.rate_hz=1000", "--K", "0.5:20:40", "--B", "0:0.004:5", "--json",
                 "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"B", "K_max", "bound", "boundary"} <= set(out)
    assert out["K_max"][0] == pytest.approx(7.0, rel=0.1) and len(out["B"]) == 5
    assert plot.stat().st_size > 10_000
    assert main(["zwidth", "--device", "redundant_7dof", "--joint", "joint4", "--K", "1:10:10",
                 "--B", "0", "--json"]) == 0
    arm = json.loads(capsys.readouterr().out)
    limits = arm["joint_limits"]["limits"]  # 003's measured limits, through the arm's loop
    assert [limits[0], limits[1], limits[3]] == pytest.approx([41, 29, 7], rel=1e-3)
    assert arm["joint_limits"]["passivity"][3] == pytest.approx(23.2)  # 2 b / T of b = 0.0116
    assert arm["joint_limits"]["cartesian"]["x"]["critical"] == "joint4"


@pytest.mark.parametrize("argv, fragment", [
    (["--K", "1:2:0", "--B", "0"], "number of points"),
    (["--K", "a", "--B", "0"], "expected a:b:n"),
    (["--K", "1", "--B", "0", "--set", "device.weight=2"], "one_dof has no parameter 'weight'"),
    (["--K", "1", "--B", "0", "--set", "controller.rate_hz=0"], "controller.rate_hz"),
    (["--K", "1", "--B", "0", "--device", "nope"], "no device model 'nope'"),
    (["--K", "1", "--B", "0", "--joint", "elbow"], "has no --joint"),
    (["--K", "1", "--B", "0", "--device", "redundant_7dof", "--joint", "elbow"], "has no joint 'elbow'"),
])
def test_zwidth_bad_input_is_one_line(argv, fragment, capsys):
    assert main(["lab", "zwidth", *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err


def test_design_coupling_command(capsys):
    assert main(["design-coupling", "--b", "10", "--T", "0.02", "--K", "1000", "--B", "20",
                 "--order", "2", "--starts", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["design"]["margin"] > 0 and out["wall_margin"] == pytest.approx(-20.0)
    assert out["published_example"]["gamma_published"] == 23.45
    assert out["published_example"]["margin"] == pytest.approx(4.35, abs=0.01)
    for argv, fragment in ((["--T", "0"], "T must be"), (["--order", "9"], "--order"),
                           (["--b", "-1"], "damping b")):
        base = {"--b": "10", "--T": "0.02", "--K": "1000", "--B": "20"}
        base.update(dict(zip(argv[::2], argv[1::2])))
        assert main(["design-coupling", *[x for kv in base.items() for x in kv],
                     *([] if "--order" in argv else [])]) == 2
        assert fragment in capsys.readouterr().err


def test_plan_stability_predicts_each_conditions_margin(capsys):
    """Reference: Colgate's closed form for the direct walls of the shipped virtual-wall study
    (b = 0.5 N s/m, T = 1 ms, B = 1 N s/m: b - K T/2 - |B|), and the mean hand damping (10 N s/m)
    added to the device's when the hand holds the handle."""
    from tests.helpers import REPO

    assert main(["plan", str(REPO / "protocols" / "virtual_wall.yaml"), "--stability",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["condition"]: r for r in out["conditions"]}
    for name, K in (("soft-direct", 500.0), ("medium-direct", 1000.0), ("hard-direct", 2000.0)):
        assert rows[name]["device_alone"]["wall"] == pytest.approx(0.5 - K * 1e-3 / 2 - 1.0)
        assert rows[name]["hand_held"]["wall"] == pytest.approx(10.5 - K * 1e-3 / 2 - 1.0)
    # a coupling in series softens the rendered wall: a larger margin than the direct wall's
    assert rows["hard-coupled"]["device_alone"]["wall"] > rows["hard-direct"]["device_alone"]["wall"]
    assert main(["plan", str(REPO / "protocols" / "friction_compensation.yaml"), "--stability"]) == 0
    printed = capsys.readouterr().out
    assert "C8" in printed and "Predicted passivity" in printed


def test_design_coupling_checks_a_given_coupling(capsys):
    """Reference: 000's published coupling meets Eq. 12 (margin 4.35); a pole outside the unit
    circle does not (no margin); a non-proper C(z) is bad input."""
    base = ["lab", "design-coupling", "--b", "10", "--T", "0.02", "--K", "1000", "--B", "20"]
    assert main([*base, "--check", "0.1,-0.0752,0.0016,-0.0101", "1,-1.8407,0.8444,-0.0037",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["design"]["margin"] == pytest.approx(4.35, abs=0.01)
    assert main([*base, "--check", "1", "1,-1.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["design"]["margin"] is None
    assert main([*base, "--check", "1,0,0", "1,0.5"]) == 2
    err = capsys.readouterr().err
    assert "not proper" in err and len(err.strip().splitlines()) == 1


def test_one_recorded_collision_gets_the_grids_verdict():
    """collision_verdict on a recorded collision and simulate_zwidth on the same wall agree
    (the sphere-contact task uses the first, the Z-width command the second). Reference: the
    same collision simulated here by hand (exact zero-order-hold plant, one-sided wall)."""
    from study.devices.one_dof import discretise
    from study.stability.verdict import MARGINAL, STABLE, UNSTABLE, collision_verdict

    for K in (3.0, 12.0):
        p = discretise(ELBOW.inertia, ELBOW.damping, 0.0, 1e-3)
        x, v, xs, ms = 0.0, max(200 * 1e-4, 0.01), [], []
        for _ in range(4000):
            m = round(x / 1e-4) * 1e-4
            wall = min(-K * max(m, 0.0), 0.0) if m > 0 else 0.0  # B = 0
            u = float(np.clip(wall, -1.0, 1.0)) + 0.1
            x, v = p.a11 * x + p.a12 * v + p.b1 * u, p.a21 * x + p.a22 * v + p.b2 * u
            xs.append(x)
            ms.append(m)
        verdict = collision_verdict(np.array(xs), np.array(ms), [1e-4])
        code = (UNSTABLE if verdict["unstable_contact"] else
                MARGINAL if verdict["marginal_contact"] else STABLE)
        grid = simulate_zwidth(ELBOW, 1e-3, np.array([K]), np.array([0.0]), exact=False)
        assert code == grid.verdict[0, 0] == (UNSTABLE if K > 7.0 else STABLE)
        assert verdict["noise_rms_m"] == pytest.approx(1e-4 / 12**0.5) == grid.noise
