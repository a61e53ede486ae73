"""Switched virtual environments and the hybrid-passivity guard (``002_d3fe6f2089448373.txt``).

002's example (its Sect. 3): a 1-DOF display whose device and human form a mass ``m`` with
damping ``b + b'`` (its Eq. 4), a pure-damper virtual coupling ``b*``, and two second-order
virtual environments A and B (its Eq. 5-7: a spring ``K`` in series with a damper ``B2`` driving
a mass ``M`` with damping ``B3``, and a negative feed-through damper ``B1``; states ``x2``, the
spring's force, and ``x3``, the mass's velocity). Each environment alone gives a stable, passive
interaction; switching between them by the state-dependent rule "A when ``x2 x3 >= 0``, else B"
drives the system unstable (its Fig. 4c).

The interconnection is the usual negative feedback: the environment's input is the coupled
velocity ``y_top = x1 + u_top / b*`` and the device's force is ``u_top = -(x2 + B1 y_top)``,
solved for the algebraic loop. Each regime is then a linear autonomous system ``x' = A_i x`` of
the state ``x = (x1, x2, x3)``, integrated exactly between the samples of ``T``; a switch can
happen at a sample.

The **hybrid-passivity guard** (002, Definition 1 and Eq. 10): a switch into regime ``i`` is
carried out only once ``V_i(x) <= V_i(x(t_i)) + int u' y dt``, the regime's storage at its
previous activation ``t_i`` plus the energy supplied at the storage's port since (its first
activation is free). 002 does not name its storage functions (it checks each regime's passivity
with the KYP lemma and prints no storage), so the guard takes one of two readings
(:data:`STORAGES`):

- ``lyapunov`` (the default): the quadratic Lyapunov function of each regime's closed loop,
  ``V_i = x' P_i x`` with ``A_i' P_i + P_i A_i = -I``, on the whole system, which has no input in
  002's example (nothing is supplied). This reading reproduces 002's Fig. 5: the guarded rule is
  stable with every switch carried out after a short delay, requests every 0.04 s miss some
  switches (8 of 74) and every 0.1 s none.
- ``port``: Eq. 10 at the environment's port, 002's Eq. 6-7: the environment's own energy
  ``x2^2 / (2 K_i) + M_i x3^2 / 2`` (its spring and mass) and the work done on it there, the
  coupled velocity times the environment's force ``x2 + B1 y``, integrated exactly over each
  period. The environment with 002's negative ``B1`` is not passive at that port (002 says it
  "lacks passivity"), so this energy is not a storage in the sense of Eq. 9; the guard then holds
  back nearly every switch: the state rule carries out 1 switch in 3 s and misses 30 requests,
  where 002's Fig. 5a switches with a delay; requests every 0.04 s miss 37 of 74 (002's "some
  switches are missed" cannot tell that from 8), every 0.1 s none.

Requests that arrive while one is pending follow a **policy**: ``queue`` (002's (a): each
request waits for the ones before it) or ``skip`` (002's (b): a pending request is dropped,
counted as missed, when a newer one arrives).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from study.errors import StudyError

__all__ = ["Environment002", "ENVIRONMENT_A", "ENVIRONMENT_B", "EXAMPLE_002", "SwitchedRun",
           "SwitchScheduler", "closed_loop", "environment_step", "check_switching", "simulate_switched_environments",
           "GUARDS", "POLICIES", "STORAGES", "regime_storages"]

GUARDS = ("none", "passive_hybrid")
"""What decides when a requested switch is carried out: at once, or 002's Eq. 10."""
POLICIES = ("queue", "skip")
"""What a request arriving while another is pending does (002's (a) and (b))."""
STORAGES = ("lyapunov", "port")
"""The guard's storage functions in 002's example: each regime's Lyapunov function, or the
environment's energy at its port (module docstring)."""


@dataclass(frozen=True)
class Environment002:
    """One of 002's virtual environments (its Fig. 3), SI units."""

    M: float
    K: float
    B1: float
    B2: float
    B3: float


ENVIRONMENT_A = Environment002(M=0.02, K=20.0, B1=-0.11, B2=20.0, B3=0.01)
"""002, Sect. 3.1."""
ENVIRONMENT_B = Environment002(M=0.05, K=50.0, B1=-0.11, B2=100.0, B3=0.05)
"""002, Sect. 3.2."""

