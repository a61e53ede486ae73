"""Logged participants replaying this platform's recordings on the arm task (pick-and-place on
the Virtuose), position- and force-driven, real and virtual trials.

Reference: the recorded session itself, replayed with the same protocol."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from study.protocol import load_protocol
from study.protocol.plan import make_plan
from study.recording.reader import read_topics
from study.run.runner import run_study
from tests.helpers import REPO

STATE = "/arm/state"


def _protocol(tmp_path: Path, name: str, logged: str = "") -> Path:
    """The friction study cut to one participant and two conditions (C1, C8), once each."""
    text = (REPO / "protocols" / "friction_compensation.yaml").read_text(encoding="utf-8")
    text = text.replace("  count: 10\n", "  count: 1\n" + logged)
    first, last = text.index("  - {name: C2"), text.index("repetitions:")
    text = (text[:first] + '  - {name: C8, levels: {mu1: "on", mu2: "on", mu3: "on"}}\n'
            + text[last:]).replace("repetitions: 2", "repetitions: 1")
    path = tmp_path / f"{name}.yaml"
    path.write_text(text[:text.index("analysis:")], encoding="utf-8")
    return path


def _run(path: Path, out: Path) -> Path:
    protocol = load_protocol(path)
    run_study(protocol, make_plan(protocol), out)
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("arm")
    return _run(_protocol(tmp, "recorded"), tmp / "run")


def _errors(a: Path, b: Path) -> dict[int, tuple[float, float]]:
    """Per trial: RMS distance of the handles (m) and of the hand forces (N)."""
    x = read_topics(a / "sub-01" / "sub-01_ses-01.mcap")[STATE]
    y = read_topics(b / "sub-01" / "sub-01_ses-01.mcap")[STATE]
    out = {}
    for trial in sorted(x["trial"].unique()):
        u, w = x[x["trial"] == trial], y[y["trial"] == trial]
        assert len(u) == len(w)
        handle = [f"handle_{c}_m" for c in "xyz"]
        force = [f"hand_force_{c}_n" for c in "xyz"]
        dp = u[handle].to_numpy() - w[handle].to_numpy()
        df = u[force].to_numpy() - w[force].to_numpy()
        out[int(trial)] = (float(np.sqrt(np.mean(np.sum(dp * dp, axis=1)))),
                           float(np.sqrt(np.mean(np.sum(df * df, axis=1)))))
    return out


@pytest.mark.parametrize("mode", ["position", "force"])
def test_a_recorded_transfer_replays_on_the_arm(recorded: Path, tmp_path: Path,
                                                mode: str) -> None:
    logged = f"  logged:\n    source: {recorded}\n    mode: {mode}\n"
    out = _run(_protocol(tmp_path, mode, logged), tmp_path / "out")
    errors = _errors(recorded, out)
    # trials 1 and 3 real, 2 and 4 virtual; the transfer spans 0.3 m
    for trial, (handle, force) in errors.items():
        assert handle < 3e-4, (trial, handle)  # measured: at most 0.14 mm (force-driven)
        if mode == "force" and trial in (2, 4):
            assert force < 1e-9  # the logged force, applied
        elif trial in (2, 4):  # virtual, position-driven: measured 1e-16 m and 0.0009 N
            assert handle < 1e-9 and force < 0.01, (trial, handle, force)
        else:  # real trials, integrated by Runge-Kutta: measured 0.06 mm and 0.0045 N
            assert force < 0.02, (trial, force)


def test_the_carrier_is_fitted_to_its_recording(recorded: Path) -> None:
    """The carrier's hand, fitted to its recorded virtual trials (variable projection over the
    movement time, the loop's period and sub-step means), is the simulated one."""
    from study.run.fit import fit_participants
    from study.run.session import draw_participant

    (fit,) = fit_participants(recorded, "pick_and_place").fits
    true = draw_participant(load_protocol(recorded.parent / "recorded.yaml"), 0).traits
    for trait in ("hand_stiffness", "hand_damping", "hand_mass"):
        assert fit.traits[trait].value == pytest.approx(true[trait], rel=1e-4), trait
    assert fit.traits["movement_time"].value == pytest.approx(true["movement_time"], rel=0.1)
