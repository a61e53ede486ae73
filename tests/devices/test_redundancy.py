"""Tests of the optimal posture of the redundant arm (study.devices.redundancy, 003 Sect. 4).

References: a brute-force scan of the redundant angle (the golden-section search must find its
minimum); forward kinematics (the solved posture puts the handle where asked); 003's statements
that the optimum jumps between the "full right" and "full left" postures across a ridge of the
map, and that the optimal posture raises the stable stiffness in regions (a) and (b) and hardly in
(c); the exact limit of the linearised loop beside the simulated Z-width.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.devices.arm import ArmDevice
from study.devices.arm_config import load_arm_config
from study.devices.models import shipped_models_dir
from study.control.posture import MAP_AZIMUTHS, MAP_ELEVATIONS
from study.devices import redundancy
from study.devices.redundancy import (REDUNDANT_RANGE, SPHERE, SelfMotion, Sphere,
                                      compare_postures, critical_lever, golden_section,
                                      optimal_redundant_angle, posture_at, posture_map,
                                      smooth_map)
from study.errors import StudyError


@pytest.fixture(scope="module")
def arm():
    return ArmDevice(load_arm_config(shipped_models_dir() / "redundant_7dof.yaml"), None)


def test_golden_section_finds_the_minimum():
    assert golden_section(lambda x: (x - 0.3) ** 2, -1.0, 1.0, tol=1e-8) == pytest.approx(0.3, abs=1e-7)
    assert golden_section(lambda x: x, -1.0, 1.0) == -1.0  # monotone: the end
    with pytest.raises(StudyError):
        golden_section(lambda x: x, 1.0, -1.0)


def test_posture_puts_the_handle_on_the_contact_point(arm):
    p, n = SPHERE.contact(0.0, 0.0)
    assert np.allclose(n, [-1.0, 0.0, 0.0])
    home = posture_at(arm, p, "joint3", 0.0)
    assert np.allclose(home, arm.config.home, atol=1e-8)  # the home handle touches the sphere
    for angle in (-1.0, 0.4, 1.2):
        q = posture_at(arm, SPHERE.contact(0.3, 0.2)[0], "joint3", angle)
        assert q[2] == angle
        assert np.allclose(arm.handle_position(q), SPHERE.contact(0.3, 0.2)[0], atol=1e-9)


@pytest.mark.parametrize("az, el", [(0.2, 0.0), (-0.7, 0.4), (0.0, 0.9), (1.0, -0.5)])
def test_the_search_finds_the_scans_minimum(arm, az, el):
    p, n = SPHERE.contact(az, el)
    angle, q = optimal_redundant_angle(arm, p, n)
    scan = np.linspace(*REDUNDANT_RANGE, 721)
    costs = [critical_lever(arm, posture_at(arm, p, "joint3", a), n, "joint4") for a in scan]
    assert critical_lever(arm, q, n, "joint4") <= min(costs) + 1e-6
    assert abs(angle - scan[int(np.argmin(costs))]) < 0.02 or np.ptp(costs) < 1e-6


def test_the_map_has_003s_ridge_and_smoothing_softens_it(arm):
    az = np.linspace(-0.6, 0.6, 7)
    el = np.array([-0.3, 0.0, 0.3])
    angles = posture_map(arm, SPHERE, az, el)
    # either side of the centre the optimum is the opposite end of the range (003, Fig. 9)
    assert np.all(angles[2, :3] < -1.0) and np.all(angles[2, 4:] > 1.0)
    smooth = smooth_map(angles, sigma=1.0)
    assert np.max(np.abs(np.diff(smooth, axis=1))) < np.max(np.abs(np.diff(angles, axis=1)))


def test_the_self_motion_keeps_the_handle_and_its_branch(arm):
    """Along the turn of the redundant joint the handle stays on the contact point (Pinocchio's
    kinematics) and the posture moves continuously: no step of 0.05 rad in the redundant joint
    moves another joint by more than 0.2 rad. The point and the angle are where solving from home
    in one go jumped to another branch (joint angles of hundreds of radians on the way)."""
    p, _ = SPHERE.contact(-0.10471975511965992, -0.15)
    motion = SelfMotion(arm, p, "joint3")
    postures = [motion.posture(a)[0] for a in np.arange(0.0, -math.pi / 2 - 1e-9, -0.05)]
    for q in postures:
        assert np.linalg.norm(arm.handle_position(q) - p) < 1e-9
    assert np.max(np.abs(np.diff(postures, axis=0))[:, [0, 1, 3]]) < 0.2
    assert np.all(np.abs(postures[-1]) < 2 * math.pi)
    q, jacobian = motion.posture(-math.pi / 2)
    np.testing.assert_array_equal(q, posture_at(arm, p, "joint3", -math.pi / 2))
    np.testing.assert_allclose(jacobian, arm.handle_jacobian(q), rtol=0, atol=1e-12)


def test_where_the_branch_ends_the_postures_beyond_are_refused(arm):
    """A point the home posture's branch reaches only while the redundant joint stays within
    about 1.05 rad (found by a search; the positioning joints run out of reach beyond): the
    angles up to there have postures, those beyond none, whichever way they are asked, and the
    postures are the same bit for bit; a point beyond the arm's reach has none at all."""
    p = np.array([-0.0212, 0.1268, -0.1509])
    ahead, behind = SelfMotion(arm, p, "joint3"), SelfMotion(arm, p, "joint3")
    assert behind.posture(1.5) is None and behind.posture(-1.5) is None
    for angle in (0.0, 0.5, -0.5, 1.0, -1.0):
        np.testing.assert_array_equal(ahead.posture(angle)[0], behind.posture(angle)[0])
    assert ahead.posture(1.1) is None and ahead.posture(-1.1) is None
    with pytest.raises(StudyError, match="out of reach with joint3 at 1.500 rad"):
        posture_at(arm, p, "joint3", 1.5)
    far = arm.handle_position(np.asarray(arm.config.home, float)) + np.array([0.3, 0.0, 0.0])
    assert SelfMotion(arm, far, "joint3").posture(0.0) is None


