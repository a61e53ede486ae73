"""Tests of the shipped arm models (device_models/*.urdf + *.yaml) against published references.

References, all independent of Pinocchio and of study.devices.arm:
- PHANTOM Premium: the closed-form mass matrix M, Coriolis matrix C and gravity vector N of
  Cavusoglu, Feygin and Tendick (2002, appendix; the model of 001_4e2ed895d99ab215.txt, whose
  regressor carries the same parameter groups), the tip position
  p = [c1 (l1 c2 + l2 s3), s1 (l1 c2 + l2 s3), l1 s2 - l2 c3] and its derivative.
- 7-DOF redundant arm: the forward kinematics and the Jacobian of 003_477622b73940a82c.txt
  (Appendix 1).
- Virtuose positioning stage: the closed-form forward kinematics of its serial chain.
- Loading: the YAML and URDF files read with yaml and xml.etree.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pydantic
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from study.devices.arm import ArmDevice
from study.devices.arm_config import ArmDeviceConfig, load_arm_config
from study.devices.models import shipped_models_dir

MODELS = ("phantom_premium", "virtuose_6d_positioning", "redundant_7dof")
SHIPPED = (*MODELS, "virtuose_6d_positioning_serial")  # the Virtuose's serial reading too

# Cavusoglu, Feygin and Tendick (2002): PHANTOM Premium parameters (kg, m, kg m^2).
MA, MC, MBE, MDF = 0.0202, 0.0249, 0.2359, 0.1906
IAXX, IAYY, IAZZ = 0.4864e-4, 0.001843e-4, 0.4864e-4
ICXX, ICYY, ICZZ = 0.959e-4, 0.959e-4, 0.0051e-4
IBEXX, IBEYY, IBEZZ = 11.09e-4, 10.06e-4, 0.591e-4
IDFXX, IDFYY, IDFZZ = 7.11e-4, 0.629e-4, 6.246e-4
IBASEYY = 11.87e-4
L1, L2, L3, L5, L6 = 0.215, 0.170, 0.0325, -0.0368, 0.0527
G = 9.81

ANGLE = st.floats(-math.pi, math.pi, allow_nan=False)
SPEED = st.floats(-5.0, 5.0, allow_nan=False)


def _device(name: str, **overrides) -> ArmDevice:
    return ArmDevice.from_file(shipped_models_dir() / f"{name}.yaml", None, **overrides)


@pytest.fixture(scope="module")
def phantom_rigid() -> ArmDevice:
    """The PHANTOM without rotor armature (the published closed forms are of the links only)."""
    return _device("phantom_premium", armature=(0.0, 0.0, 0.0))


def _phantom_mass_matrix(q2: float, q3: float) -> np.ndarray:
    m11 = (1 / 8 * (4 * IAYY + 4 * IAZZ + 8 * IBASEYY + 4 * IBEYY + 4 * IBEZZ + 4 * ICYY
                    + 4 * ICZZ + 4 * IDFYY + 4 * IDFZZ + 4 * L1**2 * MA + L2**2 * MA
                    + L1**2 * MC + 4 * L3**2 * MC)
           + 1 / 8 * (4 * IBEYY - 4 * IBEZZ + 4 * ICYY - 4 * ICZZ
                      + L1**2 * (4 * MA + MC)) * math.cos(2 * q2)
           + 1 / 8 * (4 * IAYY - 4 * IAZZ + 4 * IDFYY - 4 * IDFZZ
                      - L2**2 * MA - 4 * L3**2 * MC) * math.cos(2 * q3)
           + L1 * (L2 * MA + L3 * MC) * math.cos(q2) * math.sin(q3))
    m22 = 1 / 4 * (4 * (IBEXX + ICXX + L1**2 * MA) + L1**2 * MC)
    m23 = -1 / 2 * L1 * (L2 * MA + L3 * MC) * math.sin(q2 - q3)
    m33 = 1 / 4 * (4 * IAXX + 4 * IDFXX + L2**2 * MA + 4 * L3**2 * MC)
    return np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])


def _phantom_coriolis(q2: float, q3: float, qd: np.ndarray) -> np.ndarray:
    qd1, qd2, qd3 = qd
    k2 = 4 * IBEYY - 4 * IBEZZ + 4 * ICYY - 4 * ICZZ
    k3 = -4 * IAYY + 4 * IAZZ - 4 * IDFYY + 4 * IDFZZ + L2**2 * MA + 4 * L3**2 * MC
    lam = L1 * (L2 * MA + L3 * MC)
    c11 = 1 / 8 * (-2 * math.sin(q2) * ((k2 + 4 * L1**2 * MA + L1**2 * MC) * math.cos(q2)
                                        + 2 * lam * math.sin(q3)) * qd2
                   + 2 * math.cos(q3) * (2 * lam * math.cos(q2) + k3 * math.sin(q3)) * qd3)
    c12 = -1 / 8 * ((k2 + L1**2 * (4 * MA + MC)) * math.sin(2 * q2)
                    + 4 * lam * math.sin(q2) * math.sin(q3)) * qd1
    c13 = -1 / 8 * (-4 * lam * math.cos(q2) * math.cos(q3) - k3 * math.sin(2 * q3)) * qd1
    c23 = 1 / 2 * lam * math.cos(q2 - q3) * qd3
    # Printed as +1/2 l1 (l2 ma + l3 mc) cos(q2 - q3) qd2; the Christoffel symbols of the
    # published M give the opposite sign (test_phantom_coriolis_consistent_with_mass_matrix).
    c32 = -1 / 2 * lam * math.cos(q2 - q3) * qd2
    return np.array([[c11, c12, c13], [-c12, 0.0, c23], [-c13, c32, 0.0]])


def _phantom_gravity(q2: float, q3: float) -> np.ndarray:
    n2 = 1 / 2 * G * (2 * L1 * MA + 2 * L5 * MBE + L1 * MC) * math.cos(q2)
    n3 = 1 / 2 * G * (L2 * MA + 2 * L3 * MC - 2 * L6 * MDF) * math.sin(q3)
    return np.array([0.0, n2, n3])


@settings(max_examples=40, deadline=None)
@given(q2=ANGLE, q3=ANGLE, q1=ANGLE)
def test_phantom_mass_matrix_matches_closed_form(phantom_rigid, q1, q2, q3):
    """Reference: Cavusoglu et al. (2002) closed-form M(q) in the PHANTOM's coordinates,
    including M12 = M13 = 0 and M23 = -1/2 l1 (l2 ma + l3 mc) sin(q2 - q3)."""
    m = phantom_rigid.mass_matrix([q1, q2, q3])
    np.testing.assert_allclose(m, _phantom_mass_matrix(q2, q3), rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(q1=ANGLE, q2=ANGLE, q3=ANGLE)
def test_phantom_gravity_matches_closed_form(phantom_rigid, q1, q2, q3):
    """Reference: Cavusoglu et al. (2002) gravity torques N1 = 0,
    N2 = 1/2 g (2 l1 ma + 2 l5 mbe + l1 mc) cos q2,
    N3 = 1/2 g (l2 ma + 2 l3 mc - 2 l6 mdf) sin q3."""
    np.testing.assert_allclose(phantom_rigid.gravity([q1, q2, q3]), _phantom_gravity(q2, q3),
                               rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(q=st.tuples(ANGLE, ANGLE, ANGLE), qd=st.tuples(SPEED, SPEED, SPEED))
def test_phantom_coriolis_matches_closed_form(phantom_rigid, q, qd):
    """Reference: Cavusoglu et al. (2002) Coriolis/centrifugal matrix C(q, qd):
    nonlinear(q, qd) - gravity(q) = C(q, qd) qd, with C32 of the sign the published M implies."""
    qd = np.array(qd)
    coriolis = phantom_rigid.nonlinear(q, qd) - phantom_rigid.gravity(q)
    np.testing.assert_allclose(coriolis, _phantom_coriolis(q[1], q[2], qd) @ qd, rtol=0,
                               atol=1e-12)


def test_phantom_coriolis_consistent_with_mass_matrix():
    """Reference: Christoffel symbols of the published M (central differences):
    c_i = sum_jk 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_j qd_k. It confirms the published C
    except the sign of C32, the centrifugal torque of the upper arm's rotation on the lower arm."""
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(20):
        q, qd = rng.uniform(-math.pi, math.pi, 3), rng.uniform(-5, 5, 3)
        dm = []
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            dm.append((_phantom_mass_matrix(*(q + e)[1:]) - _phantom_mass_matrix(*(q - e)[1:]))
                      / (2 * h))
        c = np.array([sum(0.5 * (dm[k][i, j] + dm[j][i, k] - dm[i][j, k]) * qd[j] * qd[k]
                          for j in range(3) for k in range(3)) for i in range(3)])
        np.testing.assert_allclose(_phantom_coriolis(q[1], q[2], qd) @ qd, c, rtol=0, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(q1=ANGLE, q2=ANGLE, q3=ANGLE)
def test_phantom_tip_and_jacobian_match_closed_form(phantom_rigid, q1, q2, q3):
    """Reference: p = [c1 (l1 c2 + l2 s3), s1 (l1 c2 + l2 s3), l1 s2 - l2 c3] and its analytic
    derivative with respect to (q1, q2, q3)."""
    r = L1 * math.cos(q2) + L2 * math.sin(q3)
    c1, s1 = math.cos(q1), math.sin(q1)
    tip = [c1 * r, s1 * r, L1 * math.sin(q2) - L2 * math.cos(q3)]
    jac = np.array([[-s1 * r, -c1 * L1 * math.sin(q2), c1 * L2 * math.cos(q3)],
                    [c1 * r, -s1 * L1 * math.sin(q2), s1 * L2 * math.cos(q3)],
                    [0.0, L1 * math.cos(q2), L2 * math.sin(q3)]])
    np.testing.assert_allclose(phantom_rigid.handle_position([q1, q2, q3]), tip, rtol=0,
                               atol=1e-14)
    np.testing.assert_allclose(phantom_rigid.handle_jacobian([q1, q2, q3]), jac, rtol=0,
                               atol=1e-14)


def test_phantom_armature_adds_reflected_rotor_inertia(phantom_rigid):
    """Reference: rotor inertia reflected through capstan ratio eta adds eta^2 J_m to the
    diagonal of M in motor coordinates (13.3^2 and 11.2^2 x 10.3 g cm^2)."""
    shipped = _device("phantom_premium")
    expected = np.diag([13.3**2 * 10.3e-7, 11.2**2 * 10.3e-7, 11.2**2 * 10.3e-7])
    for q in ([0.0, 0.0, 0.0], [0.4, -0.3, 0.9], [-1.0, 1.2, -0.5]):
        np.testing.assert_allclose(shipped.mass_matrix(q), _phantom_mass_matrix(q[1], q[2])
                                   + expected, rtol=1e-3, atol=1e-12)


def test_phantom_parallelogram_keeps_coupler_parallel_to_upper_arm(phantom_rigid):
    """Reference: parallelogram geometry; the coupler stays parallel to the upper arm and its far
    end coincides with the lower arm's point l3 behind the elbow, for any (q2, q3)."""
    dev = phantom_rigid
    model, data = dev.model, dev.data
    for q in ([0.2, 0.3, -0.4], [-0.7, 1.1, 0.6]):
        pin.framesForwardKinematics(model, data, dev.joint_map @ np.array(q))
        upper = data.oMf[model.getFrameId("upper_arm", pin.FrameType.BODY)]
        coupler = data.oMf[model.getFrameId("coupler", pin.FrameType.BODY)]
        lower = data.oMf[model.getFrameId("lower_arm", pin.FrameType.BODY)]
        np.testing.assert_allclose(coupler.rotation, upper.rotation, atol=1e-14)
        far_end = coupler.act(np.array([L1, 0.0, 0.0]))
        np.testing.assert_allclose(far_end, lower.act(np.array([0.0, -L3, 0.0])), atol=1e-14)


def _rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _hat(u: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


@settings(max_examples=40, deadline=None)
@given(q=st.tuples(*[ANGLE] * 7))
def test_redundant_arm_matches_paper_kinematics(q):
    """Reference: 003 Appendix 1, p = e^{u3 q1} e^{u2 q2} (d3 u3 + d4 e^{u3 q3} e^{u2 q4} u3) and
    its Jacobian columns J_rk, J_ak (the appendix's last e^{u2 q2} factor of J_r3, J_r4 read as
    q4, as the derivative of p requires); d3 = 0.215 m, d4 = 0.170 m as in the model file."""
    d3, d4 = 0.215, 0.170
    u2, u3 = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    r1, r2, r3, r4, r5, r6 = _rz(q[0]), _ry(q[1]), _rz(q[2]), _ry(q[3]), _rz(q[4]), _ry(q[5])
    reach = d3 * u3 + d4 * r3 @ r4 @ u3
    p = r1 @ r2 @ reach
    jr = [r1 @ _hat(u3) @ r2 @ reach,
          r1 @ r2 @ _hat(u2) @ reach,
          r1 @ r2 @ (d4 * r3 @ _hat(u3) @ r4 @ u3),
          r1 @ r2 @ (d4 * r3 @ r4 @ _hat(u2) @ u3),
          np.zeros(3), np.zeros(3), np.zeros(3)]
    ja = [u3, r1 @ u2, r1 @ r2 @ u3, r1 @ r2 @ r3 @ u2, r1 @ r2 @ r3 @ r4 @ u3,
          r1 @ r2 @ r3 @ r4 @ r5 @ u2, r1 @ r2 @ r3 @ r4 @ r5 @ r6 @ u3]
    dev = _redundant()
    np.testing.assert_allclose(dev.handle_position(q), p, atol=1e-14)
    jac = pin.computeFrameJacobian(dev.model, dev.data, np.array(q),
                                   dev.model.getFrameId(dev.config.handle_frame),
                                   pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(jac[:3], np.column_stack(jr), atol=1e-14)
    np.testing.assert_allclose(jac[3:], np.column_stack(ja), atol=1e-14)


_REDUNDANT: list[ArmDevice] = []


def _redundant() -> ArmDevice:
    if not _REDUNDANT:
        _REDUNDANT.append(_device("redundant_7dof"))
    return _REDUNDANT[0]


def test_redundant_arm_home_is_phantom_like_and_extra_joint_swivels_elbow():
    """Reference: 003's 6-DOF PHANTOM-like posture at home (upper arm forward, forearm down, handle
    at (d3, 0, -d4)); the extra shoulder joint turns the arm about the upper arm's axis, so it
    leaves the handle in place when the forearm is in line with the upper arm and moves it
    otherwise."""
    dev = _redundant()
    home = np.array(dev.config.home)
    np.testing.assert_allclose(dev.handle_position(home), [0.215, 0.0, -0.170], atol=1e-14)
    straight = home.copy()
    straight[3] = 0.0  # forearm in line with the upper arm: the extra joint leaves p unchanged
    swivelled = straight.copy()
    swivelled[2] = 0.7
    np.testing.assert_allclose(dev.handle_position(swivelled), dev.handle_position(straight),
                               atol=1e-14)
    bent = home.copy()
    bent[2] = 0.7
    assert np.linalg.norm(dev.handle_position(bent) - dev.handle_position(home)) > 0.05


@settings(max_examples=40, deadline=None)
@given(q1=ANGLE, q2=ANGLE, q3=ANGLE)
def test_virtuose_tip_matches_closed_form(q1, q2, q3):
    """Reference: forward kinematics of the yaw-shoulder arm whose third motor sets the
    forearm's absolute angle, p = [c1 (l1 c2 + l2 s3), s1 (l1 c2 + l2 s3), l1 s2 - l2 c3],
    l1 = l2 = 0.35 m; and of the serial reading (a motor at the elbow, relative angle),
    the same with q3 replaced by q2 + q3."""
    r = 0.35 * math.cos(q2) + 0.35 * math.sin(q3)
    tip = [math.cos(q1) * r, math.sin(q1) * r, 0.35 * math.sin(q2) - 0.35 * math.cos(q3)]
    np.testing.assert_allclose(_virtuose().handle_position([q1, q2, q3]), tip, atol=1e-14)
    serial = _virtuose("virtuose_6d_positioning_serial")
    r = 0.35 * math.cos(q2) + 0.35 * math.sin(q2 + q3)
    tip = [math.cos(q1) * r, math.sin(q1) * r, 0.35 * math.sin(q2) - 0.35 * math.cos(q2 + q3)]
    np.testing.assert_allclose(serial.handle_position([q1, q2, q3]), tip, atol=1e-14)


_VIRTUOSE: dict[str, ArmDevice] = {}


def _virtuose(name: str = "virtuose_6d_positioning") -> ArmDevice:
    if name not in _VIRTUOSE:
        _VIRTUOSE[name] = _device(name)
    return _VIRTUOSE[name]


def test_virtuose_axes_move_the_handle_along_the_world_axes_at_home():
    """Reference: the closed form above differentiated at home (0, 0, 0): axis 1 moves the
    handle along world y on the lever l1, axis 2 along z on l1, axis 3 along x on l2; the
    serial reading's axis 2 also swings the forearm (column (l2, 0, l1))."""
    np.testing.assert_allclose(_virtuose().handle_jacobian([0.0, 0.0, 0.0]),
                               [[0, 0, 0.35], [0.35, 0, 0], [0, 0.35, 0]], atol=1e-14)
    np.testing.assert_allclose(
        _virtuose("virtuose_6d_positioning_serial").handle_jacobian([0.0, 0.0, 0.0]),
        [[0, 0.35, 0.35], [0.35, 0, 0], [0, 0.35, 0]], atol=1e-14)


def test_virtuose_friction_is_3_n_s_per_m_through_each_axis_lever_at_home():
    """Reference: the sidecar's estimate, 3 N s/m at the handle (the per-axis value 004's
    previous experiment chose, Sect. 3.2) through each axis's lever at home, b_i = 3 |J_i|^2
    with J the handle Jacobian at home; the serial reading has the same device friction at the
    handle at home along the transfer (axis 1) and a different one where its levers differ."""
    for name in ("virtuose_6d_positioning", "virtuose_6d_positioning_serial"):
        dev = _virtuose(name)
        jac = dev.handle_jacobian(dev.config.home)
        np.testing.assert_allclose(dev.config.viscous_friction, 3.0 * (jac**2).sum(axis=0),
                                   rtol=1e-3)


def test_redundant_arm_damping_gives_003s_measured_joint_limits():
    """Reference: 003's measured stiffness limits of the base, shoulder and elbow at T = 1 ms
    (41, 29, 7 N m/rad), against each joint's loop at home with the arm's actuators (the exact
    limit, the spectral radius of the sampled loop, study.stability.zwidth). 003's own reading,
    ``K = 2 b / T``, is that of an ideal loop: the model's damping is 3.3 times its 0.0205,
    0.0145 and 0.0035 N m s, and the delay and lag at those values would leave the elbow 2.1."""
    import dataclasses

    from study.devices.axes import arm_joint_axis, arm_joint_limits
    from study.stability.zwidth import stability_boundary

    cfg = _redundant().config
    assert cfg.command_delay_samples == 1 and cfg.amplifier_bandwidth_hz == 1000.0
    limits = dict(zip(cfg.joints, arm_joint_limits(cfg, 1e-3)["limits"]))
    for joint, measured, passive_b in (("joint1", 41.0, 0.0205), ("joint2", 29.0, 0.0145),
                                       ("joint4", 7.0, 0.0035)):
        assert limits[joint] == pytest.approx(measured, rel=1e-3)
        axis = arm_joint_axis(cfg, joint)
        assert axis.damping / passive_b == pytest.approx(3.31, rel=0.01)
        undamped = stability_boundary(dataclasses.replace(axis, damping=passive_b), 1e-3,
                                      np.array([0.0]))[0]
        assert undamped == pytest.approx(measured / 3.31, rel=0.02)


# -- loading ---------------------------------------------------------------------------------


def _sidecars() -> list[Path]:
    files = []
    for path in sorted(shipped_models_dir().glob("*.yaml")):
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        if isinstance(data, dict) and data.get("type") == "arm":
            files.append(path)
    return files


def test_all_arm_models_are_shipped():
    """Reference: the three models this module documents, the Virtuose in both readings of its
    third axis."""
    assert {p.stem for p in _sidecars()} == set(SHIPPED)


@pytest.mark.parametrize("path", _sidecars(), ids=lambda p: p.stem)
def test_sidecar_loads_and_urdf_parses(path):
    """Reference: the sidecar's own YAML and URDF text: every device joint, coupled joint and the
    handle frame exist; the URDF effort of each motor joint equals the sidecar torque limit."""
    cfg = load_arm_config(path)
    assert cfg.model == path.stem
    dev = ArmDevice(cfg, None, model_dir=path.parent)
    assert dev.n == len(cfg.joints)
    assert dev.model.nv == len(cfg.joints) + len(cfg.coupled_joints)
    root = ET.parse(path.parent / cfg.urdf).getroot()
    effort = {j.get("name"): float(j.find("limit").get("effort"))
              for j in root.iter("joint") if j.find("limit") is not None}
    assert [effort[name] for name in cfg.joints] == list(cfg.torque_limit)
    # a joint no motor turns carries no effort, unless another reading of the same URDF has
    # a motor on it (the Virtuose's absolute and serial readings of its third axis)
    motors_elsewhere = {name for other in _sidecars() if other != path
                        for name in load_arm_config(other).joints
                        if load_arm_config(other).urdf == cfg.urdf}
    assert all(effort[name] == 0.0 for name in cfg.coupled_joints
               if name not in motors_elsewhere)
    assert np.isfinite(dev.handle_position()).all()


def _phantom_dict() -> dict:
    data = yaml.safe_load((shipped_models_dir() / "phantom_premium.yaml").read_text(encoding="utf-8"))
    data["model"] = "phantom_premium"
    return data


def test_unknown_sidecar_key_rejected():
    """Reference: the sidecar schema (extra keys forbidden)."""
    data = _phantom_dict()
    data["backlash"] = 0.001
    with pytest.raises(pydantic.ValidationError, match="backlash"):
        ArmDeviceConfig.model_validate(data)


@pytest.mark.parametrize(("key", "value", "message"), [
    ("torque_limit", [1.0, 1.0], "torque_limit has 2 values for 3 joints"),
    ("armature", [-1.0, 0.0, 0.0], "greater than or equal to 0"),
    ("encoder_resolution", [0.0, 1e-4, 1e-4], "greater than 0"),
    ("viscous_friction", [float("nan"), 0.0, 0.0], "finite"),
    ("coupled_joints", {"elbow": {"wrist": 1.0}}, "not device joints"),
    ("type", "impedance_1dof", "arm"),
    ("substeps", 0, "greater than or equal to 1"),
])
def test_invalid_sidecar_values_rejected(key, value, message):
    """Reference: the sidecar schema (per-joint lengths, signs, finiteness, joint names)."""
    data = _phantom_dict()
    data[key] = value
    with pytest.raises(pydantic.ValidationError, match=message):
        ArmDeviceConfig.model_validate(data)


def test_config_is_frozen():
    """Reference: configs are shared between trials, so they are immutable."""
    cfg = ArmDeviceConfig.model_validate(_phantom_dict())
    with pytest.raises(pydantic.ValidationError):
        cfg.substeps = 3


@pytest.mark.parametrize(("overrides", "message"), [
    ({"coupled_joints": {}}, "neither in joints nor in coupled_joints"),
    ({"joints": ("yaw", "shoulder", "wrist")}, "no joint 'wrist'"),
    ({"handle_frame": "stylus"}, "no frame 'stylus'"),
    ({"urdf": "missing.urdf"}, "no URDF missing.urdf"),
])
def test_device_rejects_config_not_matching_urdf(overrides, message):
    """Reference: the URDF's joint and frame names (phantom_premium.urdf)."""
    data = _phantom_dict()
    data.update(overrides)
    if "joints" in overrides:
        data["coupled_joints"] = {}
    cfg = ArmDeviceConfig.model_validate(data)
    with pytest.raises((ValueError, FileNotFoundError), match=message):
        ArmDevice(cfg, None)
