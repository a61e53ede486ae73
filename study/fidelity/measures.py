"""The measures that recompute the ledger's simulated values, by name.

A measure is ``f(context, **args) -> bool | float``: the value the platform gives for one
published number (:class:`~study.fidelity.ledger.Entry` names it and its arguments). Measures
of a study read its shipped protocol's run (:class:`~study.fidelity.runs.ShippedRuns`); the
context keeps what several measures share (a run's report) so that each is computed once.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any, Callable

import numpy as np

from study.devices.axes import arm_joint_axis, arm_joint_limits
from study.fidelity.runs import ShippedRuns
from study.stability import EXAMPLE_000 as E
from study.stability import (admittance_error, coupling_margin, integrator_floor,
                             no_force_error, passivity_margin, simulate_switched_environments,
                             velocity_admittance_error, wall_impedance)
from study.stability.zwidth import parse_range, simulate_zwidth
from study.studies.transparency.sensitivity import offline_map

__all__ = ["MEASURES", "Context", "measure"]

Measure = Callable[..., "bool | float"]

MEASURES: dict[str, Measure] = {}
"""Every measure, by name."""


def measure(name: str) -> Callable[[Measure], Measure]:
    """Register a measure under ``name``."""
    def register(function: Measure) -> Measure:
        if name in MEASURES:
            raise ValueError(f"a measure {name!r} is registered twice")
        MEASURES[name] = function
        return function
    return register


class Context:
    """What the measures of one ledger share: the shipped runs and what is read from them."""

    def __init__(self, runs: ShippedRuns) -> None:
        self.runs = runs

    @cached_property
    def friction_report(self) -> Any:
        from study.studies.friction_compensation.report import build_report

        return build_report(self.runs.folder("friction_compensation"))

    @cached_property
    def posture_rows(self) -> list[dict[str, Any]]:
        from study.studies.optimal_posture.report import zwidth_rows

        return zwidth_rows(self.runs.folder("optimal_posture"))

    @cached_property
    def posture_protocol(self) -> Any:
        """The shipped optimal-posture protocol (for single collisions beside its grid)."""
        from study.protocol import load_protocol

        return load_protocol(self.runs.protocols / "optimal_posture.yaml")

    @cached_property
    def offline_map(self) -> Any:
        """001's offline bandwidth of the transparency run's reference condition over the
        default grid (:func:`study.studies.transparency.sensitivity.offline_map`)."""
        return offline_map(self.runs.folder("transparency"))

    @cached_property
    def bandwidths(self) -> dict[str, dict[str, Any]]:
        from study.studies.transparency.report import bandwidth_rows

        rows, _ = bandwidth_rows(self.runs.folder("transparency"))
        return {row["condition"]: row for row in rows}


# -- 000: virtual coupling -----------------------------------------------------------------------

@measure("wall_passive_000")
def wall_passive_000(context: Context) -> bool:
    """Whether 000's bare wall (K, B of Example 1) is passive by Colgate's condition."""
    return passivity_margin(E.b, E.T, wall_impedance(E.K, E.B, E.T)) > 0.0


@measure("coupling_meets_eq12_000")
def coupling_meets_eq12_000(context: Context) -> bool:
    """Whether 000's published third-order C(z) meets its Eq. 12 (margin above zero)."""
    return coupling_margin(E.num, E.den, E.T, E.b) > 0.0


@measure("published_coupling_gamma_000")
def published_coupling_gamma_000(context: Context) -> float:
    """The weighted admittance error of 000's published C(z) under the platform's reading of
    Eq. 9-11 (:func:`~study.stability.admittance_error`), N/m."""
    return admittance_error(E.num, E.den, E.K, E.B, E.T)


@measure("velocity_coupling_gamma_000")
def velocity_coupling_gamma_000(context: Context) -> float:
    """The weighted error of 000's published C(z) under the velocity reading of Eq. 8-11, the
    wall's pole moved in by 000's epsilon (:func:`~study.stability.velocity_admittance_error`),
    N/m (N s/m)."""
    return velocity_admittance_error(E.num, E.den, E.K, E.B, E.T)


@measure("integrator_floor_000")
def integrator_floor_000(context: Context, any_denominator: int = 0) -> float:
    """The least error any coupling with Remark 1's integrator can have under the platform's
    reading of Eq. 9-11 (:func:`~study.stability.integrator_floor`), N/m."""
    return integrator_floor(E.K, any_denominator=any_denominator)


@measure("no_force_gamma_000")
def no_force_gamma_000(context: Context) -> float:
    """The same error for a coupling that renders no force at all
    (:func:`~study.stability.no_force_error`), N/m."""
    return no_force_error(E.K, E.B, E.T)


# -- 001: transparency ---------------------------------------------------------------------------

@measure("bandwidth_001")
def bandwidth_001(context: Context, condition: str, evaluation: str = "closed_loop") -> float:
    """Mean bandwidth of a condition of the transparency run, Hz: in closed loop, or 001's
    offline evaluation of the recordings (``offline``)."""
    row = context.bandwidths[condition]
    return float(row["bandwidth_hz" if evaluation == "closed_loop" else "offline_bandwidth_hz"])


@measure("offline_span_001")
def offline_span_001(context: Context, evaluation: str, end: str) -> float:
    """The ``lowest`` or ``highest`` of 001's offline bandwidths of the uncompensated recordings
    over the default grid, Eq. 12-13 as printed (``printed``: gain, lag and filter) or the batch
    least squares (``batch``: filter), Hz."""
    low, high = context.offline_map.span(evaluation)
    return low if end == "lowest" else high


