"""001's transparency test on the PHANTOM model (task ``transparency_chirp``), its protocol,
``study lab transparency`` and the bad inputs they refuse.

References: the closed-form frequency response of the arm linearised at its start posture (its
task-space inertia ``(J M^-1 J^T)^-1``, joint damping and stiffness through the Jacobian, the grip
and the virtual springs) for the uncompensated run; 001's Fig. 7 (7 Hz without, 35 Hz with its
cancellation) for the order of magnitude and the direction of the effect.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np
import pytest

from study.cli import main
from study.errors import StudyError
from study.devices.arm import ArmDevice
from study.stability.transparency import estimate_transparency
from study.tasks.transparency_chirp.loop import simulate
from tests.helpers import TRANSPARENCY_PROTOCOL, Sessions, mean_grip, transparency_params

SHORT = ("task.duration_s=20.0", "task.end_hz=66.0")  # 001's sweep rate, up to 66 Hz


@lru_cache(maxsize=None)
def _run(condition: str):
    params = transparency_params(condition, overrides=SHORT)
    return params, simulate(params, mean_grip(), np.random.default_rng(0))


def _linearised_response(params, grip, frequency_hz: np.ndarray) -> np.ndarray:
    """``G_T(j w)`` of the arm linearised at home: ``(Lambda s^2 + B_x s + K_x) x = F_D - F_M``,
    ``F_M = (b_g s + k_g) x`` and ``F_D = c u - K_s x``, so ``x = H u c`` with ``H = (Lambda s^2 +
    (B_x + b_g) s + K_x + k_g + K_s)^-1`` and ``G_T = u.F_M / u.F_D``."""
    device = ArmDevice(params.device, None)
    q = np.asarray(params.device.home, dtype=float)
    jac = device.handle_jacobian(q)
    inverse_t = np.linalg.inv(jac.T)
    lam = np.linalg.inv(jac @ np.linalg.solve(device.mass_matrix(q), jac.T))
    b_joint = np.asarray(params.device.viscous_friction) + np.asarray(params.device.damping)
    b_x = inverse_t @ np.diag(b_joint) @ inverse_t.T
    k_x = inverse_t @ np.diag(params.device.stiffness) @ inverse_t.T
    k_g, b_g = grip.traits["grip_stiffness"], grip.traits["grip_damping"]
    k_s = params.environment.stiffness
    u = np.asarray(params.task.unit_direction)
    out = []
    for f in frequency_hz:
        s = 2j * math.pi * f
        h = np.linalg.inv(lam * s * s + (b_x + b_g * np.eye(3)) * s + k_x + (k_g + k_s) * np.eye(3))
        x = h @ u
        out.append((b_g * s + k_g) * (u @ x) / (1.0 - k_s * (u @ x)))
    return np.array(out)


@pytest.mark.reproduction
def test_the_uncompensated_chirp_follows_the_linearised_arm() -> None:
    params, record = _run("none")
    assert record.status == "ok"
    s = record.samples
    e = estimate_transparency(s["desired_force_n"], s["measured_force_n"], 1000.0,
                              band_hz=(0.0, 66.0))
    ok = e.trusted & (e.frequency_hz <= 40.0)
    assert ok.sum() > 30
    exact = _linearised_response(params, mean_grip(), e.frequency_hz[ok])
    # the arm moves 2 cm: its posture, and so its inertia, hardly change
    assert np.max(np.abs(e.magnitude_db[ok] - 20 * np.log10(np.abs(exact)))) < 1.0
    grid = np.linspace(1.0, 66.0, 6501)
    db = 20 * np.log10(np.abs(_linearised_response(params, mean_grip(), grid)))
    crossing = grid[np.argmax(np.abs(db) >= 3.0)]
    assert record.measures["bandwidth_hz"] == pytest.approx(crossing, rel=0.05)
    assert 5.0 < record.measures["bandwidth_hz"] < 10.0  # 001: 7 Hz


@pytest.mark.reproduction
def test_cancellation_widens_the_bandwidth_and_001s_offline_evaluation_widens_it_more() -> None:
    """Closed loop, the adaptive cancellation (70 % of the dynamic torques: the lagging
    acceleration estimate makes the full cancellation oscillate against the grip) moves the
    grip's resonance up; 001's offline evaluation of the uncompensated recording, the estimated
    manipulator force added back to the measured one, reaches 001's factor of five."""
    _, none = _run("none")
    _, adaptive = _run("adaptive")
    assert adaptive.status == "ok"
    assert adaptive.measures["bandwidth_hz"] > 1.2 * none.measures["bandwidth_hz"]
    assert none.measures["offline_bandwidth_hz"] > 4.0 * none.measures["bandwidth_hz"]
    assert adaptive.measures["estimate_run_error"] < 0.1
    s = adaptive.samples
    assert np.isfinite(s["estimate_error_1"]).all() and np.isfinite(s["damping_estimate_1_n_m_s_per_rad"]).all()
    assert np.isnan(none.samples["estimate_error_1"]).all()  # no adaptive stage: no estimate