EXAMPLE_002 = {"m": 0.01, "b": 12.0, "b_coupling": 12.0, "T": 0.001,
               "initial_state": (0.0, 1.0, 1.0)}
"""002, Sect. 3: device mass (kg), combined human-device damping ``b + b'`` (N s/m), coupling
damping ``b*`` (N s/m), sampling time (s) and the initial state ``(x1, x2, x3)`` of its
Figs. 4 and 5."""


def _port(env: Environment002, b_coupling: float) -> tuple[np.ndarray, np.ndarray]:
    """The coupled velocity ``y_top`` (the environment's input) and the force on the device
    ``u_top = -(x2 + B1 y_top)`` (minus the environment's output), as rows on ``x``."""
    gain = 1.0 / (1.0 + env.B1 / b_coupling)
    y_top = gain * np.array([1.0, -1.0 / b_coupling, 0.0])
    u_top = -(np.array([0.0, 1.0, 0.0]) + env.B1 * y_top)
    return y_top, u_top


def closed_loop(env: Environment002, m: float = EXAMPLE_002["m"], b: float = EXAMPLE_002["b"],
                b_coupling: float = EXAMPLE_002["b_coupling"]) -> np.ndarray:
    """The 3 x 3 matrix of ``x' = A x`` for the display in contact with ``env``."""
    y_top, u_top = _port(env, b_coupling)
    return np.vstack([-(b / m) * np.array([1.0, 0.0, 0.0]) + u_top / m,
                      np.array([0.0, -env.K / env.B2, -env.K]) + env.K * y_top,
                      np.array([0.0, 1.0 / env.M, -env.B3 / env.M])])


