"""Protocol validation: every kind of malformed protocol names its file, line and key."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from study.errors import ProtocolError
from study.protocol import load_protocol, make_plan
from tests.helpers import TINY_PROTOCOL


def _line_of(text: str, needle: str) -> int:
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    raise AssertionError(f"{needle!r} not in text")


def test_tiny_protocol_loads(tiny_protocol):
    p = load_protocol(tiny_protocol)
    assert p.factors == ("wall", "coupling")
    assert [c.name for c in p.conditions] == ["soft-direct", "soft-coupled", "hard-direct", "hard-coupled"]
    params = p.trial_params(p.conditions[1])
    assert params.environment.stiffness == 500.0
    assert params.environment.coupling.stiffness == 1500.0
    assert params.device.mass == 0.075  # from device_models/one_dof.yaml
    assert len(p.sha256) == 64


# (replace this, with this, key path expected, fragment of the message, line anchor)
CASES = [
    ("seed: 7", "seed: 7\ncolour: red", "colour", "unknown key (allowed: study, description, seed", "colour: red"),
    ("  within_participant: shuffle_within_repetition",
     "  within_participant: shuffle_within_repetition\n  speed: 2", "order.speed", "unknown key (allowed: within_participant, counterbalance, max_run)", "speed: 2"),
    ("seed: 7", "seed: seven", "seed", "valid integer", "seed: seven"),
    ("repetitions: 2", "repetitions: 0", "repetitions", "greater than or equal to 1", "repetitions: 0"),
    ("shuffle_within_repetition", "random", "order.within_participant",
     "'sequential', 'shuffle_within_repetition' or 'shuffle_all'", "within_participant"),
    ("  within_participant: shuffle_within_repetition",
     "  within_participant: sequential\n  counterbalance: balanced", "order.counterbalance",
     "'none', 'latin_square' or 'williams'", "counterbalance"),
    ("levels: {soft: 500.0, hard: 2000.0}", "levels: {soft: 500.0}", "factors.wall.levels",
     "at least 2 levels", "levels: {soft: 500.0}"),
    ("path: environment.stiffness", "path: environment.stifness", "factors.wall.path",
     "'stifness' does not exist (there: coupling, damping, position, stiffness, type)", "stifness"),
    ("path: environment.stiffness", "path: environment..stiffness", "factors.wall.path",
     "is not a dotted path", "environment..stiffness"),
    ("path: environment.stiffness", "path: participants.count", "factors.wall.path",
     "not a trial parameter", "participants.count"),
    ("levels: {soft: 500.0, hard: 2000.0}", "levels: {soft: -500.0, hard: 2000.0}",
     "factors.wall.levels.soft", "environment.stiffness: Input should be greater than or equal to 0", "soft: -500"),
    ("levels: {soft: 500.0, hard: 2000.0}", "levels: {soft: stiff, hard: 2000.0}",
     "factors.wall.levels.soft", "valid number", "soft: stiff"),
    ("    path: environment.coupling", "    path: environment.stiffness", "factors.coupling.path",
     "already set by factor 'wall'", "path: environment.stiffness\n    levels:\n      direct"),
    ("  count: 3", "  count: 0", "participants.count", "greater than or equal to 1", "count: 0"),
    ("  count: 3", "  count: 3\n  population:\n    hand_size: {mean: 1, sd: 0}",
     "participants.population.hand_size", "unknown trait (allowed: hand_mass", "hand_size"),
    ("  count: 3", "  count: 3\n  population:\n    hand_mass: {mean: 5, sd: 1, min: 1, max: 2}",
     "participants.population.hand_mass", "mean 5.0 must lie within", "hand_mass"),
    ("  model: one_dof", "  model: phantom_9000", "device.model", "no device model 'phantom_9000' (available: ", "phantom_9000"),
    ("  model: one_dof", "  model: one_dof\n  weight: 3", "device.weight", "unknown parameter of device model 'one_dof'", "weight: 3"),
    ("  model: one_dof", "  model: one_dof\n  mass: -1", "device.mass", "greater than 0", "mass: -1"),
    ("  rate_hz: 1000.0", "  rate_hz: fast", "controller.rate_hz", "valid number", "rate_hz: fast"),
    ("  type: virtual_wall", "  type: virtual_floor", "environment.type", "'virtual_wall'", "virtual_floor"),
    ("  type: wall_reach", "  type: juggling", "task.type", "'juggling' is not a task (tasks: wall_reach, pick_and_place, sphere_contact, transparency_chirp)", "juggling"),
    ("      feature: felt_stiffness", "      feature: loudness", "trial.questions.stiffness.feature",
     "'loudness' is not a feature of participant model synthetic of task wall_reach (features: felt_stiffness, smoothness)", "loudness"),
    ("      scale: [1, 7]", "      scale: [7, 1]", "trial.questions.stiffness.scale", "2 to 11 points", "scale: [7, 1]"),
    ("    stiffness:\n      text", "    trial:\n      text", "trial.questions.trial",
     "is a trials.csv column already", "    trial:\n"),
    ("  dvs: [stiffness]", "  dvs: [stiffnes]", "analysis.dvs[0]", "neither a question nor a measure", "stiffnes]"),
    ("  within: [wall, coupling]", "  within: [wall, couple]", "analysis.within[1]", "'couple' is not a factor", "couple]"),
    ("conditions: full_factorial", "conditions: all", "conditions", "'all' is not allowed", "conditions: all"),
    ("conditions: full_factorial", "conditions:\n  - {levels: {wall: soft, coupling: direct}}\n  - {levels: {wall: medium, coupling: direct}}",
     "conditions[1].levels.wall", "'medium' is not a level of wall (levels: soft, hard)", "wall: medium"),
    ("conditions: full_factorial", "conditions:\n  - {levels: {wall: soft}}",
     "conditions[0].levels", "no level given for factor 'coupling'", "wall: soft}"),
    ("conditions: full_factorial", "conditions:\n  - {levels: {wall: soft, coupling: direct, speed: x}}",
     "conditions[0].levels.speed", "not a factor", "speed: x"),
    ("conditions: full_factorial", "conditions:\n  - {levels: {wall: soft, coupling: direct}}\n  - {name: again, levels: {wall: soft, coupling: direct}}",
     "conditions[1]", "same levels as conditions[0]", "name: again"),
    ("conditions: full_factorial", "conditions:\n  - {levels: {wall: soft, coupling: direct}, colour: red}",
     "conditions[0].colour", "unknown key (allowed: name, levels)", "colour: red"),
    ("conditions: full_factorial", "conditions:\n  - {levels: {wall: soft, coupling: direct}}\n  - {levels: {wall: hard, coupling: direct}}",
     "analysis.within", "never run the cell wall=soft, coupling=coupled", "within: [wall, coupling]"),
    ("order:\n", "blocks: {by: posture}\norder:\n", "blocks.by", "neither 'repetition' nor a factor", "posture"),
    ("  within_participant: shuffle_within_repetition",
     "  within_participant: shuffle_within_repetition\n  max_run: {speed: 1}", "order.max_run.speed", "not a factor", "speed: 1"),
    ("  within_participant: shuffle_within_repetition",
     "  within_participant: shuffle_within_repetition\n  counterbalance: latin_square", "order.counterbalance",
     "conflicts with within_participant: shuffle_within_repetition", "latin_square"),
    ("study: tiny-wall", "study: Tiny Wall", "study", "should match pattern", "study: Tiny Wall"),
    ("  hold_s: 0.3", "  hold_s: 0.3\n  start: 0.5", "task", "start (0.5 m) must lie before the wall surface", "task:"),
    # physical ranges, each error located at the key it names (a KeyProblem of a model validator)
    ("  rate_hz: 1000.0", "  rate_hz: 0.001", "controller.velocity_filter_hz",
     "100.0 Hz is above half the controller rate (rate_hz 0.001 Hz: at most 0.0005 Hz)", "controller:"),
    ("  rate_hz: 1000.0", "  rate_hz: 10\n  velocity_filter_hz: 4", "controller.rate_hz",
     "10.0 Hz is below the task's lowest rate, 20.0 Hz", "rate_hz: 10"),
    ("  hold_s: 0.3", "  hold_s: 1e9", "task.hold_s", "less than or equal to 600", "hold_s: 1e9"),
    ("  hold_s: 0.3", "  hold_s: 0.3\n  start: -0.5", "task.start",
     "-0.5 m lies outside the device's travel (device.travel: |x| < 0.2 m)", "start: -0.5"),
    ("  stiffness: 1000.0", "  stiffness: true", "environment.stiffness", "valid number (found True)",
     "stiffness: true"),
    ("  damping: 1.0", '  damping: "1.0"', "environment.damping", "valid number (found '1.0')",
     'damping: "1.0"'),
    ("  count: 3", "  count: 3\n  population:\n    hand_mass: {mean: -1.0, sd: 0.1}",
     "participants.population.hand_mass", "mean -1.0 kg lies outside the trait's range [0.1, 10.0] kg",
     "hand_mass"),
    ("  count: 3", "  count: 3\n  population:\n    hand_mass: {mean: 1.0, sd: 0.5, min: -1}",
     "participants.population.hand_mass", "min -1.0 kg lies below the trait's range", "hand_mass"),
    ("levels: {soft: 500.0, hard: 2000.0}", 'levels: {"": 500.0, hard: 2000.0}', "factors.wall.levels",
     "level label '': a label is printable text", 'levels: {"": 500.0'),
    ("conditions: full_factorial", "conditions:\n  - {name: ' x', levels: {wall: soft, coupling: direct}}",
     "conditions[0].name", "condition name ' x'", "name: ' x'"),
]


@pytest.mark.parametrize("old,new,path,fragment,anchor", CASES, ids=[c[2] for c in CASES])
def test_malformed_protocol_is_located(write_protocol, old, new, path, fragment, anchor):
    assert old in TINY_PROTOCOL
    text = TINY_PROTOCOL.replace(old, new, 1)
    file = write_protocol(text)
    with pytest.raises(ProtocolError) as e:
        load_protocol(file)
    message = str(e.value)
    expected_line = text[: text.index(anchor)].count("\n") + 1 if "\n" in anchor else _line_of(text, anchor)
    assert message.startswith(f"{file}:{expected_line}: {path}: "), message
    assert fragment in message, message
    assert "\n" not in message


def test_unknown_key_inside_device_model_file(tmp_path, write_protocol):
    models = tmp_path / "device_models"
    models.mkdir()
    (models / "odd.yaml").write_text("type: impedance_1dof\nmass: 0.1\ndamping: 1\n"
                                     "encoder_resolution: 1e-5\nforce_limit: 5\ntravel: 0.2\ncolour: red\n")
    file = write_protocol(TINY_PROTOCOL.replace("  model: one_dof", "  model: odd"))
    with pytest.raises(ProtocolError, match=re.escape(f"{models / 'odd.yaml'}:7: colour: unknown device parameter")):
        load_protocol(file)


def test_arm_model_is_refused_by_the_wall_task(write_protocol):
    file = write_protocol(TINY_PROTOCOL.replace("  model: one_dof", "  model: phantom_premium"))
    with pytest.raises(ProtocolError, match="'phantom_premium' has device type 'arm'; the wall_reach task"):
        load_protocol(file)


def test_missing_file():
    with pytest.raises(ProtocolError, match="nope.yaml: cannot read the protocol"):
        load_protocol("nope.yaml")


def test_top_level_not_a_mapping(write_protocol):
    with pytest.raises(ProtocolError, match=r":1: a protocol is a mapping"):
        load_protocol(write_protocol("- a\n- b\n"))


def test_overrides_set_parameters(tiny_protocol):
    p = load_protocol(tiny_protocol, overrides=["environment.damping=2.5", "device.mass=0.2"])
    params = p.trial_params(p.conditions[0])
    assert params.environment.damping == 2.5 and params.device.mass == 0.2
    assert params.environment.stiffness == 500.0  # the factor still decides


@pytest.mark.parametrize("item,fragment", [
    ("environment.dampin=2", "--set environment.dampin=2: 'dampin' does not exist"),
    ("environment.damping", "expected path=value"),
    ("environment.stiffness=5", "is the factor 'wall'"),
    ("environment.damping=-1", "--set environment.damping: Input should be greater than or equal to 0"),
    ("seed=3", "not a trial parameter" if False else "'seed' does not exist"),
])
def test_bad_overrides(tiny_protocol, item, fragment):
    with pytest.raises(ProtocolError) as e:
        load_protocol(tiny_protocol, overrides=[item])
    assert fragment in str(e.value), str(e.value)


def test_cli_overrides_of_count_and_seed(tiny_protocol):
    p = load_protocol(tiny_protocol, participants=5, seed=99)
    assert p.spec.participants.count == 5 and p.spec.seed == 99
    with pytest.raises(ProtocolError, match="--participants"):
        load_protocol(tiny_protocol, participants=0)


def test_infeasible_run_length_fails_at_validation(write_protocol):
    text = TINY_PROTOCOL.replace(
        "  within_participant: shuffle_within_repetition",
        "  within_participant: shuffle_all\n  max_run: {wall: 1, coupling: 1}")
    file = write_protocol(text)
    protocol = load_protocol(file)
    with pytest.raises(ProtocolError) as e:
        make_plan(protocol)
    assert str(e.value).startswith(f"{file}:{_line_of(text, 'max_run')}: order.max_run: no order")


def test_sequential_order_breaking_max_run(write_protocol):
    text = TINY_PROTOCOL.replace(
        "  within_participant: shuffle_within_repetition",
        "  within_participant: sequential\n  max_run: {wall: 1}")
    with pytest.raises(ProtocolError, match="sequential order of trials breaks the run-length limit wall <= 1"):
        make_plan(load_protocol(write_protocol(text)))


def _own_arm_project(tmp_path, urdf_name="my_arm.urdf", copy_urdf=True):
    """A lab's project: protocols/study.yaml (the friction study on its own arm) and
    device_models/my_arm.{yaml,urdf} (copies of the shipped Virtuose model)."""
    from study.devices.models import shipped_models_dir

    models = tmp_path / "device_models"
    models.mkdir()
    sidecar = (shipped_models_dir() / "virtuose_6d_positioning.yaml").read_text()
    (models / "my_arm.yaml").write_text(
        sidecar.replace("urdf: virtuose_6d_positioning.urdf", f"urdf: {urdf_name}"))
    if copy_urdf:
        (models / urdf_name).write_text(
            (shipped_models_dir() / "virtuose_6d_positioning.urdf").read_text())
    protocols = tmp_path / "protocols"
    protocols.mkdir()
    text = (Path(__file__).resolve().parents[2] / "protocols" / "friction_compensation.yaml")
    file = protocols / "study.yaml"
    file.write_text(text.read_text().replace("model: virtuose_6d_positioning", "model: my_arm"))
    return file


def test_own_arm_model_resolves_its_urdf_beside_it(tmp_path):
    """Reference: the shipped model it copies: same parameters but the URDF path, which points
    into the lab's own device_models/, and a trial runs on it."""
    import numpy as np

    from study.run.session import draw_participant

    protocol = load_protocol(_own_arm_project(tmp_path))
    params = protocol.trial_params(protocol.conditions[0])
    assert Path(params.device.urdf) == tmp_path / "device_models" / "my_arm.urdf"
    shipped = load_protocol(Path(__file__).resolve().parents[2] / "protocols"
                            / "friction_compensation.yaml").trial_params(protocol.conditions[0])
    assert params.device.model_dump(exclude={"urdf", "model"}) == shipped.device.model_dump(
        exclude={"urdf", "model"})
    simulate = protocol.task.simulator()
    result = simulate(protocol.reference_params(), draw_participant(protocol, 0),
                      np.random.default_rng(0), kind="real")
    assert result.status == "ok"
    virtual = simulate(params, draw_participant(protocol, 0), np.random.default_rng(0),
                       reference=result.measures)
    assert virtual.status == "ok"


