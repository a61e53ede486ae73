"""Fitting a participant model to logged people, and the population the fits make.

A participant model that can be fitted names its fitter in its registry record
(:attr:`~study.participants.contract.ParticipantSpec.fit`): ``fit(person, context) ->
PersonFit``, the model's traits estimated from one logged person's trials (motion, force,
measures and answers), each with its standard error. :func:`fitted_population` turns the fits
of many people into the population a protocol samples from: per trait the mean of the
estimates, and the between-person SD with the estimates' own noise taken out (the SD of the
estimates overstates the population's by the fit's error: ``sd^2 = var(estimates) -
mean(se^2)``, at least 0), bounded as the model's default population is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Estimate", "PersonFit", "FitContext", "fitted_population", "geometric_mean",
           "population_yaml"]


@dataclass(frozen=True)
class Estimate:
    """One estimated trait: value and standard error (NaN when the fit gives none)."""

    value: float
    se: float = math.nan


@dataclass(frozen=True)
class FitContext:
    """What a fitter knows beyond the log.

    Attributes
    ----------
    questions : sequence of Question
        The questionnaire the answers belong to (name, scale, feature).
    population : mapping
        The model's population as the study states it (trait -> TraitDistribution): traits
        the data cannot identify are held at its means.
    params : object or None
        The trial parameters of the logged trials, where known (the protocol's, before any
        factor level: device, controller, environment, task).
    mapping : LogMapping or None
        How the logs are cleaned.
    """

    questions: Sequence[Any]
    population: Mapping[str, Any]
    params: Any = None
    mapping: Any = None
    """How the logs are cleaned (:class:`~study.people_logs.config.LogMapping`; default its
    defaults)."""


@dataclass(frozen=True)
class PersonFit:
    """The traits of one logged person, as a fitter estimated them.

    Attributes
    ----------
    person : str
        The person's identifier in the log.
    traits : dict of str to Estimate
        Trait -> estimate (only the traits the data identify).
    biases : dict of str to Estimate
        Question -> response bias estimate.
    trials : int
        Trials the fit used.
    notes : tuple of str
        What the fit could not do, and why.
    held : dict of str to float
        Traits the fit held at a value (not identified by the data; their spread went into
        other estimates, such as a bias).
    """

    person: str
    traits: Mapping[str, Estimate]
    biases: Mapping[str, Estimate] = field(default_factory=dict)
    trials: int = 0
    notes: tuple[str, ...] = ()
    held: Mapping[str, float] = field(default_factory=dict)


def geometric_mean(values: Sequence[float]) -> Estimate:
    """The geometric mean of positive values (a movement time's, whose spread is
    multiplicative) with its standard error, ``mean * SD(log v) / sqrt(n)`` (NaN for one value).
    """
    logs = np.log(np.asarray(values, dtype=float))
    mean = float(np.exp(logs.mean()))
    n = logs.size
    return Estimate(mean, mean * float(logs.std(ddof=1)) / math.sqrt(n) if n > 1 else math.nan)


def fitted_population(fits: Sequence[PersonFit], defaults: Mapping[str, Any],
                      bias_trait: str = "rating_bias") -> dict[str, dict[str, float]]:
    """The population of the fitted people (see the module docstring).

    Parameters
    ----------
    fits : sequence of PersonFit
        One per person.
    defaults : mapping
        The model's default population (trait -> TraitDistribution): its bounds bound the
        fitted one.
    bias_trait : str
        The trait whose distribution the per-question biases estimate.

    Returns
    -------
    dict
        Trait -> ``{mean, sd, min, max, mean_se, n}``: ``mean_se`` the standard error of the
        mean over the estimates, ``n`` the people they come from. The per-question biases pool
        into ``bias_trait`` (the population draws one per question); a trait the fits held
        still gets its held value with SD 0. A trait whose estimates spread no more than their
        own standard errors (more than two people) is left out: the logs do not identify it,
        and the model's default population keeps it.
    """
    values: dict[str, list[Estimate]] = {}
    people: dict[str, int] = {}
    held: dict[str, list[float]] = {}
    for fit in fits:
        for name, estimate in fit.traits.items():
            values.setdefault(name, []).append(estimate)
        for estimate in fit.biases.values():
            values.setdefault(bias_trait, []).append(estimate)
        if fit.biases:
            people[bias_trait] = people.get(bias_trait, 0) + 1
        for name, value in fit.held.items():
            held.setdefault(name, []).append(value)
    out: dict[str, dict[str, float]] = {}
    for name in [*defaults, *(n for n in values if n not in defaults)]:
        estimates = [e for e in values.get(name, []) if math.isfinite(e.value)]
        if not estimates:
            if name in held:  # held still by the fits: its spread is in other traits already
                bound = defaults.get(name)
                value = float(np.mean(held[name]))
                out[name] = {"mean": value, "sd": 0.0,
                             "min": float(bound.min) if bound is not None else -math.inf,
                             "max": float(bound.max) if bound is not None else math.inf,
                             "mean_se": 0.0, "n": len(held[name])}
            continue
        v = np.array([e.value for e in estimates])
        se = np.array([e.se for e in estimates])
        noise = float(np.nanmean(se ** 2)) if np.isfinite(se).any() else 0.0
        spread = float(np.var(v, ddof=1)) if v.size > 1 else 0.0
        if v.size > 2 and noise > 0.0 and spread <= noise:
            # the people differ by no more than the fits' own error: the logs do not tell
            # this trait; the model's default stays (it is left out of the population)
            continue
        sd = math.sqrt(max(spread - noise, 0.0))
        bound = defaults.get(name)
        low = float(bound.min) if bound is not None else -math.inf
        high = float(bound.max) if bound is not None else math.inf
        mean = float(np.mean(v))
        mean = min(max(mean, low), high)
        out[name] = {"mean": mean, "sd": sd, "min": low, "max": high,
                     "mean_se": float(np.std(v, ddof=1) / math.sqrt(v.size)) if v.size > 1
                     else float(se[0]), "n": people.get(name, int(v.size))}
    return out


def population_yaml(population: Mapping[str, Mapping[str, float]], fits: Sequence[PersonFit],
                    header: Sequence[str]) -> str:
    """The text of a fitted population file: ``population`` (the part a protocol's
    ``participants.population`` takes), then each person's estimates with standard errors."""
    import yaml

    def number(x: float) -> float | str:
        return float(f"{x:.6g}") if math.isfinite(x) else (".inf" if x > 0 else "-.inf")

    body = {"population": {name: {k: number(d[k]) for k in ("mean", "sd", "min", "max")
                                  if math.isfinite(d[k])}
                           for name, d in population.items()},
            "standard_errors": {name: {"mean": number(d["mean_se"]), "people": d["n"]}
                                for name, d in population.items()},
            "people": {fit.person: {"trials": fit.trials,
                                    "traits": {n: {"value": number(e.value), "se": number(e.se)}
                                               for n, e in fit.traits.items()},
                                    "biases": {n: {"value": number(e.value), "se": number(e.se)}
                                               for n, e in fit.biases.items()},
                                    **({"notes": list(fit.notes)} if fit.notes else {})}
                       for fit in fits}}
    text = yaml.safe_dump(body, sort_keys=False, width=100)
    return "".join(f"# {line}\n" for line in header) + text
