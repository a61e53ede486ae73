"""Rigid-body terms of a tree of revolute joints in compiled kernels: the joint-space mass
matrix, the bias torques and one frame's position and Jacobian, for many states at once.

Pinocchio evaluates these per call from Python, a few microseconds of call overhead each; an arm
batch of a closed chain needs the Jacobian and the constrained dynamics of every arm at every RK4
stage, so the call overhead, not the arithmetic, set its speed. :class:`RigidTree` copies the
model's constants (tree, joint placements, axes, inertias, armature, gravity, the frame's
placement) into arrays once; the kernels loop over the states.

The algorithms, in world coordinates (Featherstone, *Rigid Body Dynamics Algorithms*, 2008,
ch. 3 and 5; Siciliano et al., *Robotics: Modelling, Planning and Control*, 2009, Sect. 3.1 and
7.5):

* forward kinematics: body ``b`` with parent ``a`` has ``R_b = R_a R0_b Rot(u_b, theta_b)`` and
  origin ``p_b = p_a + R_a p0_b``; its world axis is ``z_b = R_a R0_b u_b``;
* the mass matrix as the sum over bodies of ``m J_v^T J_v + J_w^T I J_w`` at each body's centre of
  mass (column ``j`` of an ancestor joint: ``J_v = z_j x (c_b - p_j)``, ``J_w = z_j``), plus the
  armature on the diagonal (Pinocchio's ``crba`` with ``model.armature``);
* the bias torques ``C(theta, theta_d) theta_d + g(theta)`` by the recursive Newton-Euler
  algorithm at zero joint acceleration with the base accelerating at ``-g`` (Pinocchio's
  ``nonLinearEffects``);
* the frame's world position and linear Jacobian (``LOCAL_WORLD_ALIGNED``, Pinocchio's
  ``computeFrameJacobian(...)[:3]``): column ``j`` is ``z_j x (p_f - p_j)`` for the joints that
  carry the frame;
* the frame placed at a position by damped least squares on that Jacobian, some joints held
  (:func:`solve_frame_position`), along a path of positions (:func:`follow_frame_path`) or while
  a held joint turns (:func:`turn_holding_frame`): an arm's postures for a position.

The results equal Pinocchio's to rounding (``tests/devices/test_rigid_tree.py`` compares them on
every shipped model at random states, to 1e-12 relative).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from study.kernels import kernel

__all__ = ["RigidTree", "cholesky_solve", "follow_frame_path", "joint_torque_regressor",
           "mapped_dynamics", "mapped_handle_motion", "mapped_mass_matrices",
           "solve_frame_position", "times", "to_tree", "transposed_times", "tree_terms",
           "turn_holding_frame"]

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}
"""Pinocchio's revolute joints about an axis of their frame, by short name, and the axis."""


