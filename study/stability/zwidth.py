"""Z-width: the walls ``(K, B)`` a device renders stably, simulated and computed.

A device axis (the 1-DOF device, an arm's joint, or an arm's handle along one direction, see
:mod:`study.devices.axes`) is a linear plant ``m x'' + b x' = u`` (plus the hand's impedance when
it holds the handle), integrated exactly over each sample with the command held (zero-order
hold, as :func:`study.devices.one_dof.discretise` does for the 1-DOF device). The controller
renders the one-sided wall of 000's Eq. 1 at ``x = 0`` from the encoder's quantised position:
the force ``-(K d + B (d_k - d_{k-1}) / T)`` on a penetration ``d > 0``, pushing only, saturated
at the axis's force limit.

The collision of every ``(K, B)`` point of a grid is simulated at once (the plant is the same for
all; only the wall differs): the axis arrives at the surface at ``approach_speed`` and is pressed
into it by a constant ``push``. Each collision is judged stable, marginal or unstable by
:mod:`study.stability.verdict` on the scale of the encoder's quantisation noise (one encoder
along the axis: its count over sqrt(12)): stable when it settles into that noise or clearly
decays, unstable when it diverges, bounces off or keeps an oscillation well above the
quantisation, marginal when it sustains an oscillation at the quantisation's scale. A point
within a few percent of the stability limit decays too slowly to be told from a limit cycle in
the run, so the simulated boundary lies up to that much below the exact one. ``K_max(B)`` is the
largest stiffness of the grid judged stable below the first unstable one; marginal points are
reported apart (:attr:`ZWidth.marginal`).

Beside the simulation: :func:`~study.stability.passivity.max_passive_stiffness` (Colgate's bound
``2 (b - |B|) / T``, which guarantees passivity against any passive hand) and
:func:`stability_boundary`, the exact stability limit of the same loop without quantisation or
saturation (the spectral radius of its closed-loop matrix). The device alone is stable beyond the
passivity bound, and more so with virtual damping: for ``m / b >> T`` its limit is close to
``2 (b + B) / T`` at small B, so a simulated boundary follows :func:`stability_boundary`, and
meets Colgate's bound only at ``B = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from study.errors import StudyError
from study.stability.passivity import check_period
from study.stability.verdict import (MARGINAL, STABLE, SUSTAINED, VERDICTS, classify,
                                     quantisation_noise, zwidth_limit)

__all__ = ["Axis", "ArmAxis", "ZWidth", "high_frequency_damping", "simulate_zwidth",
           "stability_boundary", "parse_range"]


@dataclass(frozen=True)
class Axis:
    """One axis of a device as a linear 1-DOF plant, in its own unit (m or rad).

    Attributes
    ----------
    name : str
        What it is (``one_dof``, ``redundant_7dof joint4``, ...).
    inertia : float
        Moving mass, kg, or inertia, kg m^2 (hand included when it holds the handle).
    damping : float
        Physical damping, N s/m or N m s/rad (hand included).
    stiffness : float
        Stiffness about the start position, N/m or N m/rad (the hand's; 0 with the hand off).
    encoder_resolution : float
        Position per encoder count.
    force_limit : float
        Largest motor force, N, or torque, N m.
    unit : str
        ``m`` or ``rad``.
    """

    name: str
    inertia: float
    damping: float
    stiffness: float
    encoder_resolution: float
    force_limit: float
    unit: str = "m"
    delay_samples: int = 0
    """Controller periods between the encoder reading and the force computed from it reaching
    the amplifier (the device's ``command_delay_samples``)."""
    amplifier_s: float = 0.0
    """Time constant of the amplifier's first-order lag, s (0: none)."""

    @property
    def force_unit(self) -> str:
        """``N`` for a linear axis, ``N m`` for a joint."""
        return "N" if self.unit == "m" else "N m"

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Continuous ``(A, b, c)`` of state ``(x, v)``: ``s' = A s + b u``, position ``c . s``."""
        m = self.inertia
        return (np.array([[0.0, 1.0], [-self.stiffness / m, -self.damping / m]]),
                np.array([0.0, 1.0 / m]), np.array([1.0, 0.0]))


@dataclass(frozen=True)
class ArmAxis:
    """An arm at a posture, linearised, seen through one direction ``n`` of its handle: the
    free joints' dynamics ``M q'' + Bq q' + Kq q = lever u``, driven by a force ``u`` along
    ``n`` and read as the handle's displacement ``lever . q`` along it (``lever_i = n . J_i``).

    The joints not listed as free (a redundant joint held by its posture loop, a wrist that
    does not move the handle) are held. Same attributes as :class:`Axis` where they make sense
    (``inertia`` and ``damping`` are the effective values along ``n``, for the tables and
    Colgate's bound).
    """

    name: str
    mass_matrix: np.ndarray
    """Free joints' inertia at the posture, kg m^2 (n x n)."""
    damping_matrix: np.ndarray
    """Free joints' damping, N m s/rad (n x n)."""
    stiffness_matrix: np.ndarray
    """Free joints' stiffness (the hand's and the joints' springs), N m/rad (n x n)."""
    lever: np.ndarray
    """``n . J_i`` of each free joint, m/rad."""
    encoder_resolution: float
    """Handle travel along ``n`` of one count of the coarsest free joint, m."""
    force_limit: float
    """Largest force along ``n`` every free joint can give, N."""
    unit: str = "m"
    force_unit: str = "N"
    delay_samples: int = 0
    """As :attr:`Axis.delay_samples`."""
    amplifier_s: float = 0.0
    """As :attr:`Axis.amplifier_s` (every joint's amplifier alike)."""

    @property
    def inertia(self) -> float:
        """Operational mass along ``n``, ``1 / (lever' M^-1 lever)``, kg."""
        return 1.0 / float(self.lever @ np.linalg.solve(self.mass_matrix, self.lever))

    @property
    def damping(self) -> float:
        """Damping along ``n`` at high frequency, where inertia splits a handle motion between
        the joints: ``lever' M^-1 Bq M^-1 lever / (lever' M^-1 lever)^2``, N s/m. It is the
        damping that sets the sampled loop's limit (Colgate's ``2 b / T`` with it matches
        :func:`stability_boundary` for ``m / b >> T``)."""
        return high_frequency_damping(self.mass_matrix, self.damping_matrix, self.lever)

    @property
    def stiffness(self) -> float:
        """0 unless the hand or a joint spring holds the handle (then the matrix is used)."""
        return float(np.max(np.abs(self.stiffness_matrix))) if self.stiffness_matrix.size else 0.0

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Continuous ``(A, b, c)`` of state ``(q, q')`` of the free joints."""
        n = len(self.lever)
        Minv = np.linalg.inv(self.mass_matrix)
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-Minv @ self.stiffness_matrix, -Minv @ self.damping_matrix]])
        return A, np.concatenate([np.zeros(n), Minv @ self.lever]), np.concatenate(
            [self.lever, np.zeros(n)])


