"""Tests of the pick-and-place scene (study.environments.pick_place).

References: Newton's second law under constant gravity and its semi-implicit Euler recursion,
static equilibrium on a rigid table (normal force m g), Coulomb friction (no sliding below
mu m g, sliding at (F - mu m g) / m above it), rigid non-penetration, the momentum balance of the
object (the impulses of all forces equal its change of momentum), the right-hand rule for the
plane, and repeatability of a deterministic program.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from study.participants.minimum_jerk import minimum_jerk
from study.environments.pick_place import PHASES, SAMPLE_FIELDS, PickPlaceScene
from study.environments.pick_place_config import (
    PLANE_NORMAL,
    SCENE_X_AXIS,
    SCENE_Y_AXIS,
    PickPlaceConfig,
    scene_to_world,
    world_to_scene,
)

DT = 1e-3
FIELD = {name: i for i, (name, _) in enumerate(SAMPLE_FIELDS)}
X, Y, VX, VY = FIELD["x_m"], FIELD["y_m"], FIELD["vx_m_s"], FIELD["vy_m_s"]
TFX, TFY = FIELD["table_force_x_n"], FIELD["table_force_y_n"]
CFX, CFY = FIELD["cylinder_force_x_n"], FIELD["cylinder_force_y_n"]

KP, KD = 400.0, 28.0  # virtual coupling gains normalised by the object's mass, 1/s^2 and 1/s


def _config(**overrides) -> PickPlaceConfig:
    return PickPlaceConfig(type="pick_and_place", **overrides)


def _run(scene: PickPlaceScene, force, steps: int) -> np.ndarray:
    """Samples of ``steps`` ticks with a constant coupling force."""
    return np.array([scene.step(force, DT).copy() for _ in range(steps)])


def _settle(scene: PickPlaceScene, steps: int = 200) -> np.ndarray:
    return _run(scene, (0.0, 0.0), steps)[-1]


def _handle_path(cfg: PickPlaceConfig) -> tuple[np.ndarray, np.ndarray]:
    """Handle targets (position, velocity per tick, scene x and y) of a transfer that first bumps
    into the cylinder at table level, backs off, lifts over it and sets the object down on the
    end target: minimum-jerk segments between waypoints."""
    rest = cfg.rest_height
    face = cfg.cylinder_position - 0.5 * (cfg.cylinder_diameter + cfg.object_width)
    clear = cfg.cylinder_top + 0.5 * cfg.object_height + 0.03 + cfg.gravity / KP  # 3 cm over it
    waypoints = [((cfg.start, rest), 0.0),
                 ((face + 0.045, rest), 0.5),  # target inside the cylinder: the object is blocked
                 ((face + 0.045, rest), 0.3),
                 ((face - 0.03, clear), 0.5),
                 ((cfg.end, clear), 0.8),
                 ((cfg.end, rest), 0.5),
                 ((cfg.end, rest), 0.7)]
    pos, vel = [], []
    for (p0, _), (p1, duration) in itertools.pairwise(waypoints):
        t = np.arange(round(duration / DT)) * DT
        seg = [minimum_jerk(t, a, b, duration) for a, b in zip(p0, p1, strict=True)]
        pos.append(np.column_stack([seg[0][0], seg[1][0]]))
        vel.append(np.column_stack([seg[0][1], seg[1][1]]))
    return np.vstack(pos), np.vstack(vel)


def _carry(scene: PickPlaceScene) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Drive the object through a mass-normalised PD virtual coupling (004, Fig. 3: gravity acts
    outside the coupling) along :func:`_handle_path`. Returns the samples, the coupling forces
    applied and the task phase after each tick."""
    cfg = scene.config
    target, target_v = _handle_path(cfg)
    m = cfg.object_mass
    samples, forces, phases = [], [], []
    s = scene.sample
    for (hx, hy), (hvx, hvy) in zip(target.tolist(), target_v.tolist(), strict=True):
        f = (m * (KP * (hx - s[X]) + KD * (hvx - s[VX])),
             m * (KP * (hy - s[Y]) + KD * (hvy - s[VY])))
        s = scene.step(f, DT)
        samples.append(s.copy())
        forces.append(f)
        phases.append(scene.task_state().phase)
    return np.array(samples), np.array(forces), phases