def test_the_protocol_validates_with_its_three_conditions(capsys) -> None:
    assert main(["validate", str(TRANSPARENCY_PROTOCOL)]) == 0
    assert "3 conditions x 1 repetitions" in capsys.readouterr().out


@pytest.mark.parametrize("override, fragment", [
    ("task.end_hz=600", "task.end_hz: 600 Hz is not below the Nyquist frequency 500 Hz"),
    ("task.start_hz=120", "task.end_hz: 100 Hz must exceed start_hz 120 Hz"),
    ("task.direction=[0, 0, 0]", "task.direction: must not be the zero vector"),
    ("task.offline_filter_hz=700", "task.offline_filter_hz: 700 Hz is not below"),
    ("task.duration_s=2.0", "task.duration_s: 2 s is shorter than the 2.01 s 001's offline "
                            "evaluation needs"),
    ("device.model=redundant_7dof", "the device model is chosen in the protocol"),
])
def test_bad_chirps_get_one_line_and_exit_2(override, fragment, capsys) -> None:
    assert main(["validate", str(TRANSPARENCY_PROTOCOL), "--set", override]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err


def test_an_arm_of_other_than_three_joints_is_refused(write_protocol, capsys) -> None:
    text = TRANSPARENCY_PROTOCOL.read_text().replace("model: phantom_premium ",
                                                     "model: redundant_7dof ")
    text = text.replace("[0.3, 0.3, 0.3]", "[0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]")
    text = text.replace("[0.01, 0.01, 0.005]", "[0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]")
    assert main(["validate", str(write_protocol(text))]) == 2
    err = capsys.readouterr().err
    assert "device.model: redundant_7dof has 7 joints; the chirp test records and evaluates " \
           "three" in err and len(err.strip().splitlines()) == 1, err


def test_a_stage_that_needs_a_force_sensor_is_refused_in_a_task_without_one(capsys) -> None:
    from tests.helpers import REPO

    code = main(["validate", str(REPO / "protocols" / "coupling_variants.yaml"), "--set",
                 "controller.chain[4]={stage: adaptive_cancellation}"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert ("adaptive_cancellation reads a force sensor at the handle; the pick_and_place task "
            "has none (tasks with one: transparency_chirp)") in err


def test_study_transparency_refuses_a_recording_without_forces(tmp_path, capsys) -> None:
    path = Sessions(tmp_path).write("sub-01_ses-01.mcap")
    assert main(["lab", "transparency", str(path), "--band", "0", "100"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "no state topic records desired_force_n and measured_force_n" in err
    assert main(["lab", "transparency", str(path)]) == 2
    assert "outside a run folder: give the chirp's band" in capsys.readouterr().err
    assert main(["lab", "transparency", str(tmp_path / "nothing.mcap")]) == 2
    assert "no such file or run folder" in capsys.readouterr().err


@pytest.mark.long
def test_a_transparency_run_reports_bandwidth_per_condition(small_runs, tmp_path, capsys) -> None:
    """On the session's small run (one grip, 6 s chirps to 20 Hz): ``study lab transparency``
    reads each trial's bandwidth back from its recording, and the report compares the
    conditions with 001's published bandwidths."""
    out = small_runs.copy("transparency", tmp_path / "run")  # the report writes into it
    assert main(["transparency", str(out), "--json", "--plot", str(tmp_path / "bode.png")]) == 0
    rows = json.loads(capsys.readouterr().out)["trials"]
    assert sorted({r["condition"] for r in rows}) == ["adaptive", "model_based", "none"]
    assert len(rows) == 3
    # read back from the recordings, the bandwidth is the trial's own measure
    import csv

    trials = {(r["participant"], r["condition"]): r
              for r in csv.DictReader((out / "trials.csv").open())}
    for row in rows:
        assert row["bandwidth_hz"] == pytest.approx(
            float(trials[(row["participant"], row["condition"])]["bandwidth_hz"]))
    assert (tmp_path / "bode.png").stat().st_size > 10_000
    assert main(["report", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["reference"] == "none"
    rows = {r["condition"]: r for r in report["bandwidth"]}
    assert rows["none"]["published_bandwidth_hz"] == 7.0
    assert rows["adaptive"]["published_bandwidth_hz"] == 35.0
    assert rows["adaptive"]["extension"] > 1.2
    assert (out / "bandwidth.csv").read_text().startswith("condition,n,bandwidth_hz")
    assert (out / "figures" / "transparency.png").stat().st_size > 10_000


@pytest.mark.reproduction
def test_001s_offline_bandwidth_follows_the_filters_cut_off() -> None:
    """The README's reading of 001's offline evaluation: its bandwidth is set by the zero-phase
    filter's cut-off (about 0.88 of it), not by the device."""
    from study.control.offline_cancellation import offline_cancellation

    params, record = _run("none")
    device = ArmDevice(params.device, None)
    ratios = []
    for cutoff in (30.0, 50.0):
        result = offline_cancellation(record.samples, 1000.0, device, params.task.unit_direction,
                                      filter_hz=cutoff)
        bandwidth = estimate_transparency(record.samples["desired_force_n"],
                                          result.compensated_force, 1000.0,
                                          band_hz=(0.0, 66.0)).bandwidth_hz
        ratios.append(bandwidth / cutoff)
    assert all(0.8 < r < 0.95 for r in ratios), ratios


def test_eq_12_as_printed_returns_each_samples_torque_and_lags_it() -> None:
    """001's Eq. 12-13 as printed (study.control.offline_cancellation.printed_cancellation)
    against a second implementation, ``numpy.linalg.pinv`` of each sample's regressor: at no lag
    ``Y_k psi_k`` is the sample's own torque (the right pseudo-inverse's identity), ``n`` samples
    late it is ``Y_k pinv(Y_(k-n)) tau_P,(k-n)``."""
    from study.control.offline_cancellation import filter_chirp, printed_cancellation

    params, record = _run("none")
    device = ArmDevice(params.device, None)
    chirp = filter_chirp(record.samples, 1000.0, device, 50.0)
    u = np.asarray(params.task.unit_direction)
    forces = printed_cancellation(chirp, u, [0, 3])
    tau_p = chirp.target - chirp.stage
    for k in (0, 2, 1500, 9000, len(tau_p) - 1):
        jt = chirp.jacobian[k].T
        assert forces[0][k] == pytest.approx(np.linalg.solve(jt, tau_p[k]) @ u, rel=1e-9,
                                             abs=1e-12)
        if k >= 3:
            late = chirp.rows[k] @ np.linalg.pinv(chirp.rows[k - 3]) @ tau_p[k - 3]
            assert forces[3][k] == pytest.approx(np.linalg.solve(jt, late) @ u, rel=1e-7,
                                                 abs=1e-9)
        else:
            assert forces[3][k] == 0.0  # no estimate yet
    with pytest.raises(StudyError, match="lag -1"):
        printed_cancellation(chirp, u, [-1])


@pytest.mark.long
def test_study_lab_cancellation_maps_the_offline_bandwidth(small_runs, capsys) -> None:
    """On the session's small run (one 6 s chirp to 20 Hz per condition; the uncompensated grip
    resonates near 7 Hz): the map's shape; Eq. 13 at gain 1 and no lag equal to the batch
    estimate at the same cut-off, both returning the desired force up to the filter; a cut-off
    below the resonance leaves the closed-loop bandwidth; bad input refused."""
    run = str(small_runs.path("transparency"))
    assert main(["lab", "cancellation", run, "--gain", "0.5", "1", "--lag", "0", "2",
                 "--filter", "3", "10", "--batch-filter", "3", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["condition"] == "none" and out["trials"] == 1
    printed, batch = np.array(out["printed_hz"], dtype=float), np.array(out["batch_hz"])
    assert printed.shape == (2, 2, 2) and batch.shape == (2,)
    assert printed[1, 0, 1] == pytest.approx(batch[1], rel=0.05)
    assert printed[0] == pytest.approx(out["closed_loop_hz"], rel=0.05)
    assert batch[0] == pytest.approx(out["closed_loop_hz"], rel=0.05)
    assert batch[1] > 1.5 * out["closed_loop_hz"]  # the resonance filtered away
    assert out["printed_span_hz"] == [printed.min(), printed.max()]
    assert main(["lab", "cancellation", run, "--condition", "fast"]) == 2
    assert "no condition 'fast'" in capsys.readouterr().err
    assert main(["lab", "cancellation", run, "--gain", "0"]) == 2
    assert main(["lab", "cancellation", run, "--filter", "600"]) == 2
    assert "Nyquist" in capsys.readouterr().err
