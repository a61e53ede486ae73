"""A real recording of human reaching replayed on the arm task (pick-and-place on the Virtuose).

The data: one participant's 45 reach-to-grasp movements, motion capture at ~85 Hz, no force
(kinesis, Campagnoli; see the shared data's README). It is read through the CSV path with a
column mapping for its format, its dropouts (``fingersOccluded``) and glitches bridged, low-passed
at 10 Hz before differentiating, resampled to the controller's rate and laid onto the transfer by
its chord. Skipped where the data is absent (a user's fresh clone).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.helpers import REPO

DATA = REPO.parent / "shared" / "data" / "logged" / "kinesis_reach" / "rtgData.txt"

pytestmark = pytest.mark.skipif(not DATA.is_file(), reason="the kinesis recording is absent")

FORMAT = f"""\
  logged:
    source: {DATA}
    mode: position
    skip_unusable_trials: true
    format:
      columns: {{time: globalTime, position: [indexXraw, indexYraw, indexZraw],
                participant: subjName, trial: trialN, dropout: fingersOccluded}}
      units: {{time: ms, position: mm}}
      delimiter: "\\t"
"""


def _protocol(tmp_path: Path) -> Path:
    text = (REPO / "protocols" / "friction_compensation.yaml").read_text(encoding="utf-8")
    start = text.index("  count: 10")
    end = text.index("\n", start)
    end = text.index("\n", end + 1)  # the model line
    text = text[:start] + "  count: 1\n  model: synthetic\n" + FORMAT + text[end + 1:]
    text = text.replace("repetitions: 2", "repetitions: 1")
    first = text.index("  - {name: C2")
    last = text.index("repetitions:")
    text = text[:first] + "  - {name: C8, levels: {mu1: \"on\", mu2: \"on\", mu3: \"on\"}}\n" \
        + text[last:]
    text = text[:text.index("analysis:")]  # two conditions: no ANOVA to run
    path = tmp_path / "kinesis.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_real_reaches_are_read_and_laid_onto_the_transfer() -> None:
    from study.errors import LogError
    from study.participants.logged import LoggedCarrier
    from study.people_logs.config import LogColumns, LogFormat, LogMapping
    from study.people_logs.read import read_logs
    from study.people_logs.replay import lay_onto
    from tests.helpers import friction_params

    fmt = LogFormat(columns=LogColumns(
        time="globalTime", position=["indexXraw", "indexYraw", "indexZraw"],
        participant="subjName", trial="trialN", dropout="fingersOccluded"),
        units={"time": "ms", "position": "mm"}, delimiter="\t")
    (person,) = read_logs(DATA, fmt)
    assert person.name == "cc25" and len(person.trials) == 45
    frame = LoggedCarrier.frame_of(friction_params())
    replays, refused = [], []
    for trial in person.trials:
        try:
            replays.append(lay_onto(trial, frame, LogMapping(), f"trial {trial.trial}"))
        except LogError as exc:
            refused.append(str(exc))
    # two trials lose the marker for longer than can be bridged before the reach ends
    assert len(replays) == 43 and all("max_gap_s" in r for r in refused)
    times = np.array([r.movement_time_s for r in replays])
    peaks = np.array([np.abs(r.velocity_m_s[:, 0]).max() for r in replays])
    # reach-to-grasp of ~30 cm laid onto the 30 cm transfer: 0.9-2 s, peak 0.3-0.9 m/s
    assert 0.9 < times.min() and times.max() < 2.1
    assert 0.2 < peaks.min() and peaks.max() < 1.0
    for r in replays:  # each ends on the end target, its apex at the via point
        end = r.motion(np.array([r.movement_time_s]))[0][0]
        assert end[0] == pytest.approx(frame.chord_m, rel=1e-9)
        assert r.position_m[:, 1].max() == pytest.approx(frame.lift_m, rel=1e-6)


def test_the_real_reaches_replay_on_the_arm(tmp_path: Path) -> None:
    from study.protocol import load_protocol
    from study.protocol.plan import make_plan
    from study.recording.reader import read_topics
    from study.run.runner import run_study

    protocol = load_protocol(_protocol(tmp_path))
    plan = make_plan(protocol)
    assert any("2 of 45 logged trials of cc25" in w for w in plan.warnings)
    out = tmp_path / "out"
    run_study(protocol, plan, out)
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 4 and (trials["status"] == "ok").all()
    assert (trials["participant_kind"] == "logged").all()
    virtual = trials[trials["kind"] == "virtual"]
    assert virtual["realism"].notna().all()  # answered by the rating model from the physics
    state = read_topics(out / "sub-01" / "sub-01_ses-01.mcap")["/arm/state"]
    # the replayed handle follows the logged path laid onto the transfer within a few cm
    # (the arm's residual dynamics and the object pull it off the hand's equilibrium point)
    for trial, rows in state.groupby("trial"):
        target = rows[["hand_target_y_m", "hand_target_z_m"]].to_numpy()
        handle = rows[["handle_y_m", "handle_z_m"]].to_numpy()
        rms = float(np.sqrt(np.mean(np.sum((target - handle) ** 2, axis=1))))
        assert rms < 0.03, (trial, rms)