@pytest.mark.parametrize("substeps", [1, 4])
def test_free_fall_is_semi_implicit_euler_of_constant_gravity(substeps):
    """Reference: Newton's law under constant gravity, y = y0 - g t^2 / 2, integrated by
    Chipmunk's step of length h (y += v h with the velocity of the previous step, then
    v += -g h): the recursion replayed here in floating point, and its closed form after k steps,
    v = -g h k, y = y0 - g h^2 k (k - 1) / 2, exactly g t h / 2 above the continuous fall."""
    cfg = _config(substeps=substeps)
    scene = PickPlaceScene(cfg)
    scene.reset(lift=0.25)
    y0, g, h = scene.sample[Y], cfg.gravity, DT / substeps
    samples = _run(scene, (0.0, 0.0), 200)  # falls 0.196 m: no contact
    y, v, replay = y0, 0.0, []
    for _ in range(200):
        for _ in range(substeps):
            y = y + v * h
            v = v + -g * h
        replay.append((y, v))
    np.testing.assert_array_equal(samples[:, [Y, VY]], replay)
    k = np.arange(1, 201) * substeps
    t = k * h
    np.testing.assert_allclose(samples[:, Y], y0 - g * h * h * k * (k - 1) / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(samples[:, VY], -g * h * k, rtol=0, atol=1e-12)
    np.testing.assert_allclose(samples[:, Y] - (y0 - g * t**2 / 2), g * t * h / 2, atol=1e-12)
    assert not samples[:, TFX:].any()
    assert np.all(samples[:, X] == cfg.start)


@pytest.mark.parametrize("rotates", [False, True])
@pytest.mark.parametrize("substeps", [1, 4])
def test_resting_object_is_held_by_its_weight_without_sinking(rotates, substeps):
    """Reference: static equilibrium of a body on a rigid table, N = m g with no tangential
    force, and a rigid table top that the object does not enter (beyond the solver's allowed
    overlap, collision_slop)."""
    cfg = _config(object_rotates=rotates, substeps=substeps)
    scene = PickPlaceScene(cfg)
    s = _settle(scene, 500)
    weight = cfg.object_mass * cfg.gravity
    assert s[TFY] == pytest.approx(weight, rel=1e-2)
    assert abs(s[TFX]) < 1e-9 * weight
    assert not s[CFX:].any()
    assert 0.0 <= cfg.rest_height - s[Y] <= cfg.collision_slop
    assert abs(s[VX]) < 1e-12 and abs(s[VY]) < 1e-9


@pytest.mark.parametrize("slop", [1e-4, 0.1])
def test_collision_slop_bounds_the_sink_after_a_slam(slop):
    """Reference: a rigid table top that the object does not enter. The object is slammed onto
    the table (3 cm drop pushed down by 20 N, about 1.8 m/s at impact); Chipmunk pushes only the
    overlap beyond collision_slop back out. With the SI slop the object ends within the slop of
    the table top; with pymunk's pixel-scale default 0.1 (10 cm) the impact overlap stays for
    good, ten times as deep."""
    cfg = _config(collision_slop=slop)
    scene = PickPlaceScene(cfg)
    scene.reset(lift=0.03)
    _run(scene, (0.0, -20.0), 60)
    s = _settle(scene, 1000)
    sink = cfg.rest_height - s[Y]
    assert s[TFY] == pytest.approx(cfg.object_mass * cfg.gravity, rel=1e-2)
    if slop < 1e-3:
        assert sink <= 1.1 * slop
    else:
        assert sink > 1e-3  # > 10 x the SI slop: the default would leave the object inside


@pytest.mark.parametrize("slop,max_sink", [(1e-4, 2e-4), (0.1, None)])
def test_collision_slop_bounds_a_deep_overlap(slop, max_sink):
    """Reference: as above, for an object driven 2 cm into the table (placed there): the SI slop
    recovers it to within twice the slop in 1.5 s; the default slop leaves it 2 cm deep, a
    quarter of its height, while reporting the full weight as the table's force."""
    cfg = _config(collision_slop=slop)
    scene = PickPlaceScene(cfg)
    scene.body.position = (cfg.start, cfg.rest_height - 0.02)
    scene.space.reindex_shapes_for_body(scene.body)
    s = _settle(scene, 1500)
    sink = cfg.rest_height - s[Y]
    assert s[TFY] == pytest.approx(cfg.object_mass * cfg.gravity, rel=1e-2)
    if max_sink is not None:
        assert sink <= max_sink
    else:
        assert sink == pytest.approx(0.02, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(mu=st.floats(0.1, 1.0), direction=st.sampled_from([-1.0, 1.0]))
def test_coulomb_static_friction_threshold(mu, direction):
    """Reference: Coulomb friction with a static coefficient mu: a horizontal push below
    mu m g leaves the resting object in place, one above it makes it slide (pymunk: static and
    kinetic coefficients equal). Threshold verified within 1 %."""
    cfg = _config(friction_table=mu)
    limit = mu * cfg.object_mass * cfg.gravity
    for ratio, slides in ((0.99, False), (1.01, True)):
        scene = PickPlaceScene(cfg)
        x0 = _settle(scene)[X]
        s = _run(scene, (direction * ratio * limit, 0.0), 100)[-1]
        if slides:
            assert direction * (s[X] - x0) > 1e-6
        else:
            assert abs(s[X] - x0) < 1e-9 and abs(s[VX]) < 1e-9


@settings(max_examples=25, deadline=None)
@given(mu=st.floats(0.1, 1.0), ratio=st.floats(1.05, 3.0), direction=st.sampled_from([-1.0, 1.0]))
def test_sliding_acceleration_is_push_minus_kinetic_friction(mu, ratio, direction):
    """Reference: Newton's second law with Coulomb kinetic friction mu N opposing the sliding,
    N = m g: a = (F - mu m g) / m, and the table's tangential force is -mu m g."""
    cfg = _config(friction_table=mu)
    scene = PickPlaceScene(cfg)
    _settle(scene)
    m, g = cfg.object_mass, cfg.gravity
    push = ratio * mu * m * g
    samples = _run(scene, (direction * push, 0.0), 50)  # < 2.5 cm: clear of the cylinder
    expected_a = (push - mu * m * g) / m
    a = direction * samples[-1, VX] / (50 * DT)
    assert a == pytest.approx(expected_a, rel=1e-2)
    assert direction * samples[-1, TFX] == pytest.approx(-mu * m * g, rel=1e-2)
    assert samples[-1, TFY] == pytest.approx(m * g, rel=1e-2)


@pytest.mark.parametrize("factor", [1.2, 2.0, 4.0])
def test_lifting_force_above_weight_accelerates_at_net_force_over_mass(factor):
    """Reference: Newton's second law for the lifted object, a = (F - m g) / m; the table only
    pushes, so it lets go at once (no force after the first tick)."""
    cfg = _config()
    scene = PickPlaceScene(cfg)
    _settle(scene)
    m, g = cfg.object_mass, cfg.gravity
    lift = factor * m * g
    samples = _run(scene, (0.0, lift), 100)
    expected_a = (lift - m * g) / m
    np.testing.assert_allclose(samples[:, VY], expected_a * DT * np.arange(1, 101), rtol=1e-9)
    assert not samples[1:, TFX:].any()
    state = scene.task_state()
    assert state.picked_up and state.phase == "lifted"


def test_cylinder_stops_a_push_at_table_level():
    """Reference: rigid non-penetration of the cylinder, with discrete contact detection (the
    object moves v h before a contact is found, so it enters at most max |v| h + slop at the
    impact, then is pushed back to within the slop), and the statics of the blocked object: the
    contact forces balance the push, f_cylinder_x + f_table_x = -F, f_table_y = m g."""
    cfg = _config()
    scene = PickPlaceScene(cfg)
    _settle(scene)
    push = 3.0  # N, above mu m g = 1.84 N
    samples = _run(scene, (push, 0.0), 1000)
    s = samples[-1]
    face = cfg.cylinder_position - 0.5 * (cfg.cylinder_diameter + cfg.object_width)
    impact_bound = np.abs(samples[:, VX]).max() * DT + cfg.collision_slop
    assert samples[:, X].max() - face <= impact_bound
    assert s[X] == pytest.approx(face, abs=2 * cfg.collision_slop)
    assert abs(s[VX]) < 1e-9
    assert s[CFX] < -0.5
    assert s[CFX] + s[TFX] == pytest.approx(-push, rel=1e-6)
    assert s[TFY] + s[CFY] == pytest.approx(cfg.object_mass * cfg.gravity, rel=1e-6)
    state = scene.task_state()
    assert state.cylinder_touched and state.phase == "start" and not state.picked_up


def test_transfer_bumps_the_cylinder_then_passes_over_it_and_is_placed():
    """Reference: rigid non-penetration (the object pushed at table level into the cylinder is
    held at its face however far the handle goes) and the task's definition (004, Sect. 3.2):
    lift from the start target, pass above the cylinder, set down on the end target; the task
    phases come in that order."""
    cfg = _config()
    scene = PickPlaceScene(cfg)
    samples, _, phases = _carry(scene)
    face = cfg.cylinder_position - 0.5 * (cfg.cylinder_diameter + cfg.object_width)
    blocked = slice(400, 800)  # handle target 4.5 cm inside the cylinder
    impact_bound = np.abs(samples[:400, VX]).max() * DT + cfg.collision_slop
    assert samples[blocked, X].max() - face <= impact_bound
    assert samples[700:800, X].max() - face <= 2 * cfg.collision_slop
    assert samples[blocked, CFX].max() < -1.0
    distinct = [p for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]]
    assert distinct == list(PHASES)
    final = scene.task_state()
    assert final.placed and final.passed_cylinder and final.cylinder_touched
    assert abs(samples[-1, X] - cfg.end) <= cfg.target_tolerance
    assert samples[-1, TFY] == pytest.approx(cfg.object_mass * cfg.gravity, rel=1e-2)


@pytest.mark.parametrize("rotates", [False, True])
def test_contact_forces_close_the_momentum_balance(rotates):
    """Reference: the momentum balance of the object, m (v_N - v_0) = sum over ticks of
    (F_coupling + F_table + F_cylinder - m g y) dt, through the impacts with the cylinder and the
    table: the reported contact forces are the impulses the solver applied, per tick."""
    cfg = _config(object_rotates=rotates, substeps=2)
    scene = PickPlaceScene(cfg)
    v0 = scene.sample[[VX, VY]].copy()
    samples, forces, _ = _carry(scene)
    m = cfg.object_mass
    total = forces + samples[:, [TFX, TFY]] + samples[:, [CFX, CFY]]
    total[:, 1] -= m * cfg.gravity
    impulse = total.sum(axis=0) * DT
    peak = np.abs(samples[:, [TFX, TFY, CFX, CFY]]).max()
    np.testing.assert_allclose(impulse, m * (samples[-1, [VX, VY]] - v0), rtol=0,
                               atol=1e-9 * peak * len(samples) * DT)
    # and tick by tick
    dv = np.diff(np.vstack([v0, samples[:, [VX, VY]]]), axis=0)
    np.testing.assert_allclose(total * DT, m * dv, rtol=0, atol=1e-12 * max(peak, 1.0))


@pytest.mark.parametrize("rotates", [False, True])
def test_same_inputs_give_the_same_trajectory_bit_for_bit(rotates):
    """Reference: a deterministic program: two fresh scenes, and a scene reset after a run,
    driven by the same coupling law and handle path give identical samples (bitwise)."""
    cfg = _config(object_rotates=rotates)
    first = PickPlaceScene(cfg)
    a, fa, _ = _carry(first)
    b, fb, _ = _carry(PickPlaceScene(cfg))
    first.reset()
    c, fc, _ = _carry(first)
    assert a.tobytes() == b.tobytes() == c.tobytes()
    assert fa.tobytes() == fb.tobytes() == fc.tobytes()


def test_forces_of_the_last_step_are_views_of_the_sample():
    """Reference: the documented interface: step returns the one sample array, updated in
    place, and table_force / cylinder_force are read-only views of its force entries."""
    cfg = _config()
    scene = PickPlaceScene(cfg)
    out = scene.step((0.0, 0.0), DT)
    assert out is scene.sample
    out = scene.step((0.0, 0.0), DT)
    assert out is scene.sample
    assert np.shares_memory(scene.table_force, scene.sample)
    np.testing.assert_array_equal(scene.table_force, scene.sample[[TFX, TFY]])
    np.testing.assert_array_equal(scene.cylinder_force, scene.sample[[CFX, CFY]])
    with pytest.raises(ValueError):
        scene.table_force[0] = 1.0
    state = scene.object_state()
    assert state.position == (scene.sample[X], scene.sample[Y])
    assert all(type(v) is float for v in (*state.position, *state.velocity, state.angle))


def test_plane_axes_are_right_handed_and_mapping_round_trips():
    """Reference: the right-hand rule (scene x cross scene y is the plane normal, so scene angles
    turn about it) and orthogonal projection onto the plane."""
    np.testing.assert_array_equal(np.cross(SCENE_X_AXIS, SCENE_Y_AXIS), PLANE_NORMAL)
    world = np.array([0.3, -0.12, -0.36])
    xy = world_to_scene(world)
    assert xy == (world[1], world[2])
    np.testing.assert_allclose(scene_to_world(xy, normal=world @ PLANE_NORMAL), world)
    np.testing.assert_allclose(scene_to_world((1.0, 0.0)), SCENE_X_AXIS)


def test_config_rejects_impossible_tasks():
    """Reference: the task's geometry: both targets clear of the cylinder, on the table, on
    opposite sides; the config is frozen and refuses unknown fields."""
    with pytest.raises(ValidationError, match="overlaps the cylinder"):
        _config(start=-0.05)
    with pytest.raises(ValidationError, match="same side"):
        _config(start=0.3, end=0.15)
    with pytest.raises(ValidationError, match="off the table"):
        _config(end=0.99)
    with pytest.raises(ValidationError):
        _config(object_colour="red")
    with pytest.raises(ValidationError):
        PickPlaceConfig()
    cfg = _config()
    with pytest.raises(ValidationError):
        cfg.object_mass = 1.0
    scene = PickPlaceScene(cfg)
    with pytest.raises(ValueError, match="overlaps the cylinder"):
        scene.reset(start=cfg.cylinder_position)
    scene.reset(start=cfg.cylinder_position, lift=cfg.cylinder_height)  # on top of it
    with pytest.raises(ValueError, match="dt"):
        scene.step((0.0, 0.0), 0.0)


# -- a batch of objects in one space ---------------------------------------------------------

_BATCH_TICKS = 3300  # the length of _handle_path


def _batch_references(cfg: PickPlaceConfig) -> tuple[np.ndarray, np.ndarray, list, list]:
    """Three single scenes, each its own object in its own space, and their force histories:
    trial 0 carried by the mass-normalised coupling along :func:`_handle_path` (as
    :func:`_carry`: it bumps the cylinder, lifts over it, sets down on the end target), trial 1
    pushed to and fro along the table (3 N, above the friction limit, at 1 Hz: it slides into
    the cylinder's face, stops and turns), trial 2 left resting. Returns the forces (ticks x 3 x
    2), the samples (ticks x 3 x fields), and per tick the task states and object states of the
    three."""
    target, target_v = _handle_path(cfg)
    assert len(target) == _BATCH_TICKS
    m = cfg.object_mass
    t = np.arange(_BATCH_TICKS) * DT
    forces = np.zeros((_BATCH_TICKS, 3, 2))
    forces[:, 1, 0] = 3.0 * np.sin(2 * math.pi * t)
    scenes = [PickPlaceScene(cfg) for _ in range(3)]
    samples, tasks, states = [], [], []
    for k in range(_BATCH_TICKS):
        s = scenes[0].sample
        forces[k, 0] = (m * (KP * (target[k, 0] - s[X]) + KD * (target_v[k, 0] - s[VX])),
                        m * (KP * (target[k, 1] - s[Y]) + KD * (target_v[k, 1] - s[VY])))
        samples.append([scene.step(forces[k, i], DT).copy() for i, scene in enumerate(scenes)])
        tasks.append([scene.task_state() for scene in scenes])
        states.append([scene.object_state() for scene in scenes])
    assert tasks[-1][0].placed
    return forces, np.array(samples), tasks, states


@pytest.fixture(scope="module")
def batch_references():
    return _batch_references(_config())


def test_non_interference_batch_scene_equals_single_scenes_bit_for_bit(batch_references):
    """Non-interference, not a correctness reference; against the single-trial path: three single scenes (each object alone in its own
    space) driven by three force histories (one carried over the cylinder after bumping it, one
    pushed to and fro along the table and against the cylinder, one resting). A batch scene of
    three objects in one space driven by the same forces gives, every tick, the same sample
    rows bit for bit, the same task states and object states. The three objects start in the
    same place and overlap through most of the run (checked here): that they never interact is
    what the bitwise equality shows, each meets the table and the cylinder as it would alone
    (two of them press on the cylinder at the same time)."""
    forces, expected, tasks, states = batch_references
    cfg = _config()
    scene = PickPlaceScene(cfg, trials=3)
    assert scene.sample.shape == (3, len(SAMPLE_FIELDS))
    overlapping = 0
    for k in range(_BATCH_TICKS):
        out = scene.step(forces[k], DT)
        assert out is scene.sample
        assert out.tobytes() == expected[k].tobytes(), f"tick {k}"
        for i in range(3):
            assert scene.task_state(i) == tasks[k][i], f"tick {k}, trial {i}"
            assert scene.object_state(i) == states[k][i], f"tick {k}, trial {i}"
        x, y = out[:, X], out[:, Y]
        apart = ((np.abs(x[:, None] - x) >= cfg.object_width)
                 | (np.abs(y[:, None] - y) >= cfg.object_height))
        overlapping += not apart[np.triu_indices(3, 1)].all()
    assert overlapping > _BATCH_TICKS // 2
    # the histories differ: flight, sliding, rest, and two objects against the cylinder at once
    assert [tasks[-1][i].phase for i in range(3)] == ["placed", "start", "start"]
    assert [tasks[-1][i].cylinder_touched for i in range(3)] == [True, True, False]
    assert (expected[1000:2000, 0, TFY] == 0).any()
    assert np.abs(expected[:, 1, VX]).max() > 0.1 and np.abs(expected[:, 2, VX]).max() < 1e-9
    assert ((expected[:, 0, CFX] < 0) & (expected[:, 1, CFX] < 0)).any()
    assert not expected[:, 2, CFX:].any() and (expected[1:, 2, TFY] > 0).all()


@pytest.mark.parametrize("frozen,at", [(0, 500), (1, 450), (0, 1800), (2, 5)])
def test_frozen_trial_keeps_its_row_while_the_others_continue(batch_references, frozen, at):
    """Reference: the single-trial path, as above. After freeze(i) at a tick, row i of the
    sample and task_state(i) keep, bit for bit, the values they had after that tick (the single
    scene's at that tick) over the next 1200 ticks (the frozen object still gets its forces and
    falls, unobserved), and the other rows go on equal to their single scenes' bit for bit.
    Frozen: the carried object and the pushed one while both press on the cylinder (ticks 500
    and 450), the carried one in flight, the resting one."""
    forces, expected, tasks, _ = batch_references
    scene = PickPlaceScene(_config(), trials=3)
    others = [i for i in range(3) if i != frozen]
    if at in (450, 500):
        assert (expected[at, :2, CFX] < 0).all()
    for k in range(at + 1):
        scene.step(forces[k], DT)
    assert scene.sample.tobytes() == expected[at].tobytes()
    scene.freeze(frozen)
    kept, kept_task = expected[at, frozen].tobytes(), tasks[at][frozen]
    for k in range(at + 1, min(at + 1201, _BATCH_TICKS)):
        out = scene.step(forces[k], DT)
        assert out[frozen].tobytes() == kept, f"tick {k}"
        assert scene.task_state(frozen) == kept_task, f"tick {k}"
        assert out[others].tobytes() == expected[k, others].tobytes(), f"tick {k}"
        for i in others:
            assert scene.task_state(i) == tasks[k][i], f"tick {k}, trial {i}"
    # the frozen object left the observed world: it is no longer where its row says
    assert scene.bodies[frozen].position.y < expected[at, frozen, Y] - 0.1