@dataclass(frozen=True)
class RigidTree:
    """A Pinocchio model's constants as arrays for the kernels (bodies in Pinocchio's joint
    order, ``b = joint id - 1``; a parent precedes its children).

    Attributes
    ----------
    parent : numpy.ndarray
        (nb,) int: each body's parent body, -1 for the world.
    rotation0, translation0 : numpy.ndarray
        (nb, 3, 3) and (nb, 3), m: the joint's placement in its parent's frame at zero angle.
    axis : numpy.ndarray
        (nb, 3): the joint's unit axis in its own frame.
    mass : numpy.ndarray
        (nb,), kg.
    lever : numpy.ndarray
        (nb, 3), m: the centre of mass in the body's frame.
    inertia : numpy.ndarray
        (nb, 3, 3), kg m^2: rotational inertia about the centre of mass, body frame.
    armature : numpy.ndarray
        (nb,), kg m^2: added to the mass matrix's diagonal.
    gravity : numpy.ndarray
        (3,), m/s^2, world frame.
    support : numpy.ndarray
        (nb, nb) bool: ``support[b, j]`` when joint ``j`` moves body ``b`` (``j`` is ``b`` or an
        ancestor of it).
    frame_body : int
        The body that carries the frame.
    frame_translation : numpy.ndarray
        (3,), m: the frame's origin in that body's frame.
    """

    parent: np.ndarray
    rotation0: np.ndarray
    translation0: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    lever: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    support: np.ndarray
    frame_body: int
    frame_translation: np.ndarray

    @classmethod
    def of(cls, model: pin.Model, frame: int) -> "RigidTree | None":
        """The tree of ``model`` with frame id ``frame``, or ``None`` when a joint is not a
        revolute joint about an axis of its frame (``JointModelRX``, ``RY``, ``RZ``), which the
        kernels do not implement (the caller then keeps Pinocchio)."""
        nb = model.njoints - 1
        names = [model.joints[i].shortname() for i in range(1, model.njoints)]
        if any(name not in _AXES for name in names) or any(
                model.joints[i].idx_v != i - 1 for i in range(1, model.njoints)):
            return None
        parent = np.array([model.parents[i] - 1 for i in range(1, model.njoints)], dtype=np.int64)
        support = np.zeros((nb, nb), dtype=np.bool_)
        for b in range(nb):
            j = b
            while j >= 0:
                support[b, j] = True
                j = parent[j]
        placements = [model.jointPlacements[i] for i in range(1, model.njoints)]
        inertias = [model.inertias[i] for i in range(1, model.njoints)]
        placement = model.frames[frame].placement  # (its rotation: only the origin is used)
        return cls(
            parent=parent,
            rotation0=np.array([p.rotation for p in placements], dtype=float),
            translation0=np.array([p.translation for p in placements], dtype=float),
            axis=np.array([_AXES[name] for name in names], dtype=float),
            mass=np.array([i.mass for i in inertias], dtype=float),
            lever=np.array([i.lever for i in inertias], dtype=float),
            inertia=np.array([i.inertia for i in inertias], dtype=float),
            armature=np.array(model.armature, dtype=float),
            gravity=np.array(model.gravity.linear, dtype=float),
            support=support,
            frame_body=int(model.frames[frame].parentJoint) - 1,
            frame_translation=np.array(placement.translation, dtype=float))

    @property
    def arrays(self) -> tuple:
        """The constants in the kernels' argument order."""
        return (self.parent, self.rotation0, self.translation0, self.axis, self.mass, self.lever,
                self.inertia, self.armature, self.gravity, self.support, self.frame_body,
                self.frame_translation)

    @property
    def kinematics(self) -> tuple:
        """The constants of the kinematic kernels (:func:`mapped_handle_motion`,
        :func:`mapped_frame_jacobian`, :func:`solve_frame_position`), in their argument
        order."""
        return (self.parent, self.rotation0, self.translation0, self.axis, self.support,
                self.frame_body, self.frame_translation)


@kernel
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@kernel
def _kinematics(parent, rotation0, translation0, axis, theta, R, p, z, scratch):
    """World rotation ``R[b]``, joint origin ``p[b]`` (m) and world joint axis ``z[b]`` of every
    body at the joint angles ``theta`` (rad); ``scratch``: 18 values of work space."""
    nb = parent.shape[0]
    before = scratch[:9].reshape(3, 3)
    turn = scratch[9:18].reshape(3, 3)
    for b in range(nb):
        a = parent[b]
        if a < 0:  # (element by element: numba compiles array slicing slowly)
            for r in range(3):
                p[b, r] = translation0[b, r]
                for c in range(3):
                    before[r, c] = rotation0[b, r, c]
        else:
            for r in range(3):
                for c in range(3):
                    before[r, c] = (R[a, r, 0] * rotation0[b, 0, c] + R[a, r, 1] * rotation0[b, 1, c]
                                    + R[a, r, 2] * rotation0[b, 2, c])
                p[b, r] = p[a, r] + (R[a, r, 0] * translation0[b, 0]
                                     + R[a, r, 1] * translation0[b, 1]
                                     + R[a, r, 2] * translation0[b, 2])
        u = axis[b]
        s = np.sin(theta[b])
        v = 1.0 - np.cos(theta[b])
        # Rodrigues: I + sin [u]x + (1 - cos) [u]x^2, [u]x^2 = u u^T - I
        for r in range(3):
            for c in range(3):
                turn[r, c] = v * u[r] * u[c]
            turn[r, r] += 1.0 - v
        turn[0, 1] -= s * u[2]
        turn[1, 0] += s * u[2]
        turn[0, 2] += s * u[1]
        turn[2, 0] -= s * u[1]
        turn[1, 2] -= s * u[0]
        turn[2, 1] += s * u[0]
        for r in range(3):
            z[b, r] = before[r, 0] * u[0] + before[r, 1] * u[1] + before[r, 2] * u[2]
            for c in range(3):
                R[b, r, c] = (before[r, 0] * turn[0, c] + before[r, 1] * turn[1, c]
                              + before[r, 2] * turn[2, c])


@kernel
def scratch_size(nb):
    """The work space :func:`_tree_terms` takes for a tree of ``nb`` bodies (float64 values)."""
    return 45 * nb + 48


@kernel
def dynamics_work_size(nb, dof):
    """The work space :func:`mapped_dynamics` takes for a tree of ``nb`` bodies driven by ``dof``
    device joints (float64 values)."""
    return 7 * nb + nb * nb + nb * dof + dof * dof + dof + 3 + scratch_size(nb)