def test_missing_urdf_of_a_device_model(tmp_path):
    file = _own_arm_project(tmp_path, copy_urdf=False)
    sidecar = tmp_path / "device_models" / "my_arm.yaml"
    line = _line_of(sidecar.read_text(), "urdf: my_arm.urdf")
    with pytest.raises(ProtocolError, match=re.escape(f"{sidecar}:{line}: urdf: no file "
                                                      "'my_arm.urdf'")):
        load_protocol(file)


def test_numbers_must_be_finite_and_documents_shallow(write_protocol, tiny_protocol):
    text = tiny_protocol.read_text().replace("hold_s: 0.3", "hold_s: .inf")
    with pytest.raises(ProtocolError, match=r":\d+: task.hold_s: .inf is not a finite number"):
        load_protocol(write_protocol(text))
    with pytest.raises(ProtocolError, match=r"--set task.start=.nan: .nan is not a finite number"):
        load_protocol(tiny_protocol, overrides=["task.start=.nan"])
    with pytest.raises(ProtocolError, match=r":1: the document is nested too deeply"):
        load_protocol(write_protocol("a: " + "[" * 5000 + "]" * 5000 + "\n"))
    with pytest.raises(ProtocolError, match=r"--participants: Input should be less than or equal "
                                            r"to 10000 \(found 1000000000\)"):
        load_protocol(tiny_protocol, participants=1_000_000_000)


