"""Pick-and-place of a light object over a small cylinder, in the vertical plane of the motion.

The task of ``004_c3ba82d0c61c859a.txt`` (Sect. 3.2, Fig. 7): a 0.47 kg object is moved from an
initial target on a table to a final one "through a passage above a small cylinder" of height
8 cm. The virtual object obeys Newton's laws in a physics engine and is driven by a virtual
proportional-derivative coupling from the haptic handle; gravity acts on the object outside the
coupling, and the coupling force is also applied, with the opposite sign, on the arm (004, Fig. 3).
This module is the physics-engine half: a pymunk (Chipmunk) scene in which the coupling force
computed by the trial loop is applied to the object each controller tick, and which reports the
object's state and the forces the table and the cylinder exert on it.

Plane. The scene is the vertical plane of the transfer: scene ``x`` horizontal along the movement
from the start to the end target, scene ``y`` up. The movement is read as a side-to-side transfer
in front of the user; in the device world frame of ``device_models/`` (z up, x forward from the
shoulder to the handle, so that the base yaw moves the handle along y) scene ``x`` is world ``+y``
and scene ``y`` is world ``+z`` (an estimate: 004 does not state the direction of the transfer).
World ``+x``, the out-of-plane direction, is the plane normal; motion along it is held by the
arm's virtual guide, not by this module. :data:`SCENE_X_AXIS`, :data:`SCENE_Y_AXIS` and
:data:`PLANE_NORMAL` give the mapping (a right-handed frame, so a positive scene angle turns about
world ``+x``); :func:`world_to_scene` and :func:`scene_to_world` apply it to positions and forces.
Scene coordinates are world coordinates along those axes, without offset.

Geometry (defaults of :class:`PickPlaceConfig`; each field names its source or says "estimate").
The table top is the horizontal line ``y = table_height``, a static segment. The cylinder stands
on the table: 004 gives its height (8 cm, Fig. 7 caption) and calls it "small", so it is upright,
an obstacle to lift the object over, and its section in the plane of the motion is a rectangle of
its diameter by its height (a static box standing on the table). The object is a rigid box; 004
gives only its mass. Its orientation follows the handle in 004's 6-DOF coupling and "the object
was balanced to avoid any torque interference", so by default it does not rotate (infinite moment
of inertia); ``object_rotates`` gives it the moment of a uniform box instead.

Contact. Chipmunk's contacts are rigid and inelastic with Coulomb friction (one coefficient,
static equal to kinetic, the product of the two shapes' ``friction``), solved by sequential
impulses. Its defaults are for pixel units: ``collision_slop`` (overlap left uncorrected) defaults
to 0.1, which in metres lets the object rest up to 10 cm deep inside the table; the scene sets it
in SI. Overlap beyond the slop is pushed out by bias velocities that add no momentum, so the
reported impulses are the contact's. The force of a contact on the object is its arbiter's
``total_impulse`` (read in a ``post_solve`` callback; with the handler's collision types ordered
object first, it is the impulse on the object) summed over the sub-steps of a tick and divided by
the tick: the mean contact force over the controller period, so its integral is the momentum the
contact transferred.

Integration. Each Chipmunk step of length ``h`` (a sub-step) first moves the body with the
velocity it has, ``p += v h``, then finds the contacts, adds gravity and the applied force to the
velocity, ``v += (g + f / m) h``, and solves the contacts on that velocity, which the next step
moves with: semi-implicit (symplectic) Euler in which the position of a sample lags its velocity
by one step. A coupling force applied over a tick changes the velocity reported at its end and
the position from the next tick on. Forces set on a body are cleared by every ``Space.step``, so
the coupling force is set again on each sub-step (held over the tick, as the controller holds it).
The contact solver is pinned to ``SolverMode.BASELINE`` (pymunk 7.4's default, announced to
change), and :meth:`PickPlaceScene.reset` builds a fresh space, so no cached contact impulse
(warm start) carries over: the same inputs give the same trajectory, bit for bit.
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

import numpy as np
import pymunk
import pymunk.batch

from study.environments.pick_place_config import TABLE_HALF_LENGTH_M, PickPlaceConfig
from study.kernels import kernel

__all__ = ["PHASES", "SAMPLE_FIELDS", "ObjectState", "PickPlaceScene", "TaskState"]

SAMPLE_FIELDS: tuple[tuple[str, str], ...] = (
    ("x_m", "Object centre, scene x (horizontal), m"),
    ("y_m", "Object centre, scene y (up), m"),
    ("angle_rad", "Object angle, counter-clockwise in the scene, rad"),
    ("vx_m_s", "Object velocity, scene x, m/s"),
    ("vy_m_s", "Object velocity, scene y, m/s"),
    ("angular_velocity_rad_s", "Object angular velocity, rad/s"),
    ("table_force_x_n", "Force of the table on the object, scene x, mean over the tick, N"),
    ("table_force_y_n", "Force of the table on the object, scene y, mean over the tick, N"),
    ("cylinder_force_x_n", "Force of the cylinder on the object, scene x, mean over the tick, N"),
    ("cylinder_force_y_n", "Force of the cylinder on the object, scene y, mean over the tick, N"),
)
"""Entries of the array :meth:`PickPlaceScene.step` returns, in order, with units."""

PHASES: tuple[str, ...] = ("start", "lifted", "above_cylinder", "past_cylinder", "placed")
"""Task phases reported by :meth:`PickPlaceScene.task_state`, in the order of the task."""

_TABLE, _CYLINDER, _OBJECT = 1, 2, 3  # collision types (trial i's object: _OBJECT + i)
_TABLE_RADIUS_M = 0.01  # half thickness of the table segment; its top is table_height
_X, _Y, _ANGLE, _VX, _VY, _OMEGA, _TFX, _TFY, _CFX, _CFY = range(len(SAMPLE_FIELDS))


class ObjectState(NamedTuple):
    """Kinematic state of the object, scene coordinates."""

    position: tuple[float, float]
    """Centre of mass, m."""
    velocity: tuple[float, float]
    """Velocity of the centre of mass, m/s."""
    angle: float
    """Angle, counter-clockwise, rad."""
    angular_velocity: float
    """Angular velocity, rad/s."""


class TaskState(NamedTuple):
    """Progress of the transfer since the last :meth:`PickPlaceScene.reset`."""

    phase: str
    """The furthest of :data:`PHASES` that holds now (``above_cylinder`` only while above it)."""
    picked_up: bool
    """The object's bottom has been ``lift_threshold`` above the table since the reset."""
    above_cylinder: bool
    """The object is over the cylinder now: clear of its top and overlapping it horizontally."""
    passed_cylinder: bool
    """The object has been above the cylinder and now lies wholly on the end target's side."""
    placed: bool
    """Past the cylinder, resting on the table (table force up, speed at most ``placed_speed``),
    its centre within ``target_tolerance`` of the end target."""
    cylinder_touched: bool
    """The object has touched the cylinder since the reset (a collision with the obstacle)."""