@kernel
def _tree_terms(parent, rotation0, translation0, axis, mass, lever, inertia, armature, gravity,
                support, frame_body, frame_translation, theta, theta_d, jacobian,
                M, bias, frame_position, frame_jacobian, scratch):
    """At the state ``(theta, theta_d)`` (rad, rad/s): the mass matrix into ``M`` (nb, nb;
    kg m^2), the bias torques into ``bias`` (nb; N m), the frame's world position into
    ``frame_position`` (3; m) and, if ``jacobian``, its linear Jacobian into ``frame_jacobian``
    (3, nb; m/rad); ``scratch``: :func:`scratch_size` values of work space, so that a call
    allocates nothing. See the module docstring."""
    nb = parent.shape[0]
    R = scratch[:9 * nb].reshape(nb, 3, 3)
    p = scratch[9 * nb:12 * nb].reshape(nb, 3)
    z = scratch[12 * nb:15 * nb].reshape(nb, 3)
    _kinematics(parent, rotation0, translation0, axis, theta, R, p, z,
                scratch[45 * nb + 24:45 * nb + 42])
    c = scratch[15 * nb:18 * nb].reshape(nb, 3)        # centres of mass
    Iw = scratch[18 * nb:27 * nb].reshape(nb, 3, 3)    # world inertias about them
    tmp = scratch[45 * nb:45 * nb + 9].reshape(3, 3)
    for b in range(nb):
        for r in range(3):
            c[b, r] = p[b, r] + R[b, r, 0] * lever[b, 0] + R[b, r, 1] * lever[b, 1] + R[b, r, 2] * lever[b, 2]
            for k in range(3):
                tmp[r, k] = R[b, r, 0] * inertia[b, 0, k] + R[b, r, 1] * inertia[b, 1, k] + R[b, r, 2] * inertia[b, 2, k]
        for r in range(3):
            for k in range(3):
                Iw[b, r, k] = tmp[r, 0] * R[b, k, 0] + tmp[r, 1] * R[b, k, 1] + tmp[r, 2] * R[b, k, 2]

    # Mass matrix: sum over bodies of m Jv^T Jv + Jw^T I Jw.
    for j in range(nb):
        for k in range(nb):
            M[j, k] = 0.0
    jv = scratch[27 * nb:30 * nb].reshape(nb, 3)
    iz = scratch[45 * nb + 9:45 * nb + 12]
    arm = scratch[45 * nb + 12:45 * nb + 15]
    for b in range(nb):
        for j in range(nb):
            if support[b, j]:
                for r in range(3):
                    arm[r] = c[b, r] - p[j, r]
                _cross(z[j], arm, jv[j])
        for j in range(nb):
            if not support[b, j]:
                continue
            for r in range(3):
                iz[r] = Iw[b, r, 0] * z[j, 0] + Iw[b, r, 1] * z[j, 1] + Iw[b, r, 2] * z[j, 2]
            for k in range(j + 1):
                if support[b, k]:
                    M[j, k] += mass[b] * (jv[j, 0] * jv[k, 0] + jv[j, 1] * jv[k, 1] + jv[j, 2] * jv[k, 2]) + (
                        iz[0] * z[k, 0] + iz[1] * z[k, 1] + iz[2] * z[k, 2])
    for j in range(nb):
        M[j, j] += armature[j]
        for k in range(j):
            M[k, j] = M[j, k]

    # Bias torques: Newton-Euler at zero joint acceleration, the base accelerating at -g.
    w = scratch[30 * nb:33 * nb].reshape(nb, 3)    # angular velocity
    wd = scratch[33 * nb:36 * nb].reshape(nb, 3)   # angular acceleration
    ap = scratch[36 * nb:39 * nb].reshape(nb, 3)   # acceleration of the joint origin
    F = scratch[39 * nb:42 * nb].reshape(nb, 3)    # force and moment (about the joint origin)
    N = scratch[42 * nb:45 * nb].reshape(nb, 3)    # the subtree needs
    t1 = scratch[45 * nb + 15:45 * nb + 18]
    t2 = scratch[45 * nb + 18:45 * nb + 21]
    rvec = scratch[45 * nb + 21:45 * nb + 24]
    for b in range(nb):
        a = parent[b]
        if a < 0:
            for r in range(3):
                w[b, r] = z[b, r] * theta_d[b]
                wd[b, r] = 0.0
                ap[b, r] = -gravity[r]
        else:
            _cross(w[a], z[b], t1)
            for r in range(3):
                w[b, r] = w[a, r] + z[b, r] * theta_d[b]
                wd[b, r] = wd[a, r] + t1[r] * theta_d[b]
                rvec[r] = p[b, r] - p[a, r]
            _cross(wd[a], rvec, t1)
            _cross(w[a], rvec, t2)
            _cross(w[a], t2, rvec)
            for r in range(3):
                ap[b, r] = ap[a, r] + t1[r] + rvec[r]
        for r in range(3):
            rvec[r] = c[b, r] - p[b, r]
        _cross(wd[b], rvec, t1)
        _cross(w[b], rvec, t2)
        _cross(w[b], t2, arm)
        for r in range(3):
            F[b, r] = mass[b] * (ap[b, r] + t1[r] + arm[r])
        for r in range(3):
            t1[r] = Iw[b, r, 0] * w[b, 0] + Iw[b, r, 1] * w[b, 1] + Iw[b, r, 2] * w[b, 2]
        _cross(w[b], t1, t2)
        _cross(rvec, F[b], arm)
        for r in range(3):
            N[b, r] = (Iw[b, r, 0] * wd[b, 0] + Iw[b, r, 1] * wd[b, 1] + Iw[b, r, 2] * wd[b, 2]
                       + t2[r] + arm[r])
    for b in range(nb - 1, -1, -1):
        bias[b] = z[b, 0] * N[b, 0] + z[b, 1] * N[b, 1] + z[b, 2] * N[b, 2]
        a = parent[b]
        if a >= 0:
            for r in range(3):
                rvec[r] = p[b, r] - p[a, r]
            _cross(rvec, F[b], t1)
            for r in range(3):
                F[a, r] += F[b, r]
                N[a, r] += N[b, r] + t1[r]

    _frame(R, p, z, support, frame_body, frame_translation, jacobian, frame_position,
           frame_jacobian, scratch[45 * nb + 42:45 * nb + 48])


