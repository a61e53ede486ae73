"""``study logs fit``: a participant model fitted to logged people, and the population
their fits make (:mod:`study.participants.fitting`)."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from study.errors import ProtocolError, StudyError
from study.plugins import resolve

__all__ = ["FitResult", "fit_participants"]


@dataclass(frozen=True)
class FitResult:
    """The fits of every logged person and the population they make.

    Attributes
    ----------
    task, model : str
        The task and its participant model fitted.
    fits : list of PersonFit
        One per person, in the order logged.
    population : dict
        Trait -> ``{mean, sd, min, max, mean_se, n}`` (:func:`fitted_population`).
    source : str
        What was fitted (a run folder or logs).
    """

    task: str
    model: str
    fits: list
    population: dict
    source: str

    def yaml(self) -> str:
        """The population file's text."""
        from study.participants.fitting import population_yaml

        header = [f"Population of participant model {self.model} of task {self.task}, fitted "
                  f"by study logs fit", f"to {len(self.fits)} logged people "
                  f"({self.source}). 'population' is what a protocol's",
                  "participants.population takes (or participants.population_file names); "
                  "traits the logs", "cannot identify keep the model's defaults. The SD is "
                  "the between-person spread", "with the fits' own error taken out."]
        return population_yaml(self.population, self.fits, header)


def _protocol_of(source: Path, protocol_file: str | Path | None) -> Any:
    """The protocol spec the logs are fitted with (its questions, population with its
    population file, task and log format): ``protocol_file``, else a run folder's, else the
    first recording's attachment; None for CSV logs without one."""
    import json

    from study.people_logs.read import log_files
    from study.protocol.load import load_spec, population_with_file
    from study.recording.reader import read_attachment
    from study.run.folder import MANIFEST_FILE, PROTOCOL_FILE

    if protocol_file is not None:
        spec, source_map = load_spec(protocol_file)
        return population_with_file(spec, source_map, Path(protocol_file).parent)[0]
    if source.is_dir() and (source / MANIFEST_FILE).is_file():
        spec, source_map = load_spec(source / PROTOCOL_FILE)
        try:
            manifest = json.loads((source / MANIFEST_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            manifest = {}
        base = (manifest.get("inputs") or {}).get("base") or source
        return population_with_file(spec, source_map, Path(base))[0]
    recordings = [f for f in log_files(source) if f.suffix.lower() == ".mcap"]
    if not recordings:
        return None
    text = read_attachment(recordings[0], "protocol.yaml").decode("utf-8")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "protocol.yaml"
        path.write_text(text, encoding="utf-8")
        spec, _ = load_spec(path)
    if spec.participants.population_file is not None:  # the recording cannot say its content
        spec = spec.model_copy(update={"participants": spec.participants.model_copy(
            update={"population_file": None})})
    return spec


def _trial_params(source: Path, protocol_file: str | Path | None) -> Any:
    """The protocol's trial parameters before any factor level (None where the protocol cannot
    be loaded whole: a recording's protocol whose device model is not found here, say)."""
    import yaml

    from study.people_logs.read import log_files
    from study.protocol.load import load_protocol
    from study.recording.reader import read_attachment
    from study.run.folder import MANIFEST_FILE, load_run_protocol

    try:
        if protocol_file is not None:
            return load_protocol(protocol_file, read_logs=False).reference_params()
        if source.is_dir() and (source / MANIFEST_FILE).is_file():
            return load_run_protocol(source, read_logs=False).reference_params()
        recording = next(f for f in log_files(source) if f.suffix.lower() == ".mcap")
        data = yaml.safe_load(read_attachment(recording, "protocol.yaml").decode("utf-8"))
        data.get("participants", {}).pop("logged", None)  # the run's logs are not needed here
        data.get("participants", {}).pop("population_file", None)
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "protocol.yaml"
            path.write_text(yaml.safe_dump(data), encoding="utf-8")
            return load_protocol(path).reference_params()
    except (ProtocolError, StopIteration):  # a device model not found here, say
        return None


def fit_participants(source: str | Path, task: str, model: str = "synthetic", *,
                     protocol_file: str | Path | None = None, force_noise_n: float = 0.0,
                     seed: int = 0) -> FitResult:
    """Fit ``model`` of ``task`` to every person logged in ``source`` (a run folder, or logs:
    recordings or CSV files).

    The questionnaire, the population (traits the logs cannot identify are held at its
    means), the task's parameters and a CSV log's format come from ``protocol_file`` (its
    ``participants.logged.format`` and ``mapping``), else from the run folder's protocol or
    the first recording's.

    ``force_noise_n`` adds white noise of that SD (N) to every logged force sample before the
    fit, drawn from generators of ``seed``, one per person (a force sensor's noise on
    simulated recordings, which are exact).

    Raises
    ------
    StudyError
        An unknown task or model, a model without a fitter, logs of another task, or logs that
        cannot be read.
    """
    from study.participants.contract import Question
    from study.participants.fitting import FitContext, fitted_population
    from study.participants.registry import participant_spec
    from study.people_logs.read import read_logs
    from study.tasks.registry import task_spec

    source = Path(source)
    try:
        spec = task_spec(task)
        participant = participant_spec(model, spec.name)
    except KeyError as exc:
        raise StudyError(str(exc.args[0])) from None
    if participant.fit is None:
        raise StudyError(f"participant model {model} of task {task} has no fitter")
    fit = resolve(participant.fit)
    protocol = _protocol_of(source, protocol_file)
    logged = protocol.participants.logged if protocol is not None else None
    people = read_logs(source, logged.format if logged is not None else None)
    other = sorted({t.task for p in people for t in p.trials if t.task not in (None, task)})
    if other:
        raise StudyError(f"{source}: the logs are of task {other[0]}, not {task}")
    questions = ([Question(name, q.scale, q.feature) for name, q in protocol.trial.questions.items()]
                 if protocol is not None else [])
    population = {**participant.model.population,
                  **(protocol.participants.population if protocol is not None else {})}
    params = _trial_params(source, protocol_file) if protocol is not None else None
    if params is not None and params.task.type != task:
        params = None
    context = FitContext(questions, population, params,
                         logged.mapping if logged is not None else None)
    if force_noise_n > 0.0:
        people = [_with_force_noise(p, force_noise_n, seed, i) for i, p in enumerate(people)]
    fits = [fit(person, context) for person in people]
    population = fitted_population(fits, participant.model.population)
    if not population:
        notes = sorted({n for f in fits for n in f.notes})
        raise StudyError(f"{source}: nothing could be fitted"
                         + (f" ({notes[0]})" if notes else ""))
    return FitResult(task, model, fits, population, str(source))


def _with_force_noise(person: Any, sd: float, seed: int, index: int) -> Any:
    """``person`` with white noise of SD ``sd`` (N) on every logged force sample."""
    from dataclasses import replace

    import numpy as np

    from study.protocol.schedule import SENSOR_NOISE_STREAM, seed_sequence

    rng = np.random.default_rng(seed_sequence(seed, index, SENSOR_NOISE_STREAM))
    trials = tuple(t if t.force_n is None else
                   replace(t, force_n=t.force_n + sd * rng.standard_normal(t.force_n.shape))
                   for t in person.trials)
    return replace(person, trials=trials)