_STATE_FIELDS = (pymunk.batch.BodyFields.ANGLE | pymunk.batch.BodyFields.POSITION
                 | pymunk.batch.BodyFields.VELOCITY | pymunk.batch.BodyFields.ANGULAR_VELOCITY)
_FORCE_FIELDS = pymunk.batch.BodyFields.FORCE | pymunk.batch.BodyFields.TORQUE
_OBJECTS_APART = 1  # shape filter group of the objects: shapes of one group never collide


def _columns(layout: pymunk.batch.Layout, fields: tuple) -> list[int]:
    """Float-record columns of ``fields`` (each a (field, component) pair) in ``layout``."""
    return [layout[field][0] + component for field, component in fields]


_B = pymunk.batch.BodyFields
# the batch API's record columns of SAMPLE_FIELDS' x, y, angle, vx, vy, angular velocity
_STATE_COLUMNS = np.array(_columns(pymunk.batch.get_body_layout(_STATE_FIELDS), (
    (_B.POSITION, 0), (_B.POSITION, 1), (_B.ANGLE, 0), (_B.VELOCITY, 0), (_B.VELOCITY, 1),
    (_B.ANGULAR_VELOCITY, 0))))


_FORCE_LAYOUT = pymunk.batch.get_body_layout(_FORCE_FIELDS)
_FORCE_COLUMNS = np.array(_columns(_FORCE_LAYOUT, ((_B.FORCE, 0), (_B.FORCE, 1),
                                                   (_B.TORQUE, 0))))
