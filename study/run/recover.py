"""``study logs recover``: parameter recovery. A protocol's synthetic population (known traits) is
simulated, the participant model is fitted back to the recordings and answers
(:func:`~study.run.fit.fit_participants`), and each trait's estimates are compared with the
truth: bias, RMS error and correlation (the check of a fitting procedure that cognitive
modelling asks for before fitted parameters are trusted: Wilson and Collins, eLife 8, 2019)."""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from study.errors import StudyError
from study.run.fit import fit_participants

__all__ = ["TraitRecovery", "Recovery", "recover"]


@dataclass(frozen=True)
class TraitRecovery:
    """How one trait was recovered.

    Attributes
    ----------
    trait : str
        The trait (``rating_bias[item]`` for a question's response bias).
    true, fitted : numpy.ndarray
        Per participant with an estimate.
    """

    trait: str
    true: np.ndarray
    fitted: np.ndarray

    @property
    def n(self) -> int:
        """Participants with an estimate."""
        return int(self.true.size)

    @property
    def bias(self) -> float:
        """Mean of fitted - true."""
        return float(np.mean(self.fitted - self.true)) if self.n else math.nan

    @property
    def rms_error(self) -> float:
        """Root mean square of fitted - true."""
        return float(np.sqrt(np.mean((self.fitted - self.true) ** 2))) if self.n else math.nan

    @property
    def true_sd(self) -> float:
        """SD of the true values over the participants (the scale of the error)."""
        return float(np.std(self.true, ddof=1)) if self.n > 1 else math.nan

    @property
    def correlation(self) -> float:
        """Pearson correlation of true and fitted values (NaN with fewer than 3 or no
        spread)."""
        if self.n < 3 or np.std(self.true) == 0 or np.std(self.fitted) == 0:
            return math.nan
        return float(np.corrcoef(self.true, self.fitted)[0, 1])

    def row(self) -> dict:
        """A plain record for tables and ``--json``."""
        def plain(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {"trait": self.trait, "n": self.n, "true_mean": plain(float(np.mean(self.true))),
                "true_sd": plain(self.true_sd), "bias": plain(self.bias),
                "rms_error": plain(self.rms_error), "correlation": plain(self.correlation)}


@dataclass(frozen=True)
class Recovery:
    """Every trait's recovery, and what was run."""

    protocol: str
    participants: int
    traits: list[TraitRecovery]
    notes: list[str]
    force_noise_n: float = 0.0


def recover(protocol_file: str | Path, participants: int = 20, *, out: str | Path | None = None,
            jobs: int = 1, model: str | None = None, force_noise_n: float = 0.0,
            progress: Callable[[int, int], None] | None = None) -> Recovery:
    """Simulate ``participants`` synthetic participants of the protocol and recover their
    traits.

    Parameters
    ----------
    protocol_file : str or pathlib.Path
        The protocol (its synthetic population is the truth).
    participants : int
        How many to simulate.
    out : str or pathlib.Path, optional
        Keep the simulated run there (default: a temporary folder, removed after).
    jobs : int
        Participants simulated in parallel.
    model : str, optional
        The participant model to fit (default: the protocol's).
    force_noise_n : float
        SD of a force sensor's white noise added to the recorded forces before the fit, N (the
        simulation's are exact).
    progress : callable, optional
        ``progress(done, total)`` as trials finish.

    Raises
    ------
    StudyError
        A protocol with logged participants (their traits are not known), or a model without a
        fitter.
    """
    from study.protocol import load_protocol
    from study.protocol.plan import make_plan
    from study.run.runner import run_study
    from study.run.session import draw_participant

    from study.participants.registry import participant_spec

    protocol = load_protocol(protocol_file, participants=participants)
    if protocol.logged is not None:
        raise StudyError(f"{protocol_file}: parameter recovery needs synthetic participants "
                         "only (their traits are the truth); remove participants.logged")
    name = model or protocol.spec.participants.model
    try:  # before anything is simulated
        fittable = participant_spec(name, protocol.task.name).fit is not None
    except KeyError as exc:
        raise StudyError(str(exc.args[0])) from None
    if not fittable:
        raise StudyError(f"participant model {name} of task {protocol.task.name} has no fitter")
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(out) if out is not None else Path(scratch) / "run"
        run_study(protocol, make_plan(protocol), folder, jobs=jobs, progress=progress)
        result = fit_participants(folder, protocol.task.name, name,
                                  force_noise_n=force_noise_n, seed=protocol.spec.seed)
    from study.protocol.schedule import participant_label

    truth = {participant_label(i, participants): draw_participant(protocol, i)
             for i in range(participants)}
    by_trait: dict[str, tuple[list[float], list[float]]] = {}
    for fit in result.fits:
        who = truth[fit.person]  # a recording names its participant by its label
        for trait, estimate in fit.traits.items():
            if trait in who.traits and math.isfinite(estimate.value):
                pair = by_trait.setdefault(trait, ([], []))
                pair[0].append(float(who.traits[trait]))
                pair[1].append(estimate.value)
        for item, estimate in fit.biases.items():
            if item in who.biases and math.isfinite(estimate.value):
                pair = by_trait.setdefault(f"rating_bias[{item}]", ([], []))
                pair[0].append(float(who.biases[item]))
                pair[1].append(estimate.value)
    traits = [TraitRecovery(trait, np.array(t), np.array(f)) for trait, (t, f) in by_trait.items()]
    notes = sorted({note for fit in result.fits for note in fit.notes})
    return Recovery(str(protocol_file), participants, traits, notes, force_noise_n)