def test_sizes_are_bounded_and_condition_names_unique(write_protocol, tiny_protocol):
    base = tiny_protocol.read_text()
    paths = {"device.mass": (0.1, 0.2), "device.damping": (0.1, 0.2),
             "device.encoder_resolution": (1e-5, 2e-5), "device.force_limit": (5.0, 6.0),
             "device.travel": (1.0, 2.0), "environment.damping": (1.0, 2.0),
             "environment.position": (0.0, 0.001), "task.start": (-0.05, -0.04),
             "task.target": (0.01, 0.02), "task.hold_s": (0.1, 0.2),
             "controller.rate_hz": (1000.0, 2000.0), "controller.velocity_filter_hz": (50.0, 100.0)}
    many = "\n".join(f"  f{i}:\n    path: {path}\n    levels: {{a: {lo}, b: {hi}}}"
                     for i, (path, (lo, hi)) in enumerate(paths.items()))
    text = base.replace("factors:\n", "factors:\n" + many + "\n", 1)
    with pytest.raises(ProtocolError, match=r"factors: a full factorial of 16384 conditions is more "
                                            r"than 10000; list the conditions to run"):
        load_protocol(write_protocol(text))
    clash = base.replace("levels: {soft: 500.0, hard: 2000.0}",
                         'levels: {"a-direct": 500.0, a: 2000.0}').replace(
        "direct: null", "direct: null\n      direct-direct: null")
    with pytest.raises(ProtocolError, match=r"would both be named 'a-direct-direct'"):
        load_protocol(write_protocol(clash))
    with pytest.raises(ProtocolError, match=r"participants.count: 1200000 planned trials are more "
                                            r"than 1000000"):
        load_protocol(write_protocol(base.replace("count: 3", "count: 10000")
                                     .replace("repetitions: 2", "repetitions: 30")))


