"""Helpers the tests import by name (pytest fixtures stay in the ``conftest.py`` files).

- the tiny wall-reach protocol of the end-to-end tests (:data:`TINY_PROTOCOL`);
- small, deterministic recording sessions (:class:`Sessions`); run as a script
  (``python -m tests.helpers crash FILE``, from the repository's root) it writes a session that
  ends two trials and then hangs half-way through the third, for the SIGKILL test to kill;
- the shipped 1-DOF device (:func:`one_dof_device_config`);
- the friction task: its questionnaire, the population-mean carrier, and trial parameters built
  from the shipped protocol ``protocols/friction_compensation.yaml``, where the study's defaults
  live (:func:`friction_params`, :func:`friction_chain`, :data:`PAPER_MU`);
- answering a simulated trial as a session does (:func:`rated`, :func:`simulate_rated`).
"""

from __future__ import annotations

import copy
import subprocess
import sys
import textwrap
import time
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from study.devices.models import shipped_models_dir
from study.devices.one_dof_config import OneDofDeviceConfig
from study.participants.carrier import DEFAULT_CARRIER_POPULATION, CarrierParticipant
from study.participants.contract import Question
from study.protocol import Protocol, load_protocol
from study.recording import SessionWriter
from study.tasks.pick_and_place.params import FrictionTrialParams
from study.tasks.result import TrialRecord, TrialResult, answer_trial

REPO = Path(__file__).resolve().parents[1]
"""The repository's root."""