def regime_storages(storage: str, period_s: float = EXAMPLE_002["T"]
                    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The guard's storage ``V_i = x' S_i x`` of environments A and B in 002's example, and the
    energy supplied at its port over a period from state ``x``, ``x' W_i x`` (J), under one
    reading of :data:`STORAGES` (module docstring).

    ``W_i = int_0^T e^{A_i' t} Q_i e^{A_i t} dt`` for the port's power ``x' Q_i x``, by Van
    Loan's block exponential; zero for ``lyapunov`` (the example has no input).

    Returns
    -------
    storages, supplies : list of numpy.ndarray
        ``[S_A, S_B]`` and ``[W_A, W_B]``, 3 x 3 on ``x = (x1, x2, x3)``.
    """
    from scipy.linalg import expm, solve_continuous_lyapunov

    _check_storage(storage)
    envs = (ENVIRONMENT_A, ENVIRONMENT_B)
    loops = [closed_loop(env) for env in envs]
    if storage == "lyapunov":
        return ([solve_continuous_lyapunov(a.T, -np.eye(3)) for a in loops],
                [np.zeros((3, 3)) for _ in loops])
    storages, supplies = [], []
    for env, a in zip(envs, loops):
        storages.append(np.diag([0.0, 0.5 / env.K, 0.5 * env.M]))
        y_top, u_top = _port(env, EXAMPLE_002["b_coupling"])
        power = -0.5 * (np.outer(u_top, y_top) + np.outer(y_top, u_top))  # force x velocity
        block = np.zeros((6, 6))
        block[:3, :3], block[:3, 3:], block[3:, 3:] = -a.T, power, a
        m = expm(block * period_s)
        supplies.append(m[3:, 3:].T @ m[:3, 3:])
    return storages, supplies


def environment_step(env: Environment002, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The environment's own states ``z = (x2, x3)`` driven by the coupled velocity ``y``, held
    over a period: ``z(k+1) = F z(k) + g y(k)`` (exact; ``z' = [[-K/B2, -K], [1/M, -B3/M]] z +
    [K, 0] y``, 002's Eq. 6). Returns ``(F, g)``."""
    from scipy.linalg import expm

    big = np.zeros((3, 3))
    big[:2, :2] = [[-env.K / env.B2, -env.K], [1.0 / env.M, -env.B3 / env.M]]
    big[0, 2] = env.K
    m = expm(big * period_s)
    return m[:2, :2], m[:2, 2]


@dataclass(frozen=True)
class SwitchedRun:
    """A simulated run of the switched environments."""

    time_s: np.ndarray
    """Sample times, s."""
    states: np.ndarray
    """``(x1, x2, x3)`` per sample (N x 3)."""
    regime: np.ndarray
    """Active environment per sample: 0 for A, 1 for B."""
    max_norm: float
    """Largest ``|x|`` of the run."""
    switch_delays_s: tuple[float, ...]
    """For each switch carried out: the time from its request to it, s."""
    missed_switches: int
    """Requests never carried out (dropped by ``skip``, or still pending at the end)."""

    def as_dict(self) -> dict:
        """Summary values (not the samples)."""
        return {"max_norm": self.max_norm if math.isfinite(self.max_norm) else None,
                "final_norm": float(np.linalg.norm(self.states[-1])),
                "switches": len(self.switch_delays_s),
                "mean_delay_s": float(np.mean(self.switch_delays_s)) if self.switch_delays_s else 0.0,
                "max_delay_s": float(np.max(self.switch_delays_s)) if self.switch_delays_s else 0.0,
                "missed_switches": self.missed_switches}


def check_switching(guard: str, policy: str, request_period_s: float | None,
                    period_s: float, duration_s: float | None = None,
                    storage: str = STORAGES[0]) -> None:
    """Refuse an unknown guard, policy or storage, or a request period shorter than a sample (or
    longer than ``duration_s`` when given).

    Raises
    ------
    StudyError
        Naming the value and what is allowed.
    """
    if guard not in GUARDS:
        raise StudyError(f"guard must be {' or '.join(GUARDS)}, found {guard!r}")
    if policy not in POLICIES:
        raise StudyError(f"policy must be {' or '.join(POLICIES)}, found {policy!r}")
    _check_storage(storage)
    if request_period_s is not None:
        top = duration_s if duration_s is not None else math.inf
        if not (isinstance(request_period_s, (int, float)) and period_s <= request_period_s <= top):
            raise StudyError(f"request_period_s must be from {period_s} s to the duration, or "
                             f"None for the state-dependent rule, found {request_period_s!r}")


def _check_storage(storage: str) -> None:
    if storage not in STORAGES:
        raise StudyError(f"storage must be {' or '.join(STORAGES)}, found {storage!r}")


class SwitchScheduler:
    """When a switched display changes environment: the requests (002's state-dependent rule, or
    a user asking every ``request_period_s``), the pending ones under a policy, and the guard.

    The guard is 002's hybrid passivity (Definition 1, Eq. 9-10) with multiple storage
    functions ``V_i = x' S_i x``: a switch into regime ``i`` is carried out only once ``V_i(x)``
    is at most its value at ``i``'s previous activation plus the energy supplied to the system
    since then (zero in 002's example, which has no input). A regime's first activation is free.

    Parameters
    ----------
    storages : sequence of two numpy.ndarray
        ``S_A`` and ``S_B`` (square, on the state ``x`` that :meth:`tick` is given).
    guard, policy : str
        See :data:`GUARDS` and :data:`POLICIES`.
    request_period_s : float or None
        None: "A when ``x[i] x[j] >= 0``, else B" (``rule_states = (i, j)``) evaluated each
        sample; a period: the user asks for the other environment than the one asked for last
        every that many seconds.
    period_s : float
        Sampling period, s.
    x0 : numpy.ndarray
        The state at the start: it sets the first regime (by the rule) and that regime's stored
        value.
    rule_states : tuple of int
        The two states whose product the state-dependent rule reads (002: ``x2`` and ``x3``).

    Attributes
    ----------
    current : int
        The active regime, 0 (A) or 1 (B).
    delays_s : list of float
        For each switch carried out, the time from its request to it, s.
    """

    def __init__(self, storages, guard: str, policy: str, request_period_s: float | None,
                 period_s: float, x0, rule_states: tuple[int, int] = (1, 2)) -> None:
        check_switching(guard, policy, request_period_s, period_s)
        self._storage = [np.asarray(m, dtype=float) for m in storages]
        self.guard, self.policy, self.period_s = guard, policy, period_s
        self._rule = rule_states
        self._every = (None if request_period_s is None
                       else max(int(round(request_period_s / period_s)), 1))
        x = np.asarray(x0, dtype=float)
        self.current = 0 if x[rule_states[0]] * x[rule_states[1]] >= 0 else 1
        self._stored: list[float | None] = [None, None]
        self._stored[self.current] = float(x @ self._storage[self.current] @ x)
        self._supplied = 0.0  # energy supplied since the start, J
        self._supplied_at = [0.0, 0.0]  # ... at each regime's last activation
        self._pending: list[tuple[int, float]] = []  # (regime asked for, time of the request)
        self._asked = self.current
        self._dropped = 0
        self.delays_s: list[float] = []

    @property
    def missed_switches(self) -> int:
        """Requests not carried out: dropped by ``skip``, or still pending."""
        return self._dropped + len(self._pending)

    @property
    def pending_since_s(self) -> float | None:
        """When the oldest request still pending was made, s (None: none pends)."""
        return self._pending[0][1] if self._pending else None

    def tick(self, k: int, x: np.ndarray, supplied_j: float = 0.0) -> int:
        """Take sample ``k`` with state ``x`` and the energy supplied to the system over the last
        period (J): make this sample's request, carry out what the guard allows, and return
        the regime for the period to come."""
        t = k * self.period_s
        self._supplied += supplied_j
        request = None
        if self._every is None:
            wanted = 0 if x[self._rule[0]] * x[self._rule[1]] >= 0 else 1
            last = self._pending[-1][0] if self._pending else self.current
            if wanted != last:
                request = wanted
        elif k > 0 and k % self._every == 0:
            self._asked = 1 - self._asked
            request = self._asked
        if request is not None:
            if self.policy == "skip" and self._pending:
                self._dropped += len(self._pending)
                self._pending = []
            self._pending.append((request, t))
        while self._pending:
            target, since = self._pending[0]
            if target == self.current:  # asked for what is active: nothing to do
                self._pending.pop(0)
                continue
            storage = float(x @ self._storage[target] @ x)
            stored = self._stored[target]
            allowed = (math.inf if stored is None
                       else stored + self._supplied - self._supplied_at[target])
            if self.guard == "passive_hybrid" and storage > allowed:
                break  # Eq. 10 does not hold yet: wait
            self.current = target
            self._stored[target] = storage
            self._supplied_at[target] = self._supplied
            self.delays_s.append(t - since)
            self._pending.pop(0)
        return self.current


def simulate_switched_environments(guard: Literal["none", "passive_hybrid"] = "none",
                                   policy: Literal["queue", "skip"] = "skip",
                                   request_period_s: float | None = None,
                                   duration_s: float = 3.0,
                                   storage: Literal["lyapunov", "port"] = "lyapunov"
                                   ) -> SwitchedRun:
    """002's example of switching between environments A and B (module docstring).

    Parameters
    ----------
    guard : {"none", "passive_hybrid"}
        Switch at once, or only when Eq. 10 of 002 holds.
    policy : {"queue", "skip"}
        What a request arriving while another is pending does.
    request_period_s : float or None
        None: the state-dependent rule (A when ``x2 x3 >= 0``, else B), evaluated every sample;
        a number: the user asks every that many seconds to switch to the environment other than
        the one asked for last (A, then B, then A, ...), starting in A.
    duration_s : float
        Simulated time, s (at most 600).
    storage : {"lyapunov", "port"}
        The guard's storage functions (:data:`STORAGES`, module docstring); 002 names none.

    Raises
    ------
    StudyError
        On an unknown guard, policy or storage, or a period or duration out of range.
    """
    from scipy.linalg import expm

    T = EXAMPLE_002["T"]
    if not (isinstance(duration_s, (int, float)) and T <= duration_s <= 600):
        raise StudyError(f"duration_s must be from {T} to 600 s, found {duration_s!r}")
    check_switching(guard, policy, request_period_s, T, duration_s, storage)
    A = [closed_loop(ENVIRONMENT_A), closed_loop(ENVIRONMENT_B)]
    step = [expm(a * T) for a in A]
    n = int(round(duration_s / T))
    x = np.array(EXAMPLE_002["initial_state"], dtype=float)
    storages, supplies = regime_storages(storage, T)
    scheduler = SwitchScheduler(storages, guard, policy, request_period_s, T, x)
    states = np.empty((n, 3))
    regime = np.empty(n, dtype=int)
    supplied = 0.0  # at the storage's port over the last period, J
    for k in range(n):
        current = scheduler.tick(k, x, supplied)
        states[k], regime[k] = x, current
        supplied = float(x @ supplies[current] @ x)
        x = step[current] @ x
        if not np.all(np.isfinite(x)):
            states, regime = states[:k + 1], regime[:k + 1]
            break
    norms = np.linalg.norm(states, axis=1)
    return SwitchedRun(np.arange(len(states)) * T, states, regime,
                       float(np.max(norms)) if np.all(np.isfinite(norms)) else math.inf,
                       tuple(scheduler.delays_s), scheduler.missed_switches)