@pytest.mark.parametrize("key, text", [("participants.count", "count: true"),
                                       ("seed", "seed: true"),
                                       ("repetitions", "repetitions: true")])
def test_booleans_are_not_counts(write_protocol, tiny_protocol, key, text):
    base = tiny_protocol.read_text()
    line = {"participants.count": "count: 3", "seed": "seed: 7", "repetitions": "repetitions: 2"}
    with pytest.raises(ProtocolError, match=rf"{key}: "):
        load_protocol(write_protocol(base.replace(line[key], text)))


def test_checks_of_the_protocol_apply_to_the_command_line(tiny_protocol):
    """--set, --participants and --seed are checked as the keys they replace."""
    with pytest.raises(ProtocolError, match=r"^--set task.time_limit_s: 600.0 s at 10000.0 Hz is "
                                            r"6000000 controller ticks, more than 1000000"):
        load_protocol(tiny_protocol, overrides=["controller.rate_hz=10000",
                                                "task.time_limit_s=600"])
    with pytest.raises(ProtocolError, match=r"^--set device.mass: Input should be a valid number "
                                            r"\(found True\)"):
        load_protocol(tiny_protocol, overrides=["device.mass=true"])
    with pytest.raises(ProtocolError, match=r"^--participants: Input should be greater than or "
                                            r"equal to 1 \(found 0\)"):
        load_protocol(tiny_protocol, participants=0)
    with pytest.raises(ProtocolError, match=r"^--seed: Input should be less than or equal to "
                                            r"18446744073709551615"):
        load_protocol(tiny_protocol, seed=2**64)
    # an exponent without a dot is a number, in the file and in --set (YAML 1.1 reads a string)
    p = load_protocol(tiny_protocol, overrides=["device.mass=1e-1"])
    assert p.trial_params(p.conditions[0]).device.mass == 0.1


def test_exponent_numbers_in_a_protocol(write_protocol, tiny_protocol):
    text = tiny_protocol.read_text().replace("stiffness: 1000.0", "stiffness: 1e3")
    p = load_protocol(write_protocol(text.replace("damping: 1.0", 'damping: 2E0')))
    assert p.parameters["environment"]["damping"] == 2.0