def study_command(*args: Any, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """The ``study`` command with ``args`` run in this process (``study.cli.main``, its
    entry point), as a completed process: exit code, stdout and stderr. An uncaught exception
    propagates, so a test sees a traceback as a failure. For what only a fresh process shows
    (imports, the width of piped output, signals, installed plug-ins) run ``python -m
    study.cli`` instead."""
    import contextlib
    import io
    import os

    from study.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(list(map(str, args)), code, out.getvalue(),
                                       err.getvalue())


_FRESH_PROCESS = """
import contextlib, io, json, sys
import study.cli
physics = ("pinocchio", "numba", "pymunk")
steps = []
for step in json.loads(sys.argv[1]):
    out, err, code = io.StringIO(), io.StringIO(), 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        if isinstance(step, str):
            exec(step, {})
        else:
            code = study.cli.main(step)
    steps.append({"code": code, "stdout": out.getvalue(), "stderr": err.getvalue(),
                  "physics": sorted(m for m in physics if m in sys.modules)})
sys.__stdout__.write(json.dumps(steps))
"""


def in_fresh_process(*steps: Any, env: dict[str, str] | None = None,
                     cwd: Path = REPO) -> list[dict[str, Any]]:
    """Steps one after the other in one fresh Python process, for what only a fresh process
    shows (the modules a command imports, the width of piped output, installed plug-ins' entry
    points). A step is a command's arguments (run by ``study.cli.main``, imported first, while
    stdout is still the process's pipe) or Python code to run.

    Returns
    -------
    list of dict
        Per step: ``code`` (the command's exit code; 0 for code), ``stdout``, ``stderr`` and
        ``physics``, the physics modules (Pinocchio, numba, pymunk) loaded after it.
    """
    import json

    steps = [s if isinstance(s, str) else [str(a) for a in s] for s in steps]
    done = subprocess.run([sys.executable, "-c", _FRESH_PROCESS, json.dumps(steps)], env=env,
                          cwd=cwd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout)


def examples(full: int) -> int:
    """The number of Hypothesis examples of a test that asks for ``full`` under the loaded
    profile: ``full`` in the ``full`` profile (``make test``), scaled down with the profile's
    ``max_examples`` in the ``fast`` one (``make test-fast``), at least 1."""
    from hypothesis import settings

    return max(1, round(full * settings.default.max_examples / 100))


# -- the tiny protocol ---------------------------------------------------------------------------

TINY_PROTOCOL = textwrap.dedent("""\
    study: tiny-wall
    description: two stiffnesses x two couplings, three participants
    seed: 7
    participants:
      count: 3
    device:
      model: one_dof
    controller:
      rate_hz: 1000.0
    environment:
      type: virtual_wall
      stiffness: 1000.0
      damping: 1.0
      coupling: null
    task:
      type: wall_reach
      hold_s: 0.3
      time_limit_s: 2.0
    factors:
      wall:
        path: environment.stiffness
        levels: {soft: 500.0, hard: 2000.0}
      coupling:
        path: environment.coupling
        levels:
          direct: null
          coupled: {stiffness: 1500.0, damping: 5.0}
    conditions: full_factorial
    repetitions: 2
    order:
      within_participant: shuffle_within_repetition
    trial:
      questions:
        stiffness:
          text: How stiff did the wall feel?
          scale: [1, 7]
          feature: felt_stiffness
    analysis:
      dvs: [stiffness]
      within: [wall, coupling]
      aggregate: mean
    """)
"""A protocol that runs in a few seconds: two stiffnesses x two couplings, three participants."""

# -- recording sessions --------------------------------------------------------------------------

FIELDS = (("x_m", "Handle position, m"), ("v_m_s", "Handle velocity, m/s"),
          ("f_n", "Motor force, N"))
FORCE_FIELDS = (("fz_n", "Vertical force, N"),)
STATE = "/device/state"
FORCE = "/device/force"
PERIOD_NS = 1_000_000
SAMPLES = 300
METADATA = {"study": "tiny-wall", "participant": "sub-01", "session": "1"}
PROTOCOL = "study: tiny-wall\nseed: 7\n"


class Sessions:
    """Writes sessions of ``SAMPLES`` samples per trial at 1 kHz into a folder.

    Trial ``k`` starts at ``k * SAMPLES * PERIOD_NS``; its values come from a generator seeded
    with ``k``, so two sessions written with the same trials hold the same messages.
    """

    fields = FIELDS
    period_ns = PERIOD_NS
    samples = SAMPLES

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    @staticmethod
    def start_ns(trial: int) -> int:
        return trial * SAMPLES * PERIOD_NS

    @staticmethod
    def end_ns(trial: int) -> int:
        """Log time of the trial's last sample and of its ``trial_end`` event."""
        return Sessions.start_ns(trial) + (SAMPLES - 1) * PERIOD_NS

    @staticmethod
    def columns(trial: int) -> dict[str, np.ndarray]:
        rng = np.random.default_rng(trial)
        return {name: rng.normal(scale=10.0 ** k, size=SAMPLES)
                for k, (name, _) in enumerate(FIELDS)}

    @staticmethod
    def force_columns(trial: int) -> dict[str, np.ndarray]:
        return {"fz_n": np.linspace(0.0, 1.0 + trial, SAMPLES)}

    @staticmethod
    def event(kind: str, trial: int) -> dict[str, Any]:
        end = kind == "trial_end"
        return {
            "event": kind, "participant": "sub-01", "session": 1, "trial": trial,
            "condition": f"cond-{trial % 2}", "levels": {"wall": "hard", "coupling": "direct"},
            "status": "ok" if end else None,
            "ratings": {"stiffness": 5, "comfort": None} if end else {},
            "measures": {"movement_time_s": 0.25 * (trial + 1), "peak_force_n": float("nan")}
            if end else {},
            "seed": 1000 + trial,
        }

    def open(self, name: str, **kwargs: Any) -> SessionWriter:
        writer = SessionWriter(self.folder / name, metadata=METADATA, protocol_yaml=PROTOCOL,
                               **kwargs)
        writer.add_state_topic(STATE, FIELDS, title="study.DeviceState",
                               description="One controller sample")
        writer.add_state_topic(FORCE, FORCE_FIELDS)
        return writer

    @staticmethod
    def write_trial(writer: SessionWriter, trial: int, *, end: bool = True) -> None:
        start = Sessions.start_ns(trial)
        writer.write_event(start, Sessions.event("trial_start", trial))
        writer.write_samples(STATE, trial, start, PERIOD_NS, Sessions.columns(trial))
        writer.write_samples(FORCE, trial, start, PERIOD_NS, Sessions.force_columns(trial))
        if end:
            writer.write_event(Sessions.end_ns(trial), Sessions.event("trial_end", trial))
            writer.end_trial()

    def write(self, name: str, trials: range | list[int] = range(3), **kwargs: Any) -> Path:
        """A finished session holding ``trials``."""
        with self.open(name, **kwargs) as writer:
            for trial in trials:
                self.write_trial(writer, trial)
        return self.folder / name


def _crash(path: str) -> None:
    """Write two ended trials and half of a third to ``path``, then hang (to be killed)."""
    writer = Sessions(Path(path).parent).open(Path(path).name)
    for trial in range(2):
        Sessions.write_trial(writer, trial)
    Sessions.write_trial(writer, 2, end=False)
    print("ended 2, writing the third", flush=True)
    time.sleep(60)


# -- the 1-DOF device ----------------------------------------------------------------------------

IDEAL_ACTUATORS = {"command_delay_samples": 0, "amplifier_bandwidth_hz": None}
"""Arm-model overrides for ideal actuators: the tests of the integrator, the controllers and the
stages run on them (the actuators are tested in tests/devices/test_actuators.py)."""

ONE_DOF_FILE = shipped_models_dir() / "one_dof.yaml"
"""The shipped 1-DOF device model."""


def one_dof_device_config(**overrides: Any) -> OneDofDeviceConfig:
    """The device of ``device_models/one_dof.yaml``, with field overrides."""
    with ONE_DOF_FILE.open(encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    data["model"] = "one_dof"
    data.update(overrides)
    return OneDofDeviceConfig(**data)


# -- the friction task ---------------------------------------------------------------------------

FRICTION_PROTOCOL = REPO / "protocols" / "friction_compensation.yaml"
"""The shipped friction study (004): the one place its defaults live."""

QUESTIONS = [Question("realism", (1, 7), "realism"),
             Question("load", (1, 7), "perceived_load")]
"""The friction task's two items."""
MEAN_TRAITS = {name: d.mean for name, d in DEFAULT_CARRIER_POPULATION.items()
               if name != "rating_bias"}
"""The carrier population's mean traits."""
SHORT = {"movement_time_range_s": (0.8, 0.8), "hold_s": 0.2}
"""Task overrides for 1 s friction-task trials (the fast tests)."""

_COMPENSATION = "model_based_compensation"


def carrier(**traits: float) -> CarrierParticipant:
    """The population-mean carrier without motor noise (the planned path is then exact) and
    without response bias, with trait overrides."""
    return CarrierParticipant(traits={**MEAN_TRAITS, "motor_noise": 0.0, **traits},
                              biases={q.name: 0.0 for q in QUESTIONS})


@lru_cache(maxsize=1)
def friction_protocol() -> Protocol:
    """The shipped friction protocol, loaded once (treat it as read-only)."""
    return load_protocol(FRICTION_PROTOCOL)


def friction_chain() -> list[dict[str, Any]]:
    """The protocol's controller chain (defaults filled), a fresh list of dicts."""
    return copy.deepcopy(friction_protocol().parameters["controller"]["chain"])


def _compensation_stage(chain: list[dict[str, Any]]) -> dict[str, Any]:
    stages = [stage for stage in chain if stage["stage"] == _COMPENSATION]
    if len(stages) != 1:
        raise AssertionError(f"the protocol's chain has {len(stages)} {_COMPENSATION} stages")
    return stages[0]


def friction_params(mu: tuple[float, float, float] = (0.0, 0.0, 0.0),
                    **sections: dict[str, Any]) -> FrictionTrialParams:
    """Parameters of one trial of the shipped friction protocol, before any factor level.

    Parameters
    ----------
    mu : tuple of float
        Friction compensated per device axis, kg/s (the ``model_based_compensation`` stage's
        ``mu``; 004 Table 1: 0 or 3 each).
    **sections : dict
        Per section (``device``, ``controller``, ``environment``, ``task``), keys updating the
        protocol's: ``controller={"chain": [...]}`` replaces the whole chain (``mu`` is then the
        given chain's).
    """
    tree = copy.deepcopy(friction_protocol().parameters)
    _compensation_stage(tree["controller"]["chain"])["mu"] = [float(m) for m in mu]
    for name, overrides in sections.items():
        if name not in tree:
            raise TypeError(f"friction_params: no section {name!r} (sections: {', '.join(tree)})")
        tree[name].update(copy.deepcopy(overrides))
    return FrictionTrialParams.model_validate(tree)


def _paper_mu() -> tuple[tuple[float, float, float], ...]:
    protocol = friction_protocol()
    return tuple(
        tuple(float(m) for m in _compensation_stage(
            protocol.trial_params(condition).controller.model_dump()["chain"])["mu"])
        for condition in protocol.conditions)


def __getattr__(name: str) -> Any:
    # PAPER_MU is read from the protocol when first asked for, not when the helpers are imported
    if name == "PAPER_MU":
        value = _paper_mu()
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


PAPER_MU: tuple[tuple[float, float, float], ...]
"""``mu`` (kg/s) of the eight conditions of 004 Table 1 (C1..C8, mu_i 0 or 3 kg/s), in the
protocol's condition order, which is Table 1's (``tests/test_friction_study.py`` checks it)."""

# -- answers -------------------------------------------------------------------------------------


def rated(record: TrialRecord, participant: Any, questions: list[Question],
          rng: np.random.Generator, *, kind: str = "virtual") -> TrialResult:
    """``record`` answered as a session answers it (:func:`study.tasks.result.answer_trial`):
    the participant rates its measures with the trial's generator, after the physics; no
    answers for a real trial or an unstable one."""
    return answer_trial(participant, questions, kind, record, rng)


def simulate_rated(simulate: Callable[..., TrialRecord], params: Any, participant: Any,
                   questions: list[Question], rng: np.random.Generator,
                   **options: Any) -> TrialResult:
    """Simulate one trial with ``simulate(params, participant, rng, **options)`` and answer it
    with the same generator (:func:`rated`), as a session does: the same numbers as the
    session's row of that trial."""
    record = simulate(params, participant, rng, **options)
    return rated(record, participant, questions, rng, kind=options.get("kind", "virtual"))


if __name__ == "__main__":
    if sys.argv[1:2] == ["crash"]:
        _crash(sys.argv[2])


# -- a small optimal-posture protocol ---------------------------------------------------------


def small_optimal_posture_text(text: str) -> str:
    """The text of ``protocols/optimal_posture.yaml`` with two stiffness levels (200 and
    1600 N/m) instead of eight: 24 collisions."""
    grid = """    levels: {K0200: 200.0, K0400: 400.0, K0600: 600.0, K0800: 800.0, K1200: 1200.0,
             K1600: 1600.0, K2400: 2400.0, K3200: 3200.0}"""
    assert grid in text
    return text.replace(grid, "    levels: {K0200: 200.0, K1600: 1600.0}")


def small_optimal_posture(folder: Path) -> Path:
    """:func:`small_optimal_posture_text` written into ``folder``; its path."""
    path = Path(folder) / "optimal_posture.yaml"
    path.write_text(small_optimal_posture_text((REPO / "protocols" / "optimal_posture.yaml")
                                               .read_text()))
    return path


# -- the transparency study --------------------------------------------------------------------

TRANSPARENCY_PROTOCOL = REPO / "protocols" / "transparency.yaml"
"""001's chirp test on the PHANTOM model, with its three compensation conditions."""


def transparency_params(condition: str = "none", overrides: tuple[str, ...] = ()) -> Any:
    """Trial parameters of one condition of ``protocols/transparency.yaml`` (``--set``-style
    ``overrides`` applied first)."""
    protocol = load_protocol(TRANSPARENCY_PROTOCOL, overrides=overrides)
    chosen = next(c for c in protocol.conditions if c.name == condition)
    return protocol.trial_params(chosen)


def mean_grip() -> Any:
    """The passive grip of the population's mean (study.participants.passive_grip)."""
    from study.participants.passive_grip import DEFAULT_POPULATION, PassiveGrip

    return PassiveGrip(traits={k: d.mean for k, d in DEFAULT_POPULATION.items()}, biases={})


def environment_variable(name: str) -> str | None:
    """``os.environ.get(name)`` in whatever process runs it (for the tests of worker
    processes)."""
    import os

    return os.environ.get(name)
