"""Logged participants replaying this platform's recordings on the wall-reach task.

References: the logged run itself. Replayed position-driven through the logged participants'
own impedance against the same device and controller, the handle must follow the logged
trajectory (the equilibrium point is rebuilt from the logged motion and force, Gomi and Kawato
1997); force-driven, the hand force must be the logged one; against another controller the same
command must meet other forces.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.protocol import load_protocol
from study.protocol.plan import make_plan
from study.recording.reader import read_topics
from study.run.runner import run_study
from tests.helpers import TINY_PROTOCOL

STATE = "/device/state"


def _replay_protocol(tmp_path: Path, source: Path, *, mode: str = "position", count: int = 3,
                     extra: str = "", text: str = TINY_PROTOCOL) -> Path:
    text = text.replace("  count: 3\n", f"  count: {count}\n  logged:\n    source: {source}\n"
                                        f"    mode: {mode}\n{extra}", 1)
    path = tmp_path / f"replay_{mode}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _run(path: Path, out: Path) -> Path:
    protocol = load_protocol(path)
    run_study(protocol, make_plan(protocol), out)
    return out


def _errors(a: Path, b: Path, participants: list[str]) -> tuple[float, float]:
    """Largest per-trial RMS difference of handle position (m) and hand force (N)."""
    worst_x = worst_f = 0.0
    for p in participants:
        x = read_topics(a / p / f"{p}_ses-01.mcap")[STATE]
        y = read_topics(b / p / f"{p}_ses-01.mcap")[STATE]
        for trial in sorted(x["trial"].unique()):
            u, w = x[x["trial"] == trial], y[y["trial"] == trial]
            assert len(u) == len(w)
            worst_x = max(worst_x, float(np.sqrt(np.mean((u["position_m"].to_numpy()
                                                         - w["position_m"].to_numpy()) ** 2))))
            worst_f = max(worst_f, float(np.sqrt(np.mean((u["hand_force_n"].to_numpy()
                                                         - w["hand_force_n"].to_numpy()) ** 2))))
    return worst_x, worst_f


@pytest.fixture(scope="module")
def position_replay(logged_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("position")
    shutil.copytree(logged_run, tmp / "logs")
    return _run(_replay_protocol(tmp, Path("logs")), tmp / "out")  # relative to the protocol


def test_position_replay_reproduces_the_handle_trajectory(logged_run: Path,
                                                          position_replay: Path) -> None:
    # measured: 1.3e-6 m and 0.012 N (the hold's mean position is trapezoidal in the rebuild)
    x_error, f_error = _errors(logged_run, position_replay, ["sub-01", "sub-02", "sub-03"])
    assert x_error < 1e-5  # the workspace is 0.1 m
    assert f_error < 0.05


def test_position_replay_of_the_same_plan_keeps_the_logged_answers(logged_run: Path,
                                                                   position_replay: Path) -> None:
    logged = pd.read_csv(logged_run / "trials.csv")
    replayed = pd.read_csv(position_replay / "trials.csv")
    assert (replayed["participant_kind"] == "logged").all()
    assert "participant_kind" not in logged.columns
    assert replayed["stiffness"].tolist() == logged["stiffness"].tolist()
    assert replayed["condition"].tolist() == logged["condition"].tolist()
    np.testing.assert_allclose(replayed["peak_force_n"], logged["peak_force_n"], rtol=1e-3)


def test_force_replay_applies_the_logged_hand_force(logged_run: Path, tmp_path: Path) -> None:
    out = _run(_replay_protocol(tmp_path, logged_run, mode="force"), tmp_path / "out")
    x_error, f_error = _errors(logged_run, out, ["sub-01", "sub-02", "sub-03"])
    assert f_error < 1e-9
    # Open-loop force replay drifts a little: the tick's mean hand force is held over the tick,
    # which gives the logged momentum but not quite the logged position (measured 0.22 mm).
    assert x_error < 1e-3


def test_another_controller_meets_the_same_command_with_other_forces(
        logged_run: Path, tmp_path: Path) -> None:
    text = TINY_PROTOCOL.replace("  damping: 1.0\n", "  damping: 6.0\n", 1)
    out = _run(_replay_protocol(tmp_path, logged_run, text=text), tmp_path / "out")
    x_error, f_error = _errors(logged_run, out, ["sub-01"])
    assert f_error > 0.1  # measured about 0.5 N
    assert 1e-5 < x_error < 5e-3  # the same command: the handle moves nearly alike


def test_mixed_kinds_leave_the_synthetic_participants_as_they_were(
        logged_run: Path, tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(logged_run / "sub-01" / "sub-01_ses-01.mcap", logs / "a.mcap")
    out = _run(_replay_protocol(tmp_path, logs, count=3, extra="    ratings: model\n"),
               tmp_path / "out")
    logged = pd.read_csv(logged_run / "trials.csv")
    mixed = pd.read_csv(out / "trials.csv")
    kinds = mixed.groupby("participant")["participant_kind"].first().to_dict()
    assert kinds == {"sub-01": "logged", "sub-02": "synthetic", "sub-03": "synthetic"}
    synthetic = mixed[mixed["participant_kind"] == "synthetic"].drop(columns="participant_kind")
    expected = logged[logged["participant"] != "sub-01"]
    pd.testing.assert_frame_equal(synthetic.reset_index(drop=True),
                                  expected.reset_index(drop=True))
    from study.recording.reader import inspect_recording

    session = inspect_recording(out / "sub-01" / "sub-01_ses-01.mcap").metadata["session"]
    assert session["participant_kind"] == "logged"
    assert session["logged.ratings"] == "model"
    assert session["logged.sources"].endswith("a.mcap")
    other = inspect_recording(out / "sub-02" / "sub-02_ses-01.mcap").metadata["session"]
    assert other["participant_kind"] == "synthetic"


def test_analyze_treats_both_kinds_alike(logged_run: Path, tmp_path: Path) -> None:
    """The mixed run's ANOVA is statsmodels AnovaRM's on its cell means, every participant in."""
    from statsmodels.stats.anova import AnovaRM

    from study.run.analysis import analyze_run

    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(logged_run / "sub-01" / "sub-01_ses-01.mcap", logs / "a.mcap")
    out = _run(_replay_protocol(tmp_path, logs, count=3), tmp_path / "out")
    (result,) = analyze_run(out)
    assert result.n_subjects == 3
    trials = pd.read_csv(out / "trials.csv")
    cells = trials.groupby(["participant", "wall", "coupling"], as_index=False)["stiffness"].mean()
    table = AnovaRM(cells, "stiffness", "participant", within=["wall", "coupling"]).fit().anova_table
    compared = [e for e in result.effects if np.isfinite(e.F)]  # NaN: no error variance
    assert compared
    for effect in compared:
        assert effect.F == pytest.approx(table.loc[effect.effect, "F Value"], rel=1e-9)


def _cli(*args: object):
    from tests.helpers import study_command

    return study_command(*args)


def test_study_replay_reports_how_the_handle_followed_the_log(position_replay: Path,
                                                              tmp_path: Path) -> None:
    import json

    done = _cli("replay", position_replay, "--json", "--plot", tmp_path / "replay.png")
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)["trials"]
    assert len(rows) == 3 * 8
    assert max(r["rms_error_mm"] for r in rows) < 1e-2  # 1e-5 m, as above
    assert min(r["extent_mm"] for r in rows) > 40  # the reach: 5 cm to the wall and beyond
    assert (tmp_path / "replay.png").stat().st_size > 10_000


def test_a_run_resumes_only_with_the_logs_it_started_with(logged_run: Path,
                                                          tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(logged_run / "sub-01" / "sub-01_ses-01.mcap", logs / "a.mcap")
    protocol = _replay_protocol(tmp_path, logs, count=1)
    out = tmp_path / "out"
    assert _cli("run", protocol, "--out", out).returncode == 0
    shutil.copy(logged_run / "sub-02" / "sub-02_ses-01.mcap", logs / "a.mcap")
    done = _cli("run", protocol, "--out", out, "--resume")
    assert done.returncode == 2
    assert "changed: inputs" in done.stderr


def test_a_run_folder_reloads_its_logs_from_where_it_ran(position_replay: Path) -> None:
    from study.run.folder import load_run_protocol

    protocol = load_run_protocol(position_replay)  # its protocol.yaml names the logs relatively
    assert protocol.logged is not None and len(protocol.logged) == 3


def test_a_run_folder_refuses_logs_changed_since_the_run(logged_run: Path, tmp_path: Path) -> None:
    from study.errors import RunFolderError
    from study.run.folder import load_run_protocol

    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(logged_run / "sub-01" / "sub-01_ses-01.mcap", logs / "a.mcap")
    out = _run(_replay_protocol(tmp_path, logs, count=1), tmp_path / "out")
    assert load_run_protocol(out).logged is not None
    shutil.copy(logged_run / "sub-02" / "sub-02_ses-01.mcap", logs / "a.mcap")
    with pytest.raises(RunFolderError, match="a.mcap .* is not the file the run read"):
        load_run_protocol(out)


def test_a_force_driven_run_replays_position_driven(logged_run: Path, tmp_path: Path) -> None:
    """A force-driven run records its hands without impedance (0): replayed position-driven,
    its recordings take the rating model's impedance instead."""
    forced = _run(_replay_protocol(tmp_path, logged_run, mode="force"), tmp_path / "f")
    again = tmp_path / "again"
    again.mkdir()
    out = _run(_replay_protocol(again, forced), again / "out")
    assert (pd.read_csv(out / "trials.csv")["status"] == "ok").all()