@kernel
def _frame(R, p, z, support, frame_body, frame_translation, jacobian, position, frame_jacobian,
           scratch):
    """The frame's world position into ``position`` (3; m) and, if ``jacobian``, its linear
    Jacobian into ``frame_jacobian`` (3, nb; m/rad; zero for the joints that do not carry it),
    from the bodies' kinematics ``R``, ``p``, ``z`` (:func:`_kinematics`); ``scratch``: 6
    values of work space."""
    f = frame_body
    arm = scratch[:3]
    column = scratch[3:6]
    for r in range(3):
        position[r] = p[f, r] + (R[f, r, 0] * frame_translation[0]
                                 + R[f, r, 1] * frame_translation[1]
                                 + R[f, r, 2] * frame_translation[2])
    if jacobian:
        for j in range(p.shape[0]):
            if support[f, j]:
                for r in range(3):
                    arm[r] = position[r] - p[j, r]
                _cross(z[j], arm, column)
                for r in range(3):
                    frame_jacobian[r, j] = column[r]
            else:
                for r in range(3):
                    frame_jacobian[r, j] = 0.0


@kernel
def to_tree(s, v, out):
    """Tree coordinates ``out = S v`` of device coordinates ``v`` (angles, rates or
    accelerations)."""
    nb, dof = s.shape
    for r in range(nb):
        t = 0.0
        for k in range(dof):
            t += s[r, k] * v[k]
        out[r] = t


@kernel
def _device_to_tree(s, q, qd, i, theta, theta_d):
    """Arm ``i``'s tree coordinates ``theta = S q`` and ``theta_d = S qd`` (rad, rad/s)."""
    to_tree(s, q[i], theta)
    to_tree(s, qd[i], theta_d)


@kernel
def times(a, b, out):
    """``out = a @ b`` (2-D), each element summed over the inner index in order."""
    for r in range(a.shape[0]):
        for k in range(b.shape[1]):
            t = 0.0
            for m in range(a.shape[1]):
                t += a[r, m] * b[m, k]
            out[r, k] = t


@kernel
def transposed_times(a, b, out):
    """``out = a.T @ b`` (2-D), each element summed over the shared first index in order."""
    for r in range(a.shape[1]):
        for k in range(b.shape[1]):
            t = 0.0
            for m in range(a.shape[0]):
                t += a[m, r] * b[m, k]
            out[r, k] = t


@kernel
def _project_mass(M, s, MS, out):
    """``S^T M S`` into ``out`` (dof, dof), ``M S`` into the work space ``MS`` (nb, dof)."""
    times(M, s, MS)
    transposed_times(s, MS, out)