def test_the_map_does_not_hang_on_the_steps_or_the_last_bits(arm, monkeypatch):
    """The map of the protocol's grid (every other point) with the self-motion's steps halved
    and with the sphere moved by 1 nm along each axis: the same angles to the search's tolerance
    (1e-4 rad). The sphere lies on the arm's plane of symmetry, so the map is antisymmetric in
    the azimuth, exactly."""
    az, el = MAP_AZIMUTHS[::2], MAP_ELEVATIONS[::2]
    base = posture_map(arm, SPHERE, MAP_AZIMUTHS, el)
    np.testing.assert_array_equal(base, -base[:, ::-1])
    base = base[:, ::2]
    for axis in range(3):
        moved = Sphere(tuple(np.add(SPHERE.centre, 1e-9 * np.eye(3)[axis])), SPHERE.radius)
        np.testing.assert_allclose(posture_map(arm, moved, az, el), base, rtol=0, atol=1e-4)
    monkeypatch.setattr(redundancy, "_TURN_STEP_RAD", redundancy._TURN_STEP_RAD / 2)
    monkeypatch.setattr(redundancy, "_MOVE_STEP_M", redundancy._MOVE_STEP_M / 2)
    np.testing.assert_allclose(posture_map(arm, SPHERE, az, el), base, rtol=0, atol=1e-4)


def test_the_optimal_posture_raises_the_stiffness_limit_where_003_says(arm):
    K = np.linspace(50.0, 2500.0, 50)
    rows = compare_postures(arm, K, np.array([0.0, 1.0]))
    limit = {(r["region"], r["posture"], r["B"]): r for r in rows}
    for region in ("a", "b"):  # full right, full left: a much stiffer wall
        fixed, optimal = limit[(region, "fixed", 0.0)], limit[(region, "optimal", 0.0)]
        assert abs(optimal["angle"]) == pytest.approx(math.pi / 2, abs=0.1)
        assert optimal["boundary"] > 5 * fixed["boundary"]
        assert optimal["K_max"] > 5 * fixed["K_max"]
    c_fixed, c_opt = limit[("c", "fixed", 0.0)], limit[("c", "optimal", 0.0)]
    assert c_opt["boundary"] == pytest.approx(c_fixed["boundary"], rel=0.05)  # hardly changes
    step = K[1] - K[0]
    for r in rows:  # the simulation follows the exact limit (or the grid's end): never above it,
        # below it by at most a grid step and the few percent a run cannot resolve
        expected = min(r["boundary"], K[-1])
        assert expected - step - 0.08 * expected <= r["K_max"] <= r["boundary"]


def test_posture_command_writes_zwidth_csv(tmp_path, capsys):
    from study.cli import main

    csv, plot = tmp_path / "zwidth.csv", tmp_path / "posture.png"
    assert main(["posture", "--K", "100:3000:10", "--B", "0:1:2", "--csv", str(csv),
                 "--plot", str(plot)]) == 0
    lines = csv.read_text().splitlines()
    assert lines[0] == "region,posture,B,K_max,K_marginal" and len(lines) == 1 + 3 * 2 * 2
    assert plot.stat().st_size > 20_000
    assert main(["posture", "--device", "phantom_premium"]) == 2
    assert "needs a redundant arm" in capsys.readouterr().err


def test_the_actuators_keep_the_linearised_limits_at_b_0_and_lower_them_with_damping(arm):
    """The README's figures of the linearised loop (exact limits, N/m): with the actuators and
    the damping that gives 003's joint limits, 297, 2994 and 730 at B = 0, against 298, 2989 and
    729 for ideal actuators and 003's ``2 b / T`` damping; at B = 1 N s/m 892, 3588 and 1323
    against 2279, 4976 and 2711 (regions (a) fixed, (a) optimal, (c))."""
    from study.devices.redundancy import REGIONS, posture_axis
    from study.stability.zwidth import stability_boundary

    ideal = ArmDevice(arm.config.model_copy(update={
        "command_delay_samples": 0, "amplifier_bandwidth_hz": None,
        "damping": (0.0205, 0.0145, 0.0145, 0.0035, 5e-4, 5e-4, 5e-4)}), None)
    B = np.array([0.0, 1.0])

    def limits(device):
        out = []
        for region, posture in (("a", "fixed"), ("a", "optimal"), ("c", "fixed")):
            p, n = SPHERE.contact(*REGIONS[region])
            angle = (optimal_redundant_angle(device, p, n)[0] if posture == "optimal" else 0.0)
            q = posture_at(device, p, "joint3", angle)
            out.append(stability_boundary(posture_axis(device, q, n), 1e-3, B))
        return np.array(out).T  # rows: B

    shipped, before = limits(arm), limits(ideal)
    assert shipped[0] == pytest.approx([297, 2994, 730], abs=1.0)
    assert before[0] == pytest.approx([298, 2989, 729], abs=1.0)
    assert shipped[1] == pytest.approx([892, 3588, 1323], abs=1.0)
    assert before[1] == pytest.approx([2279, 4976, 2711], abs=1.0)