@dataclass(frozen=True)
class ZWidth:
    """A simulated Z-width."""

    axis: Axis
    period_s: float
    K: np.ndarray
    """Wall stiffnesses of the grid, ascending, N/m (N m/rad)."""
    B: np.ndarray
    """Wall dampings of the grid, ascending, N s/m (N m s/rad)."""
    verdict: np.ndarray
    """``verdict[i, j]``: the verdict code (:mod:`study.stability.verdict`) on the wall
    ``(K[j], B[i])``."""
    K_max: np.ndarray
    """Per B: the largest K of the grid judged stable below the first unstable one (NaN if none
    is)."""
    bound: np.ndarray
    """Per B: Colgate's passivity bound ``2 (b - |B|) / T`` (at least 0)."""
    boundary: np.ndarray
    """Per B: the exact stability limit of the linear loop (:func:`stability_boundary`)."""
    noise: float = math.nan
    """The encoder's quantisation noise along the axis, ``sigma_q``, m (rad)."""

    @property
    def stable(self) -> np.ndarray:
        """``stable[i, j]``: the wall ``(K[j], B[i])`` settled or decayed."""
        return self.verdict == STABLE

    @property
    def marginal(self) -> np.ndarray:
        """``marginal[i, j]``: the wall ``(K[j], B[i])`` kept an oscillation at the
        quantisation's scale, judged neither way."""
        return self.verdict == MARGINAL

    @property
    def K_marginal(self) -> list[list[float]]:
        """Per B: the stiffnesses judged marginal."""
        return [self.K[row].tolist() for row in self.marginal]

    def as_dict(self) -> dict:
        """``{"B": [...], "K_max": [...], "K_marginal": [[...]], "bound": [...], ...}``: none
        stable (NaN) as None, a limit beyond the scan (infinite) as ``"inf"``; ``verdict`` per B
        and K as ``"stable"``, ``"marginal"`` or ``"unstable"``."""
        def listed(a: np.ndarray) -> list:
            return [float(v) if math.isfinite(v) else ("inf" if v > 0 else None)
                    for v in np.asarray(a, float)]
        return {"axis": self.axis.name, "unit": self.axis.unit, "period_s": self.period_s,
                "noise_rms": self.noise, "B": listed(self.B), "K_max": listed(self.K_max),
                "K_marginal": self.K_marginal, "bound": listed(self.bound),
                "boundary": listed(self.boundary), "K": listed(self.K),
                "verdict": [[VERDICTS[v] for v in row] for row in self.verdict.tolist()]}