@kernel
def cholesky_solve(A, b, L, y, x):
    """Solve ``A x = b`` for a symmetric positive definite ``A`` (n, n): its Cholesky factor
    ``A = L L^T`` into the lower triangle of ``L``, then ``L y = b`` and ``L^T x = y``. ``L``
    may be ``A`` and ``y`` and ``x`` may be ``b`` (in place)."""
    n = A.shape[0]
    for a in range(n):
        for k in range(a + 1):
            t = A[a, k]
            for m in range(k):
                t -= L[a, m] * L[k, m]
            if k == a:
                L[a, a] = np.sqrt(t)
            else:
                L[a, k] = t / L[k, k]
    for a in range(n):
        t = b[a]
        for m in range(a):
            t -= L[a, m] * y[m]
        y[a] = t / L[a, a]
    for a in range(n - 1, -1, -1):
        t = y[a]
        for m in range(a + 1, n):
            t -= L[m, a] * x[m]
        x[a] = t / L[a, a]


@kernel
def mapped_dynamics(parent, rotation0, translation0, axis, mass, lever, inertia, armature, gravity,
                    support, frame_body, frame_translation, arms, q, qd, tau, force, push, s,
                    dev_idx, out, work):
    """Device-joint accelerations (rad/s^2) of the arms ``arms`` into ``out[arm]``, for a tree
    driven in device coordinates ``q`` through ``theta = S q`` (``s``: (nb, dof), the identity on
    the rows ``dev_idx``): the motor torques ``tau`` (N m, (n, dof)) act on the rows ``dev_idx``
    and, if ``push``, the hand force ``force`` (N, (n, 3), world) at the frame as
    ``J(theta)^T f``. The dynamics ``M theta_dd + b = tau_theta + C^T lambda`` on the
    coordinates ``S q`` are those of ``S^T M S q_dd = S^T (tau_theta - b)``: a closed chain
    whose loop is the linear constraint ``C theta = 0`` with ``C S = 0`` (Pinocchio's
    ``forwardDynamics`` with that ``C``), or a reordered serial arm (``S`` a permutation,
    ``pin.aba``). ``S^T M S`` is positive definite: solved by Cholesky. ``work``: at least
    :func:`dynamics_work_size` values of work space (its contents do not matter), so that the
    call allocates nothing."""
    nb, dof = s.shape
    theta = work[:nb]
    theta_d = work[nb:2 * nb]
    bias = work[2 * nb:3 * nb]
    torque = work[3 * nb:4 * nb]
    M = work[4 * nb:4 * nb + nb * nb].reshape(nb, nb)
    o = 4 * nb + nb * nb
    J = work[o:o + 3 * nb].reshape(3, nb)  # (written where read: only with push)
    MS = work[o + 3 * nb:o + 3 * nb + nb * dof].reshape(nb, dof)
    o += 3 * nb + nb * dof
    A = work[o:o + dof * dof].reshape(dof, dof)
    rhs = work[o + dof * dof:o + dof * dof + dof]
    position = work[o + dof * dof + dof:o + dof * dof + dof + 3]
    o += dof * dof + dof + 3
    scratch = work[o:o + scratch_size(nb)]
    for i in arms:
        _device_to_tree(s, q, qd, i, theta, theta_d)
        _tree_terms(parent, rotation0, translation0, axis, mass, lever, inertia, armature,
                    gravity, support, frame_body, frame_translation, theta, theta_d, push, M,
                    bias, position, J, scratch)
        for r in range(nb):
            torque[r] = -bias[r]
            if push:
                torque[r] += J[0, r] * force[i, 0] + J[1, r] * force[i, 1] + J[2, r] * force[i, 2]
        for k in range(dof):
            torque[dev_idx[k]] += tau[i, k]
        _project_mass(M, s, MS, A)
        for a in range(dof):
            t = 0.0
            for r in range(nb):
                t += s[r, a] * torque[r]
            rhs[a] = t
        cholesky_solve(A, rhs, A, rhs, rhs)
        for k in range(dof):
            out[i, k] = rhs[k]


@kernel
def mapped_handle_motion(parent, rotation0, translation0, axis, support, frame_body,
                         frame_translation, q, qd, s, position, velocity):
    """The frame's world position (m) and velocity (m/s) of every arm, ``(n, 3)`` each, at the
    device coordinates ``q``, ``qd`` (``theta = S q``)."""
    nb = s.shape[0]
    theta = np.empty(nb)
    theta_d = np.empty(nb)
    R = np.empty((nb, 3, 3))
    p = np.empty((nb, 3))
    z = np.empty((nb, 3))
    J = np.empty((3, nb))
    scratch = np.empty(24)
    for i in range(q.shape[0]):
        _device_to_tree(s, q, qd, i, theta, theta_d)
        _kinematics(parent, rotation0, translation0, axis, theta, R, p, z, scratch)
        _frame(R, p, z, support, frame_body, frame_translation, True, position[i], J,
               scratch[18:])
        for r in range(3):
            v = 0.0
            for j in range(nb):
                v += J[r, j] * theta_d[j]
            velocity[i, r] = v


