"""Tests of the synthetic participant (study.participants.synthetic).

References: the closed-form expected rating of the documented perception-plus-probit model (the
Weber-law perceptual noise and the probit noise add as independent normals), the minimum-jerk
formula of Flash and Hogan (1985) written out here, the documented noise model of the reach, and
re-runs with generators of the same seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from study.participants.contract import Question
from study.participants.perception import WallFeatures
from study.participants.population import TraitDistribution
from study.participants.synthetic import DEFAULT_POPULATION, SyntheticParticipant

HARD = Question("hardness", (1, 7), "felt_stiffness")
SMOOTH = Question("smoothness", (0, 4), "smoothness")
QUESTIONS = [HARD, SMOOTH]

TRAITS = {name: dist.mean for name, dist in DEFAULT_POPULATION.items() if name != "rating_bias"}
BIASES = {"hardness": 0.3, "smoothness": -0.2}


def _features(stiffness: float = 1000.0, vibration: float = 0.0) -> dict[str, float]:
    return WallFeatures(felt_stiffness_n_per_m=stiffness, vibration_rms_n=vibration,
                        peak_force_n=3.0, max_penetration_m=3e-3, contact_time_s=1.0,
                        saturation_time_s=0.0)._asdict()


def _expected_rating(mu: float, sd: float, scale: tuple[int, int]) -> float:
    """E[lo + #{j : y* > c_j}] for y* ~ N(mu, sd^2) and cut-points one unit apart about 0."""
    lo, hi = scale
    n = hi - lo + 1
    cut = np.arange(1, n) - n / 2.0
    return lo + float(np.sum(norm.sf((cut - mu) / sd)))


def _mean_rating(participant, features, question, n, seed):
    rng = np.random.default_rng(seed)
    answers = np.array([participant.rate(features, [question], rng)[question.name]
                        for _ in range(n)])
    return answers.mean(), answers.std(ddof=1) / math.sqrt(n), answers


@pytest.mark.parametrize("stiffness", [0.0, 300.0, 1000.0, 3000.0])
def test_stiffness_rating_matches_closed_form_expectation(stiffness):
    """Reference: closed form of the documented model. Perceived log-stiffness has SD equal to
    the Weber fraction w and the probit noise is N(0, 1), so the latent judgement is
    N(g (log k - log k_ref) + bias, 1 + g^2 w^2); the mean of 4000 answers is within 4 SE of the
    expected answer (a wall never felt counts as 1 N/m)."""
    participant = SyntheticParticipant(traits=TRAITS, biases=BIASES)
    g, w = TRAITS["rating_gain"], TRAITS["stiffness_weber"]
    felt = max(stiffness, 1.0)
    mu = g * (math.log(felt) - math.log(TRAITS["stiffness_reference"])) + BIASES["hardness"]
    expected = _expected_rating(mu, math.sqrt(1.0 + (g * w) ** 2), HARD.scale)
    mean, se, answers = _mean_rating(participant, _features(stiffness=stiffness), HARD, 4000, 9)
    assert answers.min() >= 1 and answers.max() <= 7
    assert mean == pytest.approx(expected, abs=4 * se + 1e-9)


def test_ratings_rise_with_felt_stiffness():
    """Reference: the closed-form expectation above is increasing in log stiffness; simulated
    means over 3000 answers each rise from a soft (300 N/m) to a hard (3000 N/m) wall by far
    more than their standard errors, and so does every intermediate step."""
    participant = SyntheticParticipant(traits=TRAITS, biases=BIASES)
    levels = [300.0, 600.0, 1200.0, 3000.0]
    means, ses = zip(*[_mean_rating(participant, _features(stiffness=k), HARD, 3000, i)[:2]
                       for i, k in enumerate(levels)])
    for (m0, s0), (m1, s1) in zip(zip(means, ses), zip(means[1:], ses[1:])):
        assert m1 - m0 > 4 * math.hypot(s0, s1)
    assert means[-1] - means[0] > 2.0


@pytest.mark.parametrize("vibration", [0.0, 0.05, 0.5])
def test_smoothness_rating_matches_closed_form_expectation(vibration):
    """Reference: closed form of the documented smoothness response,
    eta = g (0.5 - log(1 + vibration / threshold)) + bias, with N(0, 1) probit noise only."""
    participant = SyntheticParticipant(traits=TRAITS, biases=BIASES)
    g = TRAITS["rating_gain"]
    mu = g * (0.5 - math.log1p(vibration / TRAITS["vibration_threshold"])) + BIASES["smoothness"]
    expected = _expected_rating(mu, 1.0, SMOOTH.scale)
    mean, se, answers = _mean_rating(participant, _features(vibration=vibration), SMOOTH, 4000, 2)
    assert answers.min() >= 0 and answers.max() <= 4
    assert mean == pytest.approx(expected, abs=4 * se + 1e-9)


def test_same_seed_same_answers():
    """Reference: a second run with a generator of the same seed (identical answers to a whole
    questionnaire, repeated); a different seed changes at least one of 50 answers."""
    participant = SyntheticParticipant(traits=TRAITS, biases=BIASES)
    feats = _features(stiffness=900.0, vibration=0.04)

    def answers(seed):
        rng = np.random.default_rng(seed)
        return [participant.rate(feats, QUESTIONS, rng) for _ in range(25)]

    assert answers(5) == answers(5)
    assert answers(5) != answers(6)


def test_draw_is_reproducible_and_respects_the_population():
    """Reference: a second draw from a generator of the same seed, and the population's bounds;
    a trait given with sd = 0 in the population comes out as exactly its mean."""
    population = {"hand_mass": TraitDistribution(mean=1.2, sd=0.0, min=1.0, max=2.0)}
    a = SyntheticParticipant.draw(population, QUESTIONS, np.random.default_rng(17))
    b = SyntheticParticipant.draw(population, QUESTIONS, np.random.default_rng(17))
    c = SyntheticParticipant.draw(population, QUESTIONS, np.random.default_rng(18))
    assert a == b
    assert a != c
    assert a.traits["hand_mass"] == 1.2
    assert set(a.traits) == set(DEFAULT_POPULATION) - {"rating_bias"}
    assert set(a.biases) == {q.name for q in QUESTIONS}
    for name, value in a.traits.items():
        dist = DEFAULT_POPULATION[name]
        assert dist.min <= value <= dist.max


def test_reach_without_noise_is_the_minimum_jerk_formula():
    """Reference: the minimum-jerk formula of Flash and Hogan, x0 + A (10 s^3 - 15 s^4 + 6 s^5)
    with s = t / D, and its derivative; with no motor noise D is the trait movement_time."""
    participant = SyntheticParticipant(traits={**TRAITS, "motor_noise": 0.0}, biases={})
    t = np.arange(0, 2000) * 1e-3
    pos, vel, duration = participant.reach(t, -0.05, 0.01, np.random.default_rng(0))
    assert duration == TRAITS["movement_time"]
    s = np.clip(t / duration, 0.0, 1.0)
    amp = 0.06
    np.testing.assert_allclose(pos, -0.05 + amp * (10 * s**3 - 15 * s**4 + 6 * s**5), atol=1e-15)
    np.testing.assert_allclose(vel, amp / duration * 30 * s**2 * (1 - s) ** 2, atol=1e-13)


def test_reach_noise_follows_the_documented_model():
    """Reference: the documented signal-dependent noise, amplitude A (1 + n Z1) and duration
    D exp(n Z2): over 2000 reaches the end-point mean is A and its SD n A (within sampling
    error: 4 SE for the mean, 10 % for the SD), log(duration / D) has mean 0 and SD n."""
    noise = 0.05
    participant = SyntheticParticipant(traits={**TRAITS, "motor_noise": noise}, biases={})
    rng = np.random.default_rng(21)
    t = np.array([0.0, 5.0])  # 5 s is past any reach: the second sample is the end point
    ends, durations = [], []
    for _ in range(2000):
        pos, _, duration = participant.reach(t, -0.05, 0.01, rng)
        ends.append(pos[1] + 0.05)
        durations.append(duration)
    ends, log_d = np.array(ends), np.log(np.array(durations) / TRAITS["movement_time"])
    amp, n = 0.06, len(ends)
    assert ends.mean() == pytest.approx(amp, abs=4 * noise * amp / math.sqrt(n))
    assert ends.std(ddof=1) == pytest.approx(noise * amp, rel=0.1)
    assert log_d.mean() == pytest.approx(0.0, abs=4 * noise / math.sqrt(n))
    assert log_d.std(ddof=1) == pytest.approx(noise, rel=0.1)


def test_unknown_feature_is_rejected():
    """Reference: the documented FEATURES list; any other feature is an error."""
    participant = SyntheticParticipant(traits=TRAITS, biases={"odd": 0.0})
    with pytest.raises(ValueError, match="unknown feature"):
        participant.rate(_features(), [Question("odd", (1, 5), "loudness")],
                         np.random.default_rng(0))
