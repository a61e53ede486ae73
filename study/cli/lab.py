"""``study lab``: the stability and transparency labs of the papers, on a device model or a
run's recordings: ``design-coupling`` (000), ``zwidth`` (003's walls, any device),
``posture`` (003's redundant arm), ``switching`` (002), ``transparency`` and ``cancellation``
(001) (thin: parse, call :mod:`study.stability` or the study's module, print)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from rich.table import Table
from rich.text import Text

from study.cli.command import Command, Group
from study.cli.console import _err, emit
from study.cli.options import json_flag, plot_option
from study.errors import StudyError
from study.files import atomic_write

__all__ = ["LAB"]


def _design_coupling_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--b", type=float, required=True, help="device damping, N s/m")
    p.add_argument("--T", type=float, required=True, help="sampling period, s")
    p.add_argument("--K", type=float, required=True, help="wall stiffness, N/m")
    p.add_argument("--B", type=float, default=0.0, help="wall damping, N s/m")
    p.add_argument("--order", type=int, default=3, help="order of C(z) (1 to 8)")
    p.add_argument("--weight", nargs=2, metavar=("NUM", "DEN"), default=None,
                   help="W(z) as comma-separated coefficients, e.g. '0.1,0.03' '1,0' (default)")
    p.add_argument("--check", nargs=2, metavar=("NUM", "DEN"), default=None,
                   help="evaluate this C(z) instead of designing one: comma-separated "
                        "coefficients, descending powers of z")
    p.add_argument("--starts", type=int, default=4, help="seeded starting points (default 4)")
    p.add_argument("--seed", type=int, default=0, help="seed of the starting points")
    json_flag(p)


def _coefficients(text: str, what: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise StudyError(f"{what}: comma-separated numbers expected, found {text!r}") from None


def _cmd_design_coupling(args: argparse.Namespace) -> int:
    from study.stability import (EXAMPLE_000, admittance_error, coupling_margin, design_coupling,
                                 evaluate_coupling, passivity_margin, wall_impedance)
    from study.stability.passivity import check_period

    check_period(args.T)
    if not 1 <= args.starts <= 100:
        raise StudyError(f"--starts must be from 1 to 100, found {args.starts}")
    weight = None if args.weight is None else (_coefficients(args.weight[0], "--weight NUM"),
                                               _coefficients(args.weight[1], "--weight DEN"))
    if args.check is not None:
        num = _coefficients(args.check[0], "--check NUM")
        den = _coefficients(args.check[1], "--check DEN")
        design = evaluate_coupling(num, den, args.b, args.T, args.K, args.B, weight)
    else:
        _err.print("designing ...", markup=False)
        design = design_coupling(args.b, args.T, args.K, args.B, args.order, weight,
                                 starts=args.starts, seed=args.seed)
    e = EXAMPLE_000
    same_problem = (args.b, args.T, args.K, args.B) == (e.b, e.T, e.K, e.B)
    published = {
        "num": list(e.num), "den": list(e.den),
        "margin": coupling_margin(e.num, e.den, e.T, e.b),
        "gamma": admittance_error(e.num, e.den, e.K, e.B, e.T, weight),
        "gamma_published": e.gamma, "source": e.source,
        "problem": {"b": e.b, "T": e.T, "K": e.K, "B": e.B}}
    wall = passivity_margin(args.b, args.T, wall_impedance(args.K, args.B, args.T))
    data = {"problem": {"b": args.b, "T": args.T, "K": args.K, "B": args.B, "order": args.order},
            "wall_margin": wall, "design": design.as_dict(), "published_example": published}
    table = Table(title="Virtual coupling C(z) = num / den (force -> stretch, m/N)")
    for col in ("", "numerator", "denominator", "margin Eq. 12", "gamma"):
        table.add_column(col, justify="left" if not col or col.endswith("ator") else "right")
    label = "checked" if args.check is not None else f"designed (order {args.order})"
    table.add_row(label, _poly(design.num), _poly(design.den),
                  f"{design.margin:.4g}", f"{design.gamma:.4g}")
    label = "000 Example 1" + ("" if same_problem else " (its own problem)")
    table.add_row(label, _poly(e.num), _poly(e.den), f"{published['margin']:.4g}",
                  f"{published['gamma']:.4g} (paper: {e.gamma})")
    passive = "passive" if wall >= 0 else "not passive: needs the coupling"
    met = ("meets Eq. 12" if design.margin > 0 else "does not meet Eq. 12")
    starts = "" if args.check is not None else f"{design.feasible} of {design.starts} starts met Eq. 12; "
    return emit(args.json, data, table,
                f"bare wall K = {args.K}, B = {args.B}: passivity margin b - KT/2 - |B| = "
                f"{wall:.4g} N s/m ({passive})",
                f"{starts}the coupling {met}; gamma = max |W (H/(1+HC) - H)| on the unit circle "
                "(study.stability.coupling_design)")


def _poly(c: tuple[float, ...]) -> str:
    n = len(c) - 1
    terms = []
    for i, v in enumerate(c):
        power = n - i
        z = "" if power == 0 else ("z" if power == 1 else f"z^{power}")
        terms.append(f"{v:+.4g}{' ' + z if z else ''}")
    return " ".join(terms).lstrip("+")


DESIGN_COUPLING = Command(
    "design-coupling", "design or check a virtual coupling (000's Eq. 12)",
    _design_coupling_arguments, _cmd_design_coupling, old_name="design-coupling",
    description="design a virtual coupling meeting 000's Eq. 12 with the least weighted "
                "admittance error")


def _zwidth_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", default="one_dof", help="device model NAME (device_models/NAME.yaml;"
                                                       " default one_dof)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--joint", help="an arm's joint (the others held); default: its first")
    where.add_argument("--handle", choices=("x", "y", "z"),
                       help="an arm's handle along a world axis (linearised at home)")
    p.add_argument("--set", dest="overrides", nargs="+", action="extend", default=[],
                   metavar="PATH=VALUE", help="device.* or controller.* parameters, e.g. --set "
                                              "device.damping=0.0035 controller.rate_hz=1000")
    p.add_argument("--K", required=True, metavar="a:b:n", help="wall stiffnesses, N/m (N m/rad)")
    p.add_argument("--B", required=True, metavar="a:b:n", help="wall dampings, N s/m (N m s/rad)")
    p.add_argument("--hand", choices=("none", "population"), default="none",
                   help="the hand on the handle: none (device alone, as 003) or the synthetic "
                        "population's mean")
    p.add_argument("--duration", type=float, default=4.0, help="simulated time per wall, s")
    json_flag(p, "print {B, K_max, bound, ...} as JSON")
    plot_option(p, "write the Z-width figure")


def _cmd_zwidth(args: argparse.Namespace) -> int:
    from study.devices.axes import arm_handle_axis, arm_joint_axis, arm_joint_limits, one_dof_axis
    from study.participants.synthetic import population_hand
    from study.protocol.device_alone import load_device_alone
    from study.stability.verdict import SUSTAINED
    from study.stability.zwidth import parse_range, simulate_zwidth

    K, B = parse_range(args.K, "K"), parse_range(args.B, "B")
    device, period, folder = load_device_alone(args.device, args.overrides)
    hand = population_hand() if args.hand == "population" else None
    if device.type == "arm":
        if args.handle:
            axis = arm_handle_axis(device, args.handle, hand, model_dir=folder)
        else:
            axis = arm_joint_axis(device, args.joint or device.joints[0], hand, model_dir=folder)
    else:
        if args.joint or args.handle:
            raise StudyError(f"--device {args.device} is a 1-DOF device: it has no --joint or --handle")
        axis = one_dof_axis(device, hand)
    result = simulate_zwidth(axis, period, K, B, duration_s=args.duration)
    limits = arm_joint_limits(device, period, folder) if device.type == "arm" else None
    if args.plot:
        from study.reports.zwidth_figure import zwidth_figure

        zwidth_figure(result, args.plot)
        _err.print(f"wrote {args.plot}", markup=False)
    u, f = axis.unit, axis.force_unit
    actuators = "".join(
        ([f", command {axis.delay_samples} period(s) late"] if axis.delay_samples else [])
        + ([f", amplifier corner {1 / (2 * math.pi * axis.amplifier_s):.4g} Hz"]
           if axis.amplifier_s else []))
    table = Table(title=f"Z-width of {axis.name} at {1 / period:g} Hz, hand "
                        f"{args.hand} (inertia {axis.inertia:.4g}, damping {axis.damping:.4g} "
                        f"{f} s/{u}{actuators})")
    bound_name = "passivity bound" if not actuators else "passivity bound, ideal actuators"
    for col in (f"B ({f} s/{u})", f"K_max simulated ({f}/{u})", f"marginal ({f}/{u})",
                f"exact limit ({f}/{u})", f"{bound_name} ({f}/{u})"):
        table.add_column(col, justify="right")
    for b, k, marginal, exact, bound in zip(result.B, result.K_max, result.K_marginal,
                                            result.boundary, result.bound):
        cells = [f"{v:.4g}" if v == v else "none stable" for v in (b, k)]
        cells.append(", ".join(f"{v:.4g}" for v in marginal) or "-")
        cells += [f"{v:.4g}" if v == v else "none stable" for v in (exact, bound)]
        table.add_row(*cells)
    shown = [table,
             f"simulated: a wall collision per grid point (study.stability.verdict), on the "
             f"scale of the encoder's quantisation noise sigma_q = {result.noise:.3g} {u} "
             f"(one count / sqrt 12): stable when it settles below sigma_q or decays, unstable "
             f"when it bounces off or keeps an oscillation above {SUSTAINED:g} sigma_q, "
             f"marginal when it keeps one at the quantisation's scale; exact limit: the linear "
             f"loop's spectral radius; passivity bound: 2 (b - |B|) / T (Colgate)"]
    if limits:
        joints = Table(title=f"Joint-space limits of {device.model} at home (N m/rad): each "
                             f"joint's loop with the arm's actuators, and 003's K_i < 2 b_i / T")
        joints.add_column("limit")
        for name in limits["joints"]:
            joints.add_column(name, justify="right")
        joints.add_row("exact", *(f"{v:.4g}" for v in limits["limits"]))
        joints.add_row("2 b / T", *(f"{v:.4g}" for v in limits["passivity"]))
        shown += [joints,
                  "Cartesian wall each posture renders joint by joint at home (exact limits), "
                  "min_i K_i / (n . J_i)^2: " + "; ".join(
                      f"{a}: {c['K_max']:.4g} N/m ({c['critical']})"
                      for a, c in limits["cartesian"].items())]
    return emit(args.json, {**result.as_dict(), **({"joint_limits": limits} if limits else {})},
                *shown)


ZWIDTH = Command(
    "zwidth", "simulated Z-width: the walls a device renders stably",
    _zwidth_arguments, _cmd_zwidth, old_name="zwidth",
    description="simulate wall collisions over a K-B grid: the walls a device renders stably, "
                "beside the analytic bounds")


def _posture_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", default="redundant_7dof", help="a redundant arm (default "
                                                              "redundant_7dof)")
    p.add_argument("--K", default="100:8000:80", metavar="a:b:n", help="wall stiffnesses, N/m")
    p.add_argument("--B", default="0:2:5", metavar="a:b:n", help="wall dampings, N s/m")
    p.add_argument("--csv", metavar="FILE", help="write zwidth.csv (region, posture, B, K_max)")
    json_flag(p)
    plot_option(p, "write the posture map and Z-widths")


def _cmd_posture(args: argparse.Namespace) -> int:
    import numpy as np

    from study.devices.arm import ArmDevice
    from study.devices.redundancy import REGIONS, SPHERE, compare_postures, posture_map, smooth_map
    from study.protocol.device_alone import load_device_alone
    from study.stability.zwidth import parse_range

    K, B = parse_range(args.K, "K"), parse_range(args.B, "B")
    device, period, folder = load_device_alone(args.device, [])
    if device.type != "arm" or "joint3" not in device.joints or "joint4" not in device.joints:
        raise StudyError(f"--device {args.device}: the optimal posture needs a redundant arm with "
                         "joint3 (redundant) and joint4 (critical elbow), as redundant_7dof")
    arm = ArmDevice(device, None, model_dir=folder)
    rows = compare_postures(arm, K, B, period_s=period)
    if args.csv:
        from study.studies.optimal_posture.report import zwidth_csv

        atomic_write(Path(args.csv), zwidth_csv(rows))
        _err.print(f"wrote {args.csv}", markup=False)
    if args.plot:
        from study.reports.zwidth_figure import posture_figure

        az, el = np.linspace(-1.2, 1.2, 24), np.linspace(-1.0, 1.0, 17)  # (no column on the ridge)
        angles = posture_map(arm, SPHERE, az, el)
        posture_figure(az, el, angles, smooth_map(angles), REGIONS, rows, args.plot)
        _err.print(f"wrote {args.plot}", markup=False)
    finite = [{k: (None if isinstance(v, float) and not np.isfinite(v) else v)
               for k, v in r.items()} for r in rows]
    data = {"sphere": {"centre": list(SPHERE.centre), "radius": SPHERE.radius},
            "regions": {k: list(v) for k, v in REGIONS.items()}, "rows": finite}
    table = Table(title=f"Z-width of {args.device} at the sphere's three regions (N/m; "
                        "simulated K_max, exact limit of the linearised loop in brackets; * "
                        "marginal stiffnesses, listed below)")
    table.add_column("B (N s/m)", justify="right")
    for region in REGIONS:
        for posture in ("optimal", "fixed"):
            table.add_column(f"{region}, {posture}", justify="right")
    for b in B:
        cells = []
        for region in REGIONS:
            for posture in ("optimal", "fixed"):
                r = next(r for r in rows if r["region"] == region and r["posture"] == posture
                         and r["B"] == float(b))
                cells.append(f"{r['K_max']:.4g} ({r['boundary']:.4g})"
                             + ("*" if r["K_marginal"] else ""))
        table.add_row(f"{b:.4g}", *cells)
    shown = [table]
    marginal = [f"{r['region']} {r['posture']} B {r['B']:g}: "
                + ", ".join(f"{k:.4g}" for k in r["K_marginal"]) for r in rows if r["K_marginal"]]
    if marginal:
        shown.append(Text("marginal (an oscillation kept at the quantisation's scale, judged "
                          "neither way; study.stability.verdict): " + "; ".join(marginal)))
    angles = {(r["region"], r["posture"]): r["angle"] for r in rows}
    shown.append("redundant joint: " + "; ".join(
        f"{region} optimal {angles[(region, 'optimal')]:+.3f} rad, fixed "
        f"{angles[(region, 'fixed')]:+.3f} rad" for region in REGIONS)
        + f". Simulated K_max is capped by the grid's largest K ({K[-1]:g} N/m).")
    return emit(args.json, data, *shown)


POSTURE = Command(
    "posture", "003's optimal posture of the redundant arm and its Z-width",
    _posture_arguments, _cmd_posture, old_name="posture",
    description="003's optimal posture of the redundant arm: the posture map over the sphere and "
                "the Z-width of optimal and fixed posture in its three regions")


def _switching_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--guard", nargs="+", default=["none", "passive_hybrid"],
                   metavar="GUARD", help="none and/or passive_hybrid (default both)")
    p.add_argument("--policy", default="skip", help="queue or skip (default skip)")
    p.add_argument("--period", nargs="+", default=["state", "0.04", "0.1"], metavar="P",
                   help="request periods, s, or 'state' for 002's state-dependent rule "
                        "(default: state 0.04 0.1)")
    p.add_argument("--duration", type=float, default=3.0, help="simulated time, s (default 3)")
    p.add_argument("--storage", nargs="+", default=["lyapunov"], metavar="S",
                   help="the guard's storage: lyapunov (each regime's Lyapunov function) and/or "
                        "port (the environment's energy at its port); 002 names none "
                        "(default lyapunov)")
    json_flag(p)
    plot_option(p, "write the trajectories (002, Figs. 4-5)")


def _cmd_switching(args: argparse.Namespace) -> int:
    from study.stability.switching import simulate_switched_environments

    periods: list[float | None] = []
    for text in args.period:
        if text == "state":
            periods.append(None)
            continue
        try:
            periods.append(float(text))
        except ValueError:
            raise StudyError(f"--period {text!r}: a period in s or 'state'") from None
    storages = list(dict.fromkeys(args.storage))
    # the storage only matters to the guard: name it when several are compared
    cases = [(guard, storage,
              f"{guard} ({storage})" if guard != "none" and len(storages) > 1 else guard)
             for guard in dict.fromkeys(args.guard)
             for storage in (storages if guard != "none" else storages[:1])]
    runs = {}
    for guard, storage, name in cases:
        for period in periods:
            requests = "state rule" if period is None else f"every {period:g} s"
            label = f"{name}, {requests}"
            runs[label] = simulate_switched_environments(guard, args.policy, period,
                                                         args.duration, storage)
    if args.plot:
        from study.reports.zwidth_figure import switching_figure

        switching_figure(runs, args.plot)
        _err.print(f"wrote {args.plot}", markup=False)
    guarded = "passive_hybrid" in args.guard
    storage = f", storage {storages[0]}" if guarded and len(storages) == 1 else ""
    table = Table(title=f"002's switched environments, policy {args.policy}{storage}, "
                        f"{args.duration:g} s from x = (0, 1, 1)")
    for col in ("guard, requests", "max |x|", "switches", "missed", "mean delay (ms)",
                "max delay (ms)"):
        table.add_column(col, justify="left" if col.startswith("guard") else "right",
                         overflow="fold")
    for label, run in runs.items():
        d = run.as_dict()
        table.add_row(label, f"{run.max_norm:.3g}", str(d["switches"]),
                      str(d["missed_switches"]), f"{1e3 * d['mean_delay_s']:.1f}",
                      f"{1e3 * d['max_delay_s']:.1f}")
    return emit(args.json, {label: run.as_dict() for label, run in runs.items()}, table)


SWITCHING = Command(
    "switching", "002's switched environments, naive and guarded",
    _switching_arguments, _cmd_switching, old_name="switching",
    description="002's switched environments: naive and guarded switching, by the state rule or "
                "user requests")


def _transparency_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("path", metavar="RUN_OR_MCAP", help="a run folder or one session's .mcap")
    p.add_argument("--trial", type=int, help="only this trial number of each recording")
    p.add_argument("--band", nargs=2, type=float, metavar=("LOW", "HIGH"),
                   help="the chirp's band, Hz (default: the run's protocol)")
    p.add_argument("--resolution", type=float, default=1.0,
                   help="frequency resolution of the estimate, Hz (default 1)")
    json_flag(p)
    plot_option(p, "write the Bode figure (001, Fig. 7): each condition's trials averaged")


def _cmd_transparency(args: argparse.Namespace) -> int:
    from study.run.recorded import condition_means, recorded_transparency
    from study.stability.transparency import PUBLISHED_BANDWIDTH_HZ

    if args.band is not None and not 0.0 <= args.band[0] < args.band[1]:
        raise StudyError(f"--band {args.band[0]:g} {args.band[1]:g}: LOW must be at least 0 and "
                         "below HIGH")
    if not 0.0 < args.resolution <= 10.0:
        raise StudyError(f"--resolution {args.resolution:g}: must lie in (0, 10] Hz")
    skipped: list = []
    trials = recorded_transparency(args.path, band_hz=tuple(args.band) if args.band else None,
                                   trial=args.trial, resolution_hz=args.resolution,
                                   skipped=skipped)
    if not trials:
        why = f" ({skipped[0].reason})" if skipped else ""
        raise StudyError(f"{args.path}: no finished chirp to estimate{why}")
    for s in skipped:
        _err.print(f"note: {s.participant} trial {s.trial} ({s.condition}) left out: {s.reason}",
                   markup=False)
    if args.plot:
        from study.reports.transparency_figure import bode_figure

        bode_figure(condition_means(trials), args.plot)
        _err.print(f"wrote {args.plot}", markup=False)
    rows = [t.row() for t in trials]
    data = {"trials": [{k: (None if isinstance(v, float) and v != v else v)
                        for k, v in r.items()} for r in rows],
            "skipped": [{"recording": str(s.recording), "participant": s.participant,
                         "trial": s.trial, "condition": s.condition, "reason": s.reason}
                        for s in skipped],
            "published_bandwidth_hz": PUBLISHED_BANDWIDTH_HZ}
    table = Table(title="Transparency G_T = F_M / F_D, +-3 dB bandwidth (001)")
    for col in ("participant", "trial", "condition", "bandwidth (Hz)", "left the band",
                "|G_T| 10 Hz (dB)", "|G_T| 30 Hz (dB)"):
        table.add_column(col, justify="left" if col in ("participant", "condition",
                                                        "left the band") else "right",
                         overflow="fold")
    for r in rows:
        table.add_row(r["participant"], str(r["trial"]), r["condition"],
                      *(f"{r[k]:.1f}" if r[k] == r[k] else "-" for k in ("bandwidth_hz",)),
                      "coherence (a lower bound)" if r["left_by"] == "coherence"
                      else str(r["left_by"]),
                      *(f"{r[k]:+.1f}" if r[k] == r[k] else "-"
                        for k in ("gain_db_at_10hz", "gain_db_at_30hz")))
    return emit(args.json, data, table,
                "001, Fig. 7: 7 Hz without and 35 Hz with its adaptive cancellation. Bandwidth: "
                "the lowest frequency where |G_T| leaves +-3 dB, over bins of coherence >= 0.9 "
                "(study.stability.transparency).")


TRANSPARENCY = Command(
    "transparency", "001's transparency of recorded chirps (+-3 dB bandwidth)",
    _transparency_arguments, _cmd_transparency, old_name="transparency",
    description="001's transparency G_T = F_M / F_D of recorded chirps: its +-3 dB bandwidth, "
                "per trial")

def _cancellation_arguments(p: argparse.ArgumentParser) -> None:
    from study.studies.transparency.sensitivity import (BATCH_FILTERS_HZ, GAINS, LAGS,
                                                        PRINTED_FILTERS_HZ)

    def listed(values) -> str:
        return " ".join(f"{v:g}" for v in values)

    p.add_argument("run", metavar="RUN", help="a finished transparency run folder")
    p.add_argument("--condition", help="the condition whose recordings are evaluated (default: "
                                       "the report's reference, e.g. none)")
    p.add_argument("--gain", nargs="+", type=float, default=list(GAINS), metavar="K_C",
                   help=f"Eq. 13's gain (default {listed(GAINS)})")
    p.add_argument("--lag", nargs="+", type=int, default=list(LAGS), metavar="N",
                   help=f"samples between an estimate and its use (default {listed(LAGS)})")
    p.add_argument("--filter", nargs="+", type=float, default=list(PRINTED_FILTERS_HZ),
                   metavar="HZ", help="zero-phase low-pass cut-offs for Eq. 12-13 as printed, "
                                      f"Hz (default {listed(PRINTED_FILTERS_HZ)})")
    p.add_argument("--batch-filter", nargs="+", type=float, default=list(BATCH_FILTERS_HZ),
                   metavar="HZ", help="cut-offs for the batch least squares, Hz (default "
                                      f"{listed(BATCH_FILTERS_HZ)})")
    json_flag(p)


def _cmd_cancellation(args: argparse.Namespace) -> int:
    from study.studies.transparency.sensitivity import offline_map

    if not Path(args.run).is_dir():
        raise StudyError(f"{args.run}: not a run folder")
    result = offline_map(Path(args.run), args.condition, gains=args.gain, lags=args.lag,
                         printed_filters_hz=args.filter, batch_filters_hz=args.batch_filter)

    def hz(v: float) -> str:
        return "-" if v != v else f"{v:.1f}"

    tables = []
    for f, cutoff in enumerate(result.printed_filters_hz):
        table = Table(title=f"Eq. 12-13 as printed, low-pass {cutoff:g} Hz: bandwidth (Hz) by "
                            f"lag (rows, samples) and K_C (columns)")
        table.add_column("lag", justify="right")
        for gain in result.gains:
            table.add_column(f"{gain:g}", justify="right")
        for j, lag in enumerate(result.lags):
            table.add_row(str(lag), *(hz(v) for v in result.printed[f, j]))
        tables.append(table)
    batch = Table(title="Batch least squares (the report's 001 offline): bandwidth (Hz) by "
                        "low-pass cut-off")
    for cutoff in result.batch_filters_hz:
        batch.add_column(f"{cutoff:g} Hz", justify="right")
    batch.add_row(*(hz(v) for v in result.batch))
    low, high = result.span("printed")
    b_low, b_high = result.span("batch")
    note = Text(f"{result.condition}, {result.trials} trials (means); closed loop "
                f"{result.closed_loop_hz:.1f} Hz. 001's 35 Hz (Fig. 7, offline) names no gain, "
                f"lag or filter: as printed the grid spans {low:.1f}-{high:.1f} Hz, the batch "
                f"estimate {b_low:.1f}-{b_high:.1f} Hz.")
    return emit(args.json, result.to_dict(), *tables, batch, note)


CANCELLATION = Command(
    "cancellation", "001's offline bandwidth over its unpublished gain, lag and filter",
    _cancellation_arguments, _cmd_cancellation,
    description="001's offline evaluation of a transparency run's recordings: Eq. 12-13 as "
                "printed (per-sample pseudo-inverse, gain K_C, applied n samples late) over "
                "K_C, lag and low-pass, and the batch least squares over the low-pass")

LAB = Group("lab", "the papers' stability and transparency labs",
            (DESIGN_COUPLING, ZWIDTH, POSTURE, SWITCHING, TRANSPARENCY, CANCELLATION))
"""``study lab``."""