def high_frequency_damping(mass_matrix: np.ndarray, damping_matrix: np.ndarray,
                           lever: np.ndarray) -> float:
    """The damping along a handle direction of joints with inertia ``M`` and damping ``Bq`` at
    high frequency: ``l' M^-1 Bq M^-1 l / (l' M^-1 l)^2`` with ``l_i = n . J_i`` (N s/m)."""
    w = np.linalg.solve(mass_matrix, lever)
    mobility = float(lever @ w)
    return float(w @ damping_matrix @ w) / mobility**2


def parse_range(text: str, name: str) -> np.ndarray:
    """``a:b:n`` -> n values from a to b (``a`` alone: one value)."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            values = np.array([float(parts[0])])
        elif len(parts) == 3:
            n = int(parts[2])
            if not 1 <= n <= 2000:
                raise StudyError(f"--{name} {text}: the number of points must be from 1 to 2000")
            values = np.linspace(float(parts[0]), float(parts[1]), n)
        else:
            raise ValueError
    except ValueError:
        raise StudyError(f"--{name} {text}: expected a:b:n (from a to b in n points) or one "
                         "number") from None
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise StudyError(f"--{name} {text}: values must be finite and >= 0")
    return values


def _discrete(axis, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation ``(A_d, b_d, c, b_direct)`` of the axis's linear
    plant and, with an amplifier lag, of the plant driven through it (the lag's output appended
    to the state: ``u_m' = (u - u_m) / tau``): ``b_d`` takes the motor's command, ``b_direct`` a
    force on the plant itself (a hand's push)."""
    from scipy.linalg import expm

    A, b, c = axis.state_space()
    n = len(b)
    if axis.amplifier_s == 0.0:  # the push and the motor act alike
        augmented = np.zeros((n + 1, n + 1))
        augmented[:n, :n], augmented[:n, n] = A * T, b * T
        E = expm(augmented)
        return E[:n, :n], E[:n, n], c, E[:n, n]
    augmented = np.zeros((n + 3, n + 3))  # plant, lag output; command, push
    augmented[:n, :n], augmented[:n, n], augmented[n, n] = A * T, b * T, -T / axis.amplifier_s
    augmented[n, n + 1], augmented[:n, n + 2] = T / axis.amplifier_s, b * T
    E = expm(augmented)
    return E[:n + 1, :n + 1], E[:n + 1, n + 1], np.concatenate([c, [0.0]]), E[:n + 1, n + 2]


def _check_axis(axis: Axis) -> None:
    for name in ("inertia", "encoder_resolution", "force_limit"):
        v = getattr(axis, name)
        if not (math.isfinite(v) and v > 0):
            raise StudyError(f"{axis.name}: {name} must be a finite number > 0, found {v!r}")
    for name in ("damping", "stiffness", "amplifier_s"):
        v = getattr(axis, name)
        if not (math.isfinite(v) and v >= 0):
            raise StudyError(f"{axis.name}: {name} must be a finite number >= 0, found {v!r}")
    d = axis.delay_samples
    if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= 100:
        raise StudyError(f"{axis.name}: delay_samples must be a whole number from 0 to 100, "
                         f"found {d!r}")