def tree_terms(tree: RigidTree, theta: np.ndarray, theta_d: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mass matrix (kg m^2), bias torques (N m), frame position (m) and linear frame Jacobian
    (m/rad) at one state: the kernel's results as new arrays (for tests and one-off use)."""
    nb = tree.parent.shape[0]
    M, bias, position, J = np.empty((nb, nb)), np.empty(nb), np.empty(3), np.empty((3, nb))
    _tree_terms(*tree.arrays, np.asarray(theta, dtype=float), np.asarray(theta_d, dtype=float),
                True, M, bias, position, J, np.empty(scratch_size(nb)))
    return M, bias, position, J


@kernel
def mapped_frame_jacobian(parent, rotation0, translation0, axis, support, frame_body,
                          frame_translation, theta, s, position, jacobian):
    """At the tree coordinates ``theta`` of every trial, ``(n, nb)`` (rad): the frame's world
    position into ``position`` (n, 3; m) and its linear Jacobian in device coordinates,
    ``J(theta) S``, into ``jacobian`` (n, 3, dof; m/rad): what a controller tick takes of
    Pinocchio's ``computeFrameJacobian`` (``LOCAL_WORLD_ALIGNED``, linear rows) times ``S``."""
    n, nb = theta.shape
    dof = s.shape[1]
    R = np.empty((nb, 3, 3))
    p = np.empty((nb, 3))
    z = np.empty((nb, 3))
    J = np.empty((3, nb))
    scratch = np.empty(24)
    for i in range(n):
        _kinematics(parent, rotation0, translation0, axis, theta[i], R, p, z, scratch)
        _frame(R, p, z, support, frame_body, frame_translation, True, position[i], J,
               scratch[18:])
        times(J, s, jacobian[i])


@kernel
def solve_frame_position(parent, rotation0, translation0, axis, support, frame_body,
                         frame_translation, s, target, held, q, iterations, tolerance, jacobian):
    """Move the device joints ``q`` (rad, in place) until the frame is at ``target`` (m), by
    damped least squares (Siciliano et al. 2009, Sect. 3.7; damping 1e-8 m^2): joint ``held``
    stays, and so does every joint whose column of the frame's Jacobian ``J(S q) S`` is zero at
    the start (it cannot move the frame, e.g. the wrist's). At most ``iterations`` steps; stops
    once the error is below ``tolerance`` (m). Returns the frame's remaining distance from
    ``target`` (m) and leaves the Jacobian at the final ``q`` in ``jacobian`` (3, dof; m/rad)."""
    nb, dof = s.shape
    theta = np.empty(nb)
    R = np.empty((nb, 3, 3))
    p = np.empty((nb, 3))
    z = np.empty((nb, 3))
    J = np.empty((3, nb))
    scratch = np.empty(24)
    position = np.empty(3)
    error = np.empty(3)
    A = np.empty((3, 3))
    y = np.empty(3)
    free = np.zeros(dof, dtype=np.bool_)
    distance = np.inf
    for step in range(iterations + 1):
        to_tree(s, q, theta)
        _kinematics(parent, rotation0, translation0, axis, theta, R, p, z, scratch)
        _frame(R, p, z, support, frame_body, frame_translation, True, position, J, scratch[18:])
        times(J, s, jacobian)
        if step == 0:
            for k in range(dof):
                norm = np.sqrt(jacobian[0, k] ** 2 + jacobian[1, k] ** 2 + jacobian[2, k] ** 2)
                free[k] = k != held and norm > 1e-9
        for r in range(3):
            error[r] = target[r] - position[r]
        distance = np.sqrt(error[0] ** 2 + error[1] ** 2 + error[2] ** 2)
        if distance < tolerance or step == iterations:
            break
        # (J_f J_f^T + 1e-8 I) y = error by Cholesky, then q_f += J_f^T y
        for r in range(3):
            for c in range(3):
                t = 0.0
                for k in range(dof):
                    if free[k]:
                        t += jacobian[r, k] * jacobian[c, k]
                A[r, c] = t
            A[r, r] += 1e-8
        cholesky_solve(A, error, A, y, y)
        for k in range(dof):
            if free[k]:
                q[k] += jacobian[0, k] * y[0] + jacobian[1, k] * y[1] + jacobian[2, k] * y[2]
    return distance


@kernel
def follow_frame_path(parent, rotation0, translation0, axis, support, frame_body,
                      frame_translation, s, q, waypoints, held, iterations, converged, reached):
    """Move the frame through ``waypoints`` (m, (n, 3)) with joint ``held`` fixed, each by
    :func:`solve_frame_position` from the last (``q``, rad, in place): the number of waypoints
    reached (within ``reached``, m)."""
    jacobian = np.empty((3, q.shape[0]))
    for k in range(waypoints.shape[0]):
        distance = solve_frame_position(parent, rotation0, translation0, axis, support,
                                        frame_body, frame_translation, s, waypoints[k], held, q,
                                        iterations, converged, jacobian)
        if distance > reached:
            return k
    return waypoints.shape[0]


@kernel
def turn_holding_frame(parent, rotation0, translation0, axis, support, frame_body,
                       frame_translation, s, q, position, held, angles, iterations, converged,
                       reached, postures):
    """Turn joint ``held`` through ``angles`` (rad) with the frame held at ``position`` (m), each
    by :func:`solve_frame_position` from the last (``q``, rad, in place) into ``postures``
    (rad, (n, joints)): the number of angles reached (within ``reached``, m)."""
    jacobian = np.empty((3, q.shape[0]))
    for k in range(angles.shape[0]):
        q[held] = angles[k]
        distance = solve_frame_position(parent, rotation0, translation0, axis, support,
                                        frame_body, frame_translation, s, position, held, q,
                                        iterations, converged, jacobian)
        if distance > reached:
            return k
        for j in range(q.shape[0]):
            postures[k, j] = q[j]
    return angles.shape[0]


@kernel
def mapped_mass_matrices(parent, rotation0, translation0, axis, mass, lever, inertia, armature,
                         gravity, support, frame_body, frame_translation, q, s, out):
    """The mass matrix in device coordinates, ``S^T M(S q) S`` (kg m^2, armature included), of
    every arm at ``q`` ((n, dof), rad) into ``out`` ((n, dof, dof)): Pinocchio's ``crba`` at
    ``theta = S q`` seen through ``S`` (``ArmDevice.mass_matrix``)."""
    nb, dof = s.shape
    theta = np.empty(nb)
    rest = np.zeros(nb)  # (theta_d: the bias torques are not used)
    M = np.empty((nb, nb))
    MS = np.empty((nb, dof))
    bias = np.empty(nb)
    position = np.empty(3)
    J = np.empty((3, nb))
    scratch = np.empty(scratch_size(nb))
    for i in range(q.shape[0]):
        to_tree(s, q[i], theta)
        _tree_terms(parent, rotation0, translation0, axis, mass, lever, inertia, armature,
                    gravity, support, frame_body, frame_translation, theta, rest, False, M, bias,
                    position, J, scratch)
        _project_mass(M, s, MS, out[i])


@kernel
def joint_torque_regressor(parent, rotation0, translation0, axis, gravity, theta, theta_d,
                           theta_dd, out):
    """The joint-torque regressor at ``(theta, theta_d, theta_dd)`` (rad, rad/s, rad/s^2) into
    ``out`` ((nb, 10 nb), N m per parameter unit): ``tau = out @ pi``, with each body's ten
    parameters in Pinocchio's order (``Inertia.toDynamicParameters``: mass, first moments and
    the inertia about the joint's origin, body frame), gravity included, no armature
    (Pinocchio's ``computeJointTorqueRegressor``).

    Forward: each body's world angular velocity ``w``, angular acceleration ``alpha`` and its
    origin's acceleration ``a`` (the base accelerating at ``-g``). Each body's wrench about its
    origin, in its frame, is linear in its parameters (Atkeson, An and Hollerbach 1986):
    ``f = m a + ([alpha]x + [w]x^2) h`` and ``n = -[a]x h + (L(alpha) + [w]x L(w)) I`` (``h``
    the first moments, ``I w = L(w) I`` for the six inertia entries). Joint ``j`` takes
    ``z_j . (n + (p_b - p_j) x f)`` in world axes of every body ``b`` it carries."""
    nb = parent.shape[0]
    R = np.empty((nb, 3, 3))
    p = np.empty((nb, 3))
    z = np.empty((nb, 3))
    w = np.empty((nb, 3))
    alpha = np.empty((nb, 3))
    a = np.empty((nb, 3))
    _kinematics(parent, rotation0, translation0, axis, theta, R, p, z, np.empty(18))
    d = np.empty(3)
    spin = np.empty(3)
    F = np.empty((3, 10))  # the body's force and moment per parameter, body frame
    N = np.empty((3, 10))
    Fw = np.empty((3, 10))
    Nw = np.empty((3, 10))
    wb = np.empty(3)
    ab = np.empty(3)
    lb = np.empty(3)
    Lw = np.empty((3, 6))
    for i in range(nb):
        for c in range(10 * nb):
            out[i, c] = 0.0
    for b in range(nb):
        up = parent[b]
        if up < 0:
            for r in range(3):
                w[b, r] = z[b, r] * theta_d[b]
                alpha[b, r] = z[b, r] * theta_dd[b]
                a[b, r] = -gravity[r]
        else:
            for r in range(3):
                d[r] = p[b, r] - p[up, r]
                spin[r] = z[b, r] * theta_d[b]
            # a_b = a_up + alpha_up x d + w_up x (w_up x d); alpha_b = alpha_up + z qdd + w_up x z qd
            _cross(w[up], d, lb)
            _cross(w[up], lb, ab)
            _cross(alpha[up], d, lb)
            _cross(w[up], spin, wb)
            for r in range(3):
                a[b, r] = a[up, r] + lb[r] + ab[r]
                alpha[b, r] = alpha[up, r] + z[b, r] * theta_dd[b] + wb[r]
                w[b, r] = w[up, r] + spin[r]
        # in the body's frame: w, alpha, a
        for r in range(3):
            wb[r] = R[b, 0, r] * w[b, 0] + R[b, 1, r] * w[b, 1] + R[b, 2, r] * w[b, 2]
            lb[r] = R[b, 0, r] * alpha[b, 0] + R[b, 1, r] * alpha[b, 1] + R[b, 2, r] * alpha[b, 2]
            ab[r] = R[b, 0, r] * a[b, 0] + R[b, 1, r] * a[b, 1] + R[b, 2, r] * a[b, 2]
        for r in range(3):
            for c in range(10):
                F[r, c] = 0.0
                N[r, c] = 0.0
            F[r, 0] = ab[r]
        # ([alpha]x + [w]x^2) and -[a]x on the first moments
        for r in range(3):
            for c in range(3):
                F[r, 1 + c] = wb[r] * wb[c]
            F[r, 1 + r] -= wb[0] * wb[0] + wb[1] * wb[1] + wb[2] * wb[2]
        F[0, 2] -= lb[2]
        F[0, 3] += lb[1]
        F[1, 1] += lb[2]
        F[1, 3] -= lb[0]
        F[2, 1] -= lb[1]
        F[2, 2] += lb[0]
        N[0, 2] += ab[2]
        N[0, 3] -= ab[1]
        N[1, 1] -= ab[2]
        N[1, 3] += ab[0]
        N[2, 1] += ab[1]
        N[2, 2] -= ab[0]
        # L(alpha) + [w]x L(w), columns Ixx, Ixy, Iyy, Ixz, Iyz, Izz
        for r in range(3):
            for c in range(6):
                Lw[r, c] = 0.0
        Lw[0, 0], Lw[0, 1], Lw[0, 3] = wb[0], wb[1], wb[2]
        Lw[1, 1], Lw[1, 2], Lw[1, 4] = wb[0], wb[1], wb[2]
        Lw[2, 3], Lw[2, 4], Lw[2, 5] = wb[0], wb[1], wb[2]
        N[0, 4] += lb[0]
        N[0, 5] += lb[1]
        N[0, 7] += lb[2]
        N[1, 5] += lb[0]
        N[1, 6] += lb[1]
        N[1, 8] += lb[2]
        N[2, 7] += lb[0]
        N[2, 8] += lb[1]
        N[2, 9] += lb[2]
        for c in range(6):
            N[0, 4 + c] += wb[1] * Lw[2, c] - wb[2] * Lw[1, c]
            N[1, 4 + c] += wb[2] * Lw[0, c] - wb[0] * Lw[2, c]
            N[2, 4 + c] += wb[0] * Lw[1, c] - wb[1] * Lw[0, c]
        for r in range(3):
            for c in range(10):
                Fw[r, c] = R[b, r, 0] * F[0, c] + R[b, r, 1] * F[1, c] + R[b, r, 2] * F[2, c]
                Nw[r, c] = R[b, r, 0] * N[0, c] + R[b, r, 1] * N[1, c] + R[b, r, 2] * N[2, c]
        j = b
        while j >= 0:
            for r in range(3):
                d[r] = p[b, r] - p[j, r]
            for c in range(10):
                m0 = Nw[0, c] + d[1] * Fw[2, c] - d[2] * Fw[1, c]
                m1 = Nw[1, c] + d[2] * Fw[0, c] - d[0] * Fw[2, c]
                m2 = Nw[2, c] + d[0] * Fw[1, c] - d[1] * Fw[0, c]
                out[j, 10 * b + c] = z[j, 0] * m0 + z[j, 1] * m1 + z[j, 2] * m2
            j = parent[j]