if _FORCE_COLUMNS[1] != _FORCE_COLUMNS[0] + 1:
    raise RuntimeError("pymunk's batch API no longer keeps a body's force as two adjacent floats")
_FORCE_XY = slice(int(_FORCE_COLUMNS[0]), int(_FORCE_COLUMNS[0]) + 2)
_TORQUE = int(_FORCE_COLUMNS[2])


@kernel
def _write_states(records, rows, columns, impulses, per_s, active, sample):
    """The active trials' sample rows (:data:`SAMPLE_FIELDS`): the body states from the batch
    API's float ``records`` (trial ``i``'s at record ``rows[i]``, field ``f`` in column
    ``columns[f]``) and the mean contact forces ``impulses * per_s`` (the impulses are zero after
    a tick without contact)."""
    for i in range(sample.shape[0]):
        if active[i]:
            record = records[rows[i]]
            for f in range(columns.shape[0]):
                sample[i, f] = record[columns[f]]
            for c in range(4):
                sample[i, _TFX + c] = impulses[i, c] * per_s


class PickPlaceScene:
    """The pick-and-place scene stepped at the controller rate, for one trial or a batch.

    A batch holds one object per trial in one pymunk space: the objects never touch each other
    (one shape filter group), each meets the table and the cylinder as it would alone, and one
    ``Space.step`` advances them all (Chipmunk solves each object's contacts with static shapes
    only, so an object's trajectory does not depend on the others'). Forces are set and states
    read for all objects at once through ``pymunk.batch`` (pymunk is pinned: that module is
    marked experimental).

    Parameters
    ----------
    config : PickPlaceConfig
        Geometry, mass, contacts and solver settings.
    trials : int, optional
        Number of objects (trials) in the batch; without it, one, and the arrays are seen
        without the trial axis.

    Attributes
    ----------
    space : pymunk.Space
        The physics space (rebuilt by :meth:`reset`).
    bodies : list of pymunk.Body
        The objects, one per trial.
    time : float
        Simulated time since the last reset, s.
    sample : numpy.ndarray
        The last tick's :data:`SAMPLE_FIELDS` (one row per trial in a batch), updated in place
        by :meth:`step` (copy to keep).
    table_force, cylinder_force : numpy.ndarray
        Read-only views of ``sample``: the mean forces of the table and of the cylinder on the
        object over the last tick, scene ``(x, y)``, N. They follow every step without
        allocation.
    """

    def __init__(self, config: PickPlaceConfig, trials: int | None = None) -> None:
        self.config = config
        self._single = trials is None
        n = self.trials = 1 if trials is None else int(trials)
        if n < 1:
            raise ValueError(f"a scene needs at least one trial, got {trials}")
        self._sample = np.zeros((n, len(SAMPLE_FIELDS)))
        self.sample = self._sample[0] if self._single else self._sample
        self.table_force = self.sample[..., _TFX:_TFY + 1]
        self.cylinder_force = self.sample[..., _CFX:_CFY + 1]
        self.table_force.flags.writeable = False
        self.cylinder_force.flags.writeable = False
        # per trial: table x, y and cylinder x, y impulses and the cylinder contacts over a tick
        # (written by the contact callbacks)
        self._impulses = np.zeros((n, 5))
        self._touched = [False, False]  # any contact this tick, any with the cylinder
        self._active = np.ones(n, dtype=bool)
        self._picked_up = np.zeros(n, dtype=bool)
        self._over_cylinder = np.zeros(n, dtype=bool)
        self._cylinder_touched = np.zeros(n, dtype=bool)
        half_w, half_h = 0.5 * config.object_width, 0.5 * config.object_height
        self._half = (half_w, half_h)
        c = config.cylinder_position
        r = 0.5 * config.cylinder_diameter
        self._cylinder_span = (c - r, c + r)
        self._direction = 1.0 if config.end > c else -1.0
        self._table_top, self._lift_threshold = config.table_height, config.lift_threshold
        self._top_resting = config.cylinder_top - 2.0 * config.collision_slop
        self._state_buffer = pymunk.batch.Buffer()
        self.reset()

    @property
    def body(self) -> pymunk.Body:
        """The object of a single-trial scene."""
        if not self._single:
            raise AttributeError("a batch scene has one body per trial: use bodies")
        return self.bodies[0]

    @property
    def object_shape(self) -> pymunk.Poly:
        """The object's shape of a single-trial scene."""
        if not self._single:
            raise AttributeError("a batch scene has one shape per trial: use object_shapes")
        return self.object_shapes[0]

    def _build(self) -> None:
        cfg = self.config
        space = pymunk.Space()
        space.solver_mode = pymunk.SolverMode.BASELINE
        space.gravity = (0.0, -cfg.gravity)
        space.collision_slop = cfg.collision_slop
        space.iterations = cfg.iterations
        c, y0 = cfg.cylinder_position, cfg.table_height
        table = pymunk.Segment(space.static_body, (c - TABLE_HALF_LENGTH_M, y0 - _TABLE_RADIUS_M),
                               (c + TABLE_HALF_LENGTH_M, y0 - _TABLE_RADIUS_M), _TABLE_RADIUS_M)
        left, right = self._cylinder_span
        top = cfg.cylinder_top
        cylinder = pymunk.Poly(space.static_body,
                               [(left, y0), (right, y0), (right, top), (left, top)])
        # pymunk multiplies the two shapes' coefficients: the object's are 1, the surfaces' the
        # pair's coefficients.
        table.friction, cylinder.friction = cfg.friction_table, cfg.friction_cylinder
        table.elasticity = cylinder.elasticity = cfg.elasticity
        table.collision_type, cylinder.collision_type = _TABLE, _CYLINDER
        space.add(table, cylinder)
        moment = (pymunk.moment_for_box(cfg.object_mass, (cfg.object_width, cfg.object_height))
                  if cfg.object_rotates else math.inf)
        apart = pymunk.ShapeFilter(group=_OBJECTS_APART)
        bodies, boxes = [], []
        for i in range(self.trials):
            body = pymunk.Body(cfg.object_mass, moment)
            box = pymunk.Poly.create_box(body, (cfg.object_width, cfg.object_height))
            box.friction = box.elasticity = 1.0
            box.collision_type = _OBJECT + i  # its own contact handlers: no lookup per contact
            box.filter = apart
            space.add(body, box)
            bodies.append(body)
            boxes.append(box)
        touched = self._touched

        def contact_handlers(row: np.ndarray) -> tuple[Callable, Callable]:
            """Post-solve callbacks of one trial's object on the table and on the cylinder,
            adding the contact impulses into its ``row`` of :attr:`_impulses`."""

            def on_table(arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
                j = arbiter.total_impulse
                row[0] += j.x
                row[1] += j.y
                touched[0] = True

            def on_cylinder(arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
                j = arbiter.total_impulse
                row[2] += j.x
                row[3] += j.y
                row[4] += 1
                touched[0] = touched[1] = True

            return on_table, on_cylinder

        for i, row in enumerate(self._impulses):
            on_table, on_cylinder = contact_handlers(row)
            space.on_collision(_OBJECT + i, _TABLE, post_solve=on_table)
            space.on_collision(_OBJECT + i, _CYLINDER, post_solve=on_cylinder)
        self.space, self.bodies, self.table_shape, self.cylinder_shape, self.object_shapes = (
            space, bodies, table, cylinder, boxes)
        # The batch API reads and writes the bodies in the space's own order.
        ids = pymunk.batch.Buffer()
        pymunk.batch.get_space_bodies(space, pymunk.batch.BodyFields.BODY_ID, ids)
        native = list(memoryview(ids.int_buf()).cast("P"))  # the static body's too
        record = {body_id: r for r, body_id in enumerate(native)}
        self._records = len(native)
        self._trial_rows = np.array([record[body.id] for body in bodies], dtype=np.int64)
        first = int(self._trial_rows[0])
        if not np.array_equal(self._trial_rows, np.arange(first, first + self.trials)):
            raise RuntimeError("pymunk's batch API lists the objects' bodies out of the order "
                               "they were added in (pymunk is pinned at 7.4.0, which keeps it)")
        self._force_buffer = pymunk.batch.Buffer()
        self._force_records = np.zeros((self._records, _FORCE_LAYOUT.float_stride))
        self._trial_forces = self._force_records[first:first + self.trials]
        """The trials' rows of the force records (a view)."""
        self._torqued = False  # whether a torque was set (else the records hold zero)
        self._force_buffer.set_float_buf(self._force_records.reshape(-1))

    def reset(self, start: float | None = None, lift: float = 0.0) -> None:
        """Rebuild the space with the objects level and at rest, their bottoms ``lift`` above
        the table.

        Parameters
        ----------
        start : float, optional
            Scene x of the objects' centres, m; the config's ``start`` by default.
        lift : float
            Height of the objects' bottoms above the table top, m (>= 0; 0 rests them on the
            table).
        """
        cfg = self.config
        x = cfg.start if start is None else float(start)
        lift = float(lift)
        if not (math.isfinite(x) and math.isfinite(lift) and lift >= 0.0):
            raise ValueError(f"reset needs a finite start and a lift >= 0 (got {x}, {lift})")
        half_w, half_h = self._half
        left, right = self._cylinder_span
        if x + half_w > left and x - half_w < right and lift < cfg.cylinder_height:
            raise ValueError(f"an object at x = {x} m with its bottom {lift} m above the table "
                             "overlaps the cylinder")
        self._build()
        for body in self.bodies:
            body.position = (x, cfg.table_height + lift + half_h)
            self.space.reindex_shapes_for_body(body)
        self.time = 0.0
        self._impulses.fill(0.0)
        self._touched[:] = (False, False)
        self._active.fill(True)
        self._picked_up.fill(False)
        self._over_cylinder.fill(False)
        self._flags_set = False
        self._cylinder_touched.fill(False)
        self._write_sample(0.0)

    def freeze(self, trial: int) -> None:
        """End a trial of the batch: its object no longer touches anything and its
        :attr:`sample` row and task state keep their last values (it keeps moving in the space
        under whatever force :meth:`step` gives it, unobserved; the other objects are not
        affected)."""
        self._active[trial] = False
        self.object_shapes[trial].filter = pymunk.ShapeFilter(group=_OBJECTS_APART, mask=0)
        self.space.reindex_shapes_for_body(self.bodies[trial])

    def step(self, force: Any, dt: float, torque: Any = None) -> np.ndarray:
        """Advance one controller tick with the coupling forces held on the objects.

        Parameters
        ----------
        force : array_like
            Coupling force on each object's centre of mass, scene ``(x, y)``, N (2 values, or
            trials x 2; gravity is added by the scene). The arm renders its opposite.
        dt : float
            Controller period, s; keep it fixed (Chipmunk's contact persistence assumes so).
        torque : float or array_like, optional
            Coupling torque on each object, N m (no effect unless ``object_rotates``); none by
            default.

        Returns
        -------
        numpy.ndarray
            :attr:`sample`, the state at the end of the tick and the mean contact forces over it
            (:data:`SAMPLE_FIELDS`); the same array each call, overwritten by the next step.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive period, got {dt}")
        records = self._trial_forces
        records[:, _FORCE_XY] = force
        if torque is not None or self._torqued:
            records[:, _TORQUE] = 0.0 if torque is None else torque
            self._torqued = torque is not None
        n = self.config.substeps
        h = dt / n
        space, buffer, set_bodies = self.space, self._force_buffer, pymunk.batch.set_space_bodies
        touched = self._touched
        if touched[0]:  # the contact callbacks wrote impulses last tick
            self._impulses.fill(0.0)
            touched[0] = touched[1] = False
        for _ in range(n):
            # pymunk clears forces after every step: set them again
            set_bodies(space, _FORCE_FIELDS, buffer)
            space.step(h)
        self.time += dt
        self._write_sample(1.0 / dt)
        return self.sample

    def _write_sample(self, per_s: float) -> None:
        """Copy the bodies' states and the tick's mean contact forces into ``sample`` (the
        active trials' rows); update the task's lasting flags."""
        buffer = self._state_buffer
        buffer.clear()
        pymunk.batch.get_space_bodies(self.space, _STATE_FIELDS, buffer)
        records = np.frombuffer(buffer.float_buf()).reshape(self._records, -1)
        sample, active, n = self._sample, self._active, self.trials
        _write_states(records, self._trial_rows, _STATE_COLUMNS, self._impulses, per_s, active,
                      sample)
        if not self._flags_set:
            x, y = sample[:, _X], sample[:, _Y]
            half_w, half_h = self._extents(sample[:, _ANGLE])
            bottom = y - half_h
            self._picked_up |= active & (bottom - self._table_top > self._lift_threshold)
            self._over_cylinder |= active & self._above(x, half_w, bottom)
            # a frozen trial's flags no longer change
            self._flags_set = np.count_nonzero((self._picked_up & self._over_cylinder)
                                               | ~active) == n
        if self._touched[1]:
            self._cylinder_touched |= active & (self._impulses[:, 4] > 0)

    def _extents(self, angle: Any) -> tuple[Any, Any]:
        """Half width and half height of the object's axis-aligned bounding box at ``angle``
        (rad; one value or an array of them)."""
        half_w, half_h = self._half
        if not self.config.object_rotates:
            return half_w, half_h
        ca, sa = np.abs(np.cos(angle)), np.abs(np.sin(angle))
        return half_w * ca + half_h * sa, half_w * sa + half_h * ca

    def _above(self, x: Any, half_w: Any, bottom: Any) -> Any:
        """Whether an object spanning ``x +- half_w`` with its bottom at ``bottom`` is over the
        cylinder (resting on its top counts: contacts settle up to twice the slop deep)."""
        left, right = self._cylinder_span
        return (x + half_w > left) & (x - half_w < right) & (bottom >= self._top_resting)

    def object_state(self, trial: int = 0) -> ObjectState:
        """Position, velocity, angle and angular velocity of a trial's object now."""
        s = self._sample[trial].tolist()
        return ObjectState((s[_X], s[_Y]), (s[_VX], s[_VY]), s[_ANGLE], s[_OMEGA])

    def task_state(self, trial: int = 0) -> TaskState:
        """Progress of a trial's transfer after the last tick (see :class:`TaskState`)."""
        cfg, s = self.config, self._sample[trial].tolist()
        x = s[_X]
        half_w, half_h = self._extents(s[_ANGLE])
        half_w, half_h = float(half_w), float(half_h)
        above = bool(self._above(x, half_w, s[_Y] - half_h))
        left, right = self._cylinder_span
        beyond = x - half_w >= right if self._direction > 0 else x + half_w <= left
        passed = bool(self._over_cylinder[trial]) and beyond
        placed = (passed and s[_TFY] > 0.0 and abs(x - cfg.end) <= cfg.target_tolerance
                  and math.hypot(s[_VX], s[_VY]) <= cfg.placed_speed)
        if placed:
            phase = "placed"
        elif passed:
            phase = "past_cylinder"
        elif above:
            phase = "above_cylinder"
        elif self._picked_up[trial]:
            phase = "lifted"
        else:
            phase = "start"
        return TaskState(phase, bool(self._picked_up[trial]), above, passed, placed,
                         bool(self._cylinder_touched[trial]))
