"""Fitting participant models to logs, and parameter recovery.

References: statsmodels' OrderedModel for the ordinal fit (both identify the same slope-to-noise
ratio and thresholds); the known traits of simulated participants (``draw_participant``) for
the motor fit and for recovery.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from study.participants.ordinal import even_cutpoints
from study.stats.ordinal_fit import fit_cumulative_probit
from tests.helpers import REPO, TINY_PROTOCOL, study_command


def _cli(*args: object) -> subprocess.CompletedProcess:
    return study_command(*args)


def test_the_ordinal_fit_agrees_with_statsmodels_ordered_model() -> None:
    from statsmodels.miscmodels.ordinal_model import OrderedModel

    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 1.0, 4000)
    latent = 0.4 + 0.9 * x + 1.3 * rng.standard_normal(x.size)
    answers = 1 + np.searchsorted(even_cutpoints(7), latent)
    ours = fit_cumulative_probit(answers, x, (1, 7))
    theirs = OrderedModel(answers, x[:, None], distr="probit").fit(method="bfgs", disp=False)
    thresholds = theirs.model.transform_threshold_params(theirs.params)[1:-1]
    assert ours.slope / ours.noise == pytest.approx(theirs.params[0], rel=0.01)
    np.testing.assert_allclose((even_cutpoints(7) - ours.offset) / ours.noise, thresholds,
                               atol=0.08)  # theirs are free, ours one latent unit apart
    # and the truth, within three standard errors
    for value, se, true in ((ours.offset, ours.offset_se, 0.4), (ours.slope, ours.slope_se, 0.9),
                            (ours.noise, ours.noise_se, 1.3)):
        assert abs(value - true) < 3 * se


def test_the_motor_fit_recovers_the_simulated_hand(logged_run: Path) -> None:
    from study.protocol import load_protocol
    from study.run.fit import fit_participants
    from study.run.session import draw_participant

    result = fit_participants(logged_run, "wall_reach")
    protocol = load_protocol(logged_run.parent / "tiny.yaml")
    for i, fit in enumerate(result.fits):
        true = draw_participant(protocol, i).traits
        for trait in ("hand_stiffness", "hand_damping", "hand_mass"):
            # the recorded forces are exact: only the period's mean position is approximated
            assert fit.traits[trait].value == pytest.approx(true[trait], rel=1e-4), trait
        assert fit.traits["movement_time"].value == pytest.approx(true["movement_time"], rel=0.1)


def test_fit_participants_writes_a_population_a_protocol_samples_from(
        logged_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "population.yaml"
    done = _cli("fit-participants", logged_run, "--task", "wall_reach", "--out", out, "--json")
    assert done.returncode == 0, done.stderr
    fitted = yaml.safe_load(out.read_text())
    assert set(fitted) == {"population", "standard_errors", "people"}
    assert len(fitted["people"]) == 3
    again = _cli("fit-participants", logged_run, "--task", "wall_reach", "--out", out)
    assert again.returncode == 2 and "exists; pass --force" in again.stderr
    protocol = tmp_path / "p.yaml"
    protocol.write_text(TINY_PROTOCOL.replace(
        "  count: 3\n", "  count: 3\n  population_file: population.yaml\n"), encoding="utf-8")
    from study.protocol import load_protocol
    from study.run.session import draw_participant

    loaded = load_protocol(protocol)
    stiffness = fitted["population"]["hand_stiffness"]
    assert loaded.spec.participants.population["hand_stiffness"].mean == stiffness["mean"]
    drawn = draw_participant(loaded, 0).traits["hand_stiffness"]
    assert stiffness["min"] <= drawn <= stiffness["max"]
    assert loaded.inputs and loaded.inputs[0][0] == "population.yaml"


def test_a_bad_population_file_is_refused_on_one_line(tmp_path: Path) -> None:
    (tmp_path / "pop.yaml").write_text("population:\n  hand_stiffness: {mean: 400, sd: -1}\n")
    protocol = tmp_path / "p.yaml"
    protocol.write_text(TINY_PROTOCOL.replace(
        "  count: 3\n", "  count: 3\n  population_file: pop.yaml\n"), encoding="utf-8")
    done = _cli("validate", protocol)
    assert done.returncode == 2
    line, = done.stderr.strip().splitlines()
    assert "participants.population_file" in line and "population.hand_stiffness.sd" in line


def test_a_model_without_a_fitter_is_refused(tmp_path: Path) -> None:
    done = _cli("fit-participants", REPO / "data" / "logged" / "wall_reach", "--task",
                "transparency_chirp", "--model", "passive_grip", "--out", tmp_path / "p.yaml")
    assert done.returncode == 2 and "no fitter" in done.stderr
    done = _cli("fit-participants", REPO / "data" / "logged" / "wall_reach", "--task",
                "pick_and_place", "--out", tmp_path / "p.yaml")
    assert done.returncode == 2 and "the logs are of task wall_reach" in done.stderr


@pytest.mark.reproduction
def test_recovery_of_twenty_participants(tmp_path: Path) -> None:
    """The README's recovery figures: the virtual-wall protocol, 20 participants, a force
    sensor's 0.05 N of white noise on the recorded forces."""
    done = _cli("recover", "--protocol", REPO / "protocols" / "virtual_wall.yaml",
                "--participants", 20, "--force-noise", 0.05, "--jobs", 1, "--json",
                "--plot", tmp_path / "recovery.png")
    assert done.returncode == 0, done.stderr
    rows = {r["trait"]: r for r in json.loads(done.stdout)["traits"]}
    # measured: 0.19 N/m, 0.0088 N s/m, 0.0004 kg; r = 1.00
    assert rows["hand_stiffness"]["rms_error"] < 2.0
    assert rows["hand_damping"]["rms_error"] < 0.05
    assert rows["hand_mass"]["rms_error"] < 0.005
    # measured: r 0.998 and 0.94 (duration and amplitude of 18 trials each)
    assert rows["movement_time"]["correlation"] > 0.99
    assert rows["motor_noise"]["correlation"] > 0.9
    # measured: RMS 0.31 (r 0.90) and 0.43 (r 0.80) latent units, against an SD of 0.5
    assert rows["rating_bias[smoothness]"]["rms_error"] < 0.4
    assert rows["rating_bias[smoothness]"]["correlation"] > 0.8
    assert rows["rating_bias[stiffness]"]["rms_error"] < 0.55
    assert rows["rating_bias[stiffness]"]["correlation"] > 0.7
    assert (tmp_path / "recovery.png").stat().st_size > 10_000


@pytest.mark.reproduction
def test_recovery_of_twenty_carriers(tmp_path: Path) -> None:
    """The README's recovery figures for the friction study's carrier: 20 participants, 16
    virtual and 16 real trials each, 0.05 N of sensor noise."""
    done = _cli("recover", "--protocol", REPO / "protocols" / "friction_compensation.yaml",
                "--participants", 20, "--force-noise", 0.05, "--jobs", 1, "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    rows = {r["trait"]: r for r in result["traits"]}
    # measured: 0.30 N/m, 0.030 N s/m, 0.0009 kg, 0.014 s; r = 1.00
    assert rows["hand_stiffness"]["rms_error"] < 1.0
    assert rows["hand_damping"]["rms_error"] < 0.1
    assert rows["hand_mass"]["rms_error"] < 0.01
    assert rows["movement_time"]["correlation"] > 0.99
    # measured: RMS 0.48, r 0.57 (the effort ratios vary by 8 %: the answers are mostly bias)
    assert rows["rating_bias[perceived_load]"]["rms_error"] < 0.5
    assert rows["rating_bias[perceived_load]"]["correlation"] > 0.5
    assert "rating_bias[realism]" not in rows
    assert any("realism is not fitted" in note for note in result["notes"])