def stability_boundary(axis: Axis, T: float, B: np.ndarray, K_high: float | None = None,
                       ) -> np.ndarray:
    """The largest K for which the sampled loop of ``axis`` and the wall ``(K, B)`` is stable,
    per B, without quantisation or saturation (the wall held in contact: linear).

    The loop's state ``(x, v, x_{k-1})`` (with an amplifier lag its output, with a delay of
    ``d`` samples the ``d`` commands on their way) advances by a square matrix; K is stable while
    its spectral radius is below 1. The limit is found by a log-spaced scan and bisection (NaN
    when no K > 0 is stable, e.g. a damping B beyond what the sample rate resolves).
    """
    T = check_period(T)
    _check_axis(axis)
    Ad, bd, c, _ = _discrete(axis, T)
    s, d = len(bd), axis.delay_samples
    A = np.zeros((s + 1 + d, s + 1 + d))  # state (plant, position one sample before, commands)
    A[:s, :s], A[s, :s] = Ad, c
    u = np.zeros(s + 1 + d)  # where the command computed now enters
    if d:
        A[:s, s + d] = bd  # the oldest command drives the plant
        A[s + 2:, s + 1:s + d] = np.eye(d - 1)  # the others move up the queue
        u[s + 1] = 1.0
    else:
        u[:s] = bd
    top = K_high or 100.0 * (2.0 * (axis.damping + np.max(B)) / T + axis.inertia / T**2)

    output = np.concatenate([c, np.zeros(1 + d)])

    def radius(K: float, b: float) -> float:
        """Spectral radius, less the modes the wall neither sees nor moves: an arm's free
        motion along the surface (eigenvalue 1, eigenvector of no displacement along n)."""
        gain = np.concatenate([-(K + b / T) * c, [b / T], np.zeros(d)])
        values, vectors = np.linalg.eig(A + np.outer(u, gain))
        drift = (np.abs(values - 1.0) < 1e-9) & (
            np.abs(output @ vectors) < 1e-8 * np.linalg.norm(vectors, axis=0))
        kept = np.abs(values[~drift])
        return float(np.max(kept)) if kept.size else 0.0

    out = np.full(len(B), np.nan)
    scan = np.geomspace(top * 1e-9, top, 400)
    for i, b in enumerate(np.asarray(B, float)):
        r = np.array([radius(K, b) for K in scan])
        stable = r < 1.0
        if not stable.any():
            continue
        first = int(np.argmax(stable))
        after = np.flatnonzero(~stable[first:])
        if after.size == 0:
            out[i] = np.inf
            continue
        lo, hi = scan[first + after[0] - 1], scan[first + after[0]]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if radius(mid, b) < 1.0 else (lo, mid)
        out[i] = lo
    return out


