"""CSV logs: the documented columns, units, dropout filtering, and every bad log refused on one
line that names the file, before anything is written."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from study.errors import LogError
from study.participants.minimum_jerk import minimum_jerk
from study.people_logs.config import LogMapping
from study.people_logs.equilibrium import equilibrium_path
from study.people_logs.read import read_csv_log
from study.people_logs.replay import SETTLE_S, TaskFrame, lay_onto
from study.people_logs.signal import drop_glitches, movement_landmarks
from tests.helpers import REPO, TINY_PROTOCOL, study_command

RATE_HZ = 100.0
WALL = TaskFrame("wall_reach", 1, 0.06, None, np.eye(1))
# Onset and offset at 5 % of the peak speed of a minimum-jerk movement (analytic: the speed is
# 30 s^2 (1 - s)^2 of its mean, peak 1.875, so s (1 - s) = sqrt(0.05 * 1.875 / 30) at s = 0.0594
# and 0.9406 of the 0.8 s movement).
LANDMARKED_S = 0.8 * (1.0 - 2.0 * 0.0594)


def _reach_csv(path: Path, *, header: str = "time_s,x_m", rows: int | None = None,
               units: tuple[float, float] = (1.0, 1.0), trials: int = 2, force: bool = False,
               mutate=None) -> Path:
    """A logged minimum-jerk reach of 0.3 m in 0.8 s, at rest before and after, per trial."""
    t = np.arange(0.0, 2.0, 1.0 / RATE_HZ)
    x, _ = minimum_jerk(t - 0.3, 0.0, 0.3, 0.8)
    lines = [header + (",force_x_n" if force else "") + ",trial"]
    for k in range(trials):
        for ti, xi in zip(t, x):
            cells = [f"{ti / units[0]:.6f}", f"{xi / units[1]:.6f}"]
            if force:
                cells.append("0.5")
            lines.append(",".join(cells + [str(k + 1)]))
    if rows is not None:
        lines = lines[:rows]
    if mutate is not None:
        lines = mutate(lines)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_a_conventional_csv_reads_in_its_units(tmp_path: Path) -> None:
    metres = read_csv_log(_reach_csv(tmp_path / "a.csv"))[0]
    millis = read_csv_log(_reach_csv(tmp_path / "b.csv", header="time_ms,x_mm",
                                     units=(1e-3, 1e-3)))[0]
    assert len(metres.trials) == len(millis.trials) == 2
    # the same values written to 6 decimals in each unit
    np.testing.assert_allclose(millis.trials[0].position_m, metres.trials[0].position_m,
                               atol=1e-6)
    np.testing.assert_allclose(millis.trials[0].time_s, metres.trials[0].time_s, atol=1e-6)


def test_chord_mapping_lays_the_reach_onto_the_task() -> None:
    t = np.arange(0.0, 2.0, 1.0 / RATE_HZ)
    x, _ = minimum_jerk(t - 0.3, 0.0, 0.3, 0.8)
    from study.people_logs.trials import LoggedTrial

    trial = LoggedTrial("log.csv", 1, t, np.column_stack([x, 0.5 * x, 0 * x]), None)
    replay = lay_onto(trial, WALL, LogMapping(), "log.csv: trial 1")
    assert replay.movement_time_s == pytest.approx(LANDMARKED_S, abs=0.015)
    disp, vel, _ = replay.motion(np.array([0.0, replay.movement_time_s, 5.0]))
    assert disp[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert disp[1, 0] == pytest.approx(0.06, rel=1e-6)  # the chord, scaled onto the task's
    # then it comes to rest, where its offset speed carries it over SETTLE_S / 2
    assert vel[2, 0] == pytest.approx(0.0, abs=1e-12)
    v_off = replay.motion(np.array([replay.movement_time_s]))[1][0, 0]
    assert disp[2, 0] == pytest.approx(0.06 + 0.5 * v_off * SETTLE_S, rel=1e-9)


def test_a_stale_first_frame_is_a_glitch() -> None:
    t = np.arange(0.0, 1.0, 1.0 / 85.0)
    x = np.zeros((t.size, 3))
    x[0] = [0.05, -0.02, 0.0]  # the previous trial's last frame
    cleaned = drop_glitches(t, x)
    assert np.isnan(cleaned[0]).all() and not np.isnan(cleaned[1:]).any()


def test_landmarks_take_the_reach_not_the_return() -> None:
    t = np.linspace(0.0, 4.0, 401)
    speed = np.exp(-((t - 1.0) / 0.2) ** 2) + 1.3 * np.exp(-((t - 3.0) / 0.2) ** 2)
    onset, offset = movement_landmarks(t, speed, 0.05, "x")
    assert onset < 1.0 < offset < 2.0


def test_equilibrium_path_solves_its_equation() -> None:
    rng = np.random.default_rng(1)
    drive = np.cumsum(rng.standard_normal((500, 2)), axis=0)
    for mass in (0.0, 2.0):
        x, v, a = equilibrium_path(1e-3, drive, mass, 10.0, 400.0)
        np.testing.assert_allclose(mass * a + 10.0 * v + 400.0 * x, drive, atol=1e-9)
        # and the states follow the equation's dynamics: x' = v to the step's accuracy
        np.testing.assert_allclose(np.diff(x, axis=0) / 1e-3, v[:-1], atol=0.05 * np.abs(v).max())


def _protocol(tmp_path: Path, source: Path, extra: str = "", mode: str = "position") -> Path:
    text = TINY_PROTOCOL.replace("  count: 3\n", f"  count: 3\n  logged:\n    source: {source}\n"
                                                 f"    mode: {mode}\n{extra}", 1)
    path = tmp_path / "p.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _cli(*args: object) -> subprocess.CompletedProcess:
    return study_command(*args)


def test_a_csv_log_replays_through_a_run(tmp_path: Path) -> None:
    log = _reach_csv(tmp_path / "reach.csv")
    out = tmp_path / "out"
    done = _cli("run", _protocol(tmp_path, log), "--out", out)
    assert done.returncode == 0, done.stderr
    import pandas as pd

    trials = pd.read_csv(out / "trials.csv")
    logged = trials[trials["participant"] == "sub-01"]
    assert (logged["participant_kind"] == "logged").all()
    # the logged movement time, not a synthetic draw: between the 5 % landmarks, plus settling
    np.testing.assert_allclose(logged["movement_time_s"], LANDMARKED_S + SETTLE_S, atol=0.015)


@pytest.mark.parametrize("make, message", [
    (lambda p: _reach_csv(p, header="t_s,x_m"), "missing column time_s"),
    (lambda p: _reach_csv(p, header="time_s,x_in"), "column x_in: unknown unit 'in' of position"),
    (lambda p: _reach_csv(p, header="time_s,q_m"), "missing position columns"),
    (lambda p: _reach_csv(p, mutate=lambda ls: ls[:5] + [ls[4]] + ls[5:]), "time repeats"),
    (lambda p: _reach_csv(p, mutate=lambda ls: ls[:5] + [ls[3]] + ls[5:]), "time goes back"),
    (lambda p: _reach_csv(p, mutate=lambda ls: ls[:50] + [ls[i].split(",")[0] + ",,1"
                                                          for i in range(50, 90)] + ls[90:]),
     "longer than mapping.max_gap_s"),
    (lambda p: _reach_csv(p, rows=80), "shorter than a trial"),
    (lambda p: _reach_csv(p, mutate=lambda ls: ls[:9] + ["0.08,abc,1"] + ls[10:]),
     "is not a number"),
])
def test_bad_csv_logs_are_refused_on_one_line(tmp_path: Path, make, message: str) -> None:
    log = make(tmp_path / "bad.csv")
    out = tmp_path / "out"
    done = _cli("run", _protocol(tmp_path, log), "--out", out)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(log) in lines[0] and message in lines[0], done.stderr
    assert not out.exists()


def test_an_unknown_unit_is_refused(tmp_path: Path) -> None:
    log = _reach_csv(tmp_path / "u.csv", header="time_min,x_m")
    done = _cli("validate", _protocol(tmp_path, log))
    assert done.returncode == 2
    assert "unknown unit 'min' of time (allowed: s, ms, us)" in done.stderr


def test_a_force_log_shorter_than_its_trials_is_refused(tmp_path: Path) -> None:
    # as logged, the force must cover the trial (laid on by its chord, it holds after the reach)
    log = _reach_csv(tmp_path / "f.csv", force=True, rows=130)
    done = _cli("validate", _protocol(tmp_path, log, mode="force",
                                      extra="    mapping: {align: as_logged}\n"))
    assert done.returncode == 2
    assert "shorter than a trial" in done.stderr and str(log) in done.stderr


def test_a_recording_without_the_task_topic_is_refused(tmp_path: Path) -> None:
    from study.recording import SessionWriter

    path = tmp_path / "other.mcap"
    with SessionWriter(path, metadata={"participant": "p1"},
                       protocol_yaml=TINY_PROTOCOL) as writer:
        writer.add_state_topic("/other/state", (("x_m", "x, m"),), title="x")
    done = _cli("validate", _protocol(tmp_path, path))
    assert done.returncode == 2
    assert f"{path}: no /device/state topic" in done.stderr


def test_logged_answers_must_be_of_the_planned_conditions(tmp_path: Path) -> None:
    log = _reach_csv(tmp_path / "r.csv")
    done = _cli("validate", _protocol(tmp_path, log, extra="    ratings: log\n"))
    assert done.returncode == 2
    assert "participants.logged.ratings" in done.stderr and "no logged answer" in done.stderr


def test_more_logged_people_than_participants_is_refused(tmp_path: Path) -> None:
    log = _reach_csv(tmp_path / "r.csv")
    text = _protocol(tmp_path, log).read_text().replace("  count: 3\n", "  count: 1\n")
    (tmp_path / "p.yaml").write_text(text)
    done = _cli("validate", tmp_path / "p.yaml")
    assert done.returncode == 0, done.stderr  # one person in one file: fits
    two = tmp_path / "two"
    two.mkdir()
    _reach_csv(two / "a.csv")
    _reach_csv(two / "b.csv")
    text = text.replace(str(log), str(two))
    (tmp_path / "p.yaml").write_text(text)
    done = _cli("validate", tmp_path / "p.yaml")
    assert done.returncode == 2 and "hold 2 people, more than the 1 participants" in done.stderr


def test_a_1d_log_on_a_planar_task_rises_as_told() -> None:
    from study.people_logs.trials import LoggedTrial

    t = np.arange(0.0, 2.0, 1.0 / RATE_HZ)
    x, _ = minimum_jerk(t - 0.3, 0.0, 0.3, 0.8)
    frame = TaskFrame("pick_and_place", 3, 0.3, 0.1, np.eye(3))
    replay = lay_onto(LoggedTrial("a.csv", 1, t, x[:, None], None), frame,
                      LogMapping(lift_scale=2.0), "a.csv: trial 1")
    assert np.isfinite(replay.position_m).all()
    assert np.abs(replay.position_m[:, 1:]).max() == 0.0  # no direction across: no rise


@pytest.mark.parametrize("make, message", [
    (lambda p: _reach_csv(p, mutate=lambda ls: ls[:60] + ls[110:]), "longer than mapping.max_gap_s"),
    (lambda p: _reach_csv(p, rows=1), "holds no samples"),
])
def test_missing_rows_and_empty_logs_are_refused(tmp_path: Path, make, message: str) -> None:
    log = make(tmp_path / "bad.csv")
    done = _cli("validate", _protocol(tmp_path, log))
    assert done.returncode == 2 and message in done.stderr and str(log) in done.stderr, \
        done.stderr


def test_one_person_in_two_formats_is_refused(tmp_path: Path) -> None:
    from study.people_logs.read import read_logs

    folder = tmp_path / "logs"
    folder.mkdir()
    for name in ("a.csv", "b.csv"):  # two sessions of one person, one format: merged
        text = _reach_csv(folder / name).read_text().replace(",trial\n", ",trial,participant\n")
        lines = text.splitlines()
        (folder / name).write_text("\n".join([lines[0]] + [ln + ",p1" for ln in lines[1:]]) + "\n")
    (person,) = read_logs(folder)
    assert person.name == "p1" and len(person.trials) == 4
    samples = REPO / "data" / "logged"
    with pytest.raises(LogError, match="in another format"):
        read_logs(samples)  # sub-01 as a recording and as its CSV export


def test_the_csv_export_fits_the_recorded_hand() -> None:
    """The 200 Hz CSV export of a recorded session, cleaned, filtered and fitted sample by
    sample, gives the hand its recording gives (484.5 N/m, 9.82 N s/m, 1.336 kg): measured
    477.4, 9.64 and 1.331 (the 200 Hz samples and the filter blur the wall's impact)."""
    from study.run.fit import fit_participants

    (fit,) = fit_participants(REPO / "data" / "logged" / "wall_reach_csv", "wall_reach").fits
    assert fit.traits["hand_stiffness"].value == pytest.approx(484.47, rel=0.03)
    assert fit.traits["hand_damping"].value == pytest.approx(9.818, rel=0.05)
    assert fit.traits["hand_mass"].value == pytest.approx(1.336, rel=0.01)
