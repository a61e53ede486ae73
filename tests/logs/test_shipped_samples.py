"""The logged samples the project ships (data/logged/, made by this platform) replay as their
README says."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from study.protocol import load_protocol
from study.protocol.plan import make_plan
from study.recording.reader import read_topics
from study.run.runner import run_study
from tests.helpers import REPO

SAMPLES = REPO / "data" / "logged"


def _replay(tmp_path: Path, source: Path, mapping: str = "") -> Path:
    """The protocol that recorded the samples, its first participant replayed from ``source``."""
    text = (SAMPLES / "wall_reach" / "recorded_with.yaml").read_text(encoding="utf-8")
    text = text.replace("  count: 2\n", f"  count: 1\n  logged:\n    source: {source}\n{mapping}")
    path = tmp_path / "replay.yaml"
    path.write_text(text, encoding="utf-8")
    protocol = load_protocol(path)
    run_study(protocol, make_plan(protocol), tmp_path / "out")
    return tmp_path / "out"


def _handle(path: Path) -> pd.DataFrame:
    return read_topics(path)["/device/state"]


def test_the_csv_sample_replays_the_recorded_session(tmp_path: Path) -> None:
    """The 200 Hz CSV export of sub-01, laid on as logged, filtered at 10 Hz and resampled to
    1 kHz, gives back the recorded handle trajectory within 0.05 mm over the trial they share
    (measured: 0.007 mm), and its
    logged answers (the CSV names each trial's condition)."""
    out = _replay(tmp_path, SAMPLES / "wall_reach_csv",
                  "    mapping:\n      align: as_logged\n")
    recorded = _handle(SAMPLES / "wall_reach" / "sub-01_ses-01.mcap")
    replayed = _handle(out / "sub-01" / "sub-01_ses-01.mcap")
    for trial, rows in replayed.groupby("trial"):
        logged = recorded[recorded["trial"] == trial]["position_m"].to_numpy()
        x = rows["position_m"].to_numpy()
        n = min(len(x), len(logged))
        # a CSV states no movement time: the replay's ends at the logged offset (5 % of the
        # peak speed), before the recorded minimum-jerk reach's end, so its hold ends sooner
        assert 0.8 * len(logged) < n
        assert np.sqrt(np.mean((x[:n] - logged[:n]) ** 2)) < 5e-5
    answers = pd.read_csv(SAMPLES / "wall_reach_csv" / "sub-01.csv").groupby("trial")[
        "rating_stiffness"].first().tolist()
    assert pd.read_csv(out / "trials.csv")["stiffness"].tolist() == answers