def simulate_zwidth(axis: Axis, T: float, K: np.ndarray, B: np.ndarray, *,
                    duration_s: float = 4.0, approach_speed: float | None = None,
                    push: float | None = None, exact: bool = True) -> ZWidth:
    """Simulate a wall collision at every ``(K, B)`` of a grid (see the module docstring).

    Parameters
    ----------
    axis : Axis
        The device axis.
    T : float
        Controller period, s.
    K, B : array_like
        Wall stiffnesses and dampings of the grid (at least one each, finite, >= 0).
    duration_s : float
        Simulated time of each collision, s (0.1 to 600).
    approach_speed : float, optional
        Speed at which the axis reaches the wall, m/s or rad/s; default: 200 encoder counts per
        second, at least 0.01 of the unit.
    push : float, optional
        Constant force pressing the axis into the wall, N or N m; default: a tenth of the force
        limit (a push near the limit leaves the saturated wall too little force to hold the
        axis, and the collision is then no test of the wall's K and B).
    exact : bool
        Also compute :func:`stability_boundary` (else ``boundary`` is NaN).
    """
    T = check_period(T)
    _check_axis(axis)
    K = np.atleast_1d(np.asarray(K, dtype=float))
    B = np.atleast_1d(np.asarray(B, dtype=float))
    if K.size == 0 or B.size == 0:
        raise StudyError("the K-B grid is empty: give at least one K and one B")
    if K.ndim != 1 or B.ndim != 1 or not (np.all(np.isfinite(K)) and np.all(np.isfinite(B))):
        raise StudyError("K and B must be finite values")
    if np.any(K < 0) or np.any(B < 0):
        raise StudyError("K and B must be >= 0")
    if not 0.1 <= duration_s <= 600:
        raise StudyError(f"duration must be from 0.1 to 600 s, found {duration_s}")
    steps = int(round(duration_s / T))
    if steps < 40:
        raise StudyError(f"a {duration_s} s run at T = {T} s is {steps} samples: a collision "
                         "needs at least 40 (a longer run or a shorter period)")
    K, B = np.unique(K), np.unique(B)  # ascending: K_max is the last stable K before the first unstable
    if steps * K.size * B.size > 5e9:
        raise StudyError(f"{K.size} x {B.size} walls over {steps} samples is too much work "
                         "(at most 5e9 wall-samples): use a coarser grid or a shorter run")
    res = axis.encoder_resolution
    noise = quantisation_noise([res])  # one encoder along the axis
    speed = approach_speed if approach_speed is not None else max(200.0 * res, 0.01)
    force = push if push is not None else 0.1 * axis.force_limit
    Ad, bd, c, pushed = _discrete(axis, T)
    KK, BB = np.meshgrid(K, B)  # shape (B, K)
    # start at the surface, moving in at `speed`: the state with position 0 and c . s' = speed
    # (the plant's (position, velocity) halves; an amplifier's output, last, at rest)
    half = len(axis.state_space()[1]) // 2
    start = np.zeros(len(bd))
    start[half:2 * half] = speed * c[:half] / float(c[:half] @ c[:half])
    S = np.broadcast_to(start, (*KK.shape, len(bd))).copy()
    waiting = [np.zeros(KK.shape) for _ in range(axis.delay_samples)]  # commands on their way
    ideal = not waiting and axis.amplifier_s == 0.0
    x = np.zeros(KK.shape)
    previous = np.zeros(KK.shape)  # measured penetration one sample before (the surface)
    quarter = max(steps // 4, 1)
    # motion about its mean in the second and the last quarter: sums of x and x^2 (RMS)
    sums = {w: (np.zeros(KK.shape), np.zeros(KK.shape)) for w in ("early", "late")}
    blown = np.zeros(KK.shape, dtype=bool)
    left = np.zeros(KK.shape, dtype=bool)  # bounced out of contact in the last quarter
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            measured = np.round(x / res) * res
            depth = np.maximum(measured, 0.0)
            wall = -(KK * depth + BB * (depth - np.maximum(previous, 0.0)) / T)
            wall = np.where(measured > 0.0, np.minimum(wall, 0.0), 0.0)
            u = np.clip(wall, -axis.force_limit, axis.force_limit)
            if ideal:
                S = S @ Ad.T + (u + force)[..., None] * bd
            else:
                if waiting:
                    waiting.append(u)
                    u = waiting.pop(0)
                S = S @ Ad.T + u[..., None] * bd + force * pushed
            x = S @ c
            previous = measured
            window = ("late" if k >= steps - quarter else
                      "early" if quarter <= k < 2 * quarter else None)
            if window is not None:
                total, squares = sums[window]
                total += x
                squares += x * x
                if window == "late":
                    left |= measured < -SUSTAINED * noise
            if k % 256 == 0:
                bad = ~np.isfinite(x)
                if bad.any():
                    blown |= bad
                    x, S = np.where(bad, 0.0, x), np.where(bad[..., None], 0.0, S)
    with np.errstate(invalid="ignore"):
        early, late = (np.sqrt(np.maximum(q / quarter - (t / quarter) ** 2, 0.0))
                       for t, q in (sums["early"], sums["late"]))
    verdict = classify(late, early, noise, blown, left)
    K_max = np.array([zwidth_limit(K, row) for row in verdict])
    bound = np.maximum(0.0, 2.0 * (axis.damping - np.abs(B)) / T)  # Colgate, at least 0
    boundary = stability_boundary(axis, T, B) if exact else np.full(B.size, np.nan)
    return ZWidth(axis, T, K, B, verdict, K_max, bound, boundary, noise)