# -- 002: switched environments ------------------------------------------------------------------

@measure("switching_bounded_002")
def switching_bounded_002(context: Context, guard: str, policy: str = "skip",
                          request_period_s: float | None = None, limit: float = 100.0,
                          storage: str = "lyapunov") -> bool:
    """Whether 002's example stays below ``limit`` in ``|x|`` over its 3 s (it starts at
    ``|x| = 1.41``), with the guard's ``storage`` (:data:`study.stability.switching.STORAGES`)."""
    run = simulate_switched_environments(guard, policy, request_period_s, storage=storage)
    return bool(math.isfinite(run.max_norm) and run.max_norm < limit)


@measure("missed_switches_002")
def missed_switches_002(context: Context, guard: str, policy: str,
                        request_period_s: float | None, storage: str = "lyapunov") -> float:
    """Switch requests 002's example never carries out over its 3 s (``request_period_s``
    None: the state-dependent rule's requests)."""
    return float(simulate_switched_environments(guard, policy, request_period_s,
                                                storage=storage).missed_switches)


# -- 003: joint limits and the redundant arm -----------------------------------------------------

@measure("joint_limit_003")
def joint_limit_003(context: Context, joint: str) -> float:
    """The exact stiffness limit at B = 0 of a joint of ``redundant_7dof`` at home at 1 kHz,
    the others held, with the arm's actuators (:func:`~study.devices.axes.arm_joint_limits`),
    N m/rad."""
    from study.protocol.device_alone import load_device_alone

    device, period, folder = load_device_alone("redundant_7dof", [])
    limits = arm_joint_limits(device, period, folder)
    return float(limits["limits"][limits["joints"].index(joint)])


@measure("elbow_zwidth_003")
def elbow_zwidth_003(context: Context) -> float:
    """Simulated K_max at B = 0 of ``redundant_7dof``'s elbow as a 1-DOF joint at home (the
    others held, with the arm's actuators, 1 kHz) on a 0.5 N m/rad grid, N m/rad."""
    from study.protocol.device_alone import load_device_alone

    device, period, folder = load_device_alone("redundant_7dof", [])
    result = simulate_zwidth(arm_joint_axis(device, "joint4", None, folder), period,
                             parse_range("0.5:20:40", "K"), np.array([0.0]), exact=False)
    return float(result.K_max[0])


def _posture_k_max(context: Context, region: str, posture: str, B: float) -> float:
    """The run's stable K_max of ``(region, posture, B)``, N/m: 0 where no stiffness of the grid
    was stable (the report's NaN, "none stable", lies below any stable one)."""
    for row in context.posture_rows:
        if row["region"] == region and row["posture"] == posture and row["B"] == B:
            k_max = float(row["K_max"])
            return 0.0 if math.isnan(k_max) else k_max
    raise KeyError(f"no Z-width row of region {region}, posture {posture}, B {B}")


@measure("optimal_beats_fixed_003")
def optimal_beats_fixed_003(context: Context, region: str, B: float = 0.0) -> bool:
    """Whether the optimal posture's stable K_max exceeds the fixed posture's in a region of
    the optimal-posture run (grid of the shipped protocol)."""
    return _posture_k_max(context, region, "optimal", B) > _posture_k_max(context, region,
                                                                          "fixed", B)


@measure("largest_stable_k_003")
def largest_stable_k_003(context: Context, posture: str) -> float:
    """The largest stable K_max of a posture over the run's regions and dampings, N/m."""
    values = [float(r["K_max"]) for r in context.posture_rows if r["posture"] == posture]
    return max(v for v in values if math.isfinite(v))


@measure("collision_unstable_003")
def collision_unstable_003(context: Context, region: str, posture: str, K: float,
                           B: float) -> bool:
    """Whether one collision of the shipped optimal-posture protocol's arm with the sphere
    (``K`` N/m, ``B`` N s/m) in ``region`` with ``posture`` is judged unstable
    (:func:`~study.stability.verdict.collision_verdict`; marginal counts as not unstable)."""
    from study.run.session import draw_participant

    protocol = context.posture_protocol
    condition = next(c for c in protocol.conditions
                     if c.level("region") == region and c.level("posture") == posture)
    params = protocol.trial_params(condition)
    params = params.model_copy(update={"environment": params.environment.model_copy(
        update={"stiffness": float(K), "damping": float(B)})})
    record = protocol.task.simulator()(params, draw_participant(protocol, 0),
                                       np.random.default_rng(0))
    return bool(record.measures["unstable_contact"] > 0.0)


# -- 004: the friction study ---------------------------------------------------------------------

@measure("table2_004")
def table2_004(context: Context, component: str, axis: str, window: str = "movement") -> float:
    """A cell of Table 2 (condition C8) of the friction run, N: the mean over trials of the
    mean ``|F_HI - component|`` in the window."""
    report = context.friction_report
    table = report.table2_movement if window == "movement" else report.table2
    return float(table.loc[component, (axis, "simulated")])


@measure("table3_p_004")
def table3_p_004(context: Context, dv: str, effect: str) -> float:
    """The p value of an effect of Table 3 in the friction run's repeated-measures ANOVA."""
    return float(context.friction_report.table3.loc[dv, (effect, "p")])
