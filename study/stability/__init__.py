"""The seeds' analysis tools: passivity margins, virtual-coupling design, Z-width, joint-space
stiffness limits, switched environments and transparency (light at import: numpy and scipy; a
Z-width's plant is discretised exactly, as the devices' are). 001's offline cancellation, which
needs the controller's regressor, is :mod:`study.control.offline_cancellation`; the transparency
of a run's recordings is :mod:`study.run.recorded`."""

from study.stability.coupling_design import (DEFAULT_WEIGHT, EXAMPLE_000, CouplingDesign,
                                             PublishedCoupling, admittance_error, design_coupling,
                                             evaluate_coupling, integrator_floor, no_force_error,
                                             velocity_admittance_error)
from study.stability.passivity import (coupling_margin, max_passive_stiffness, passivity_margin,
                                       wall_impedance)
from study.stability.switching import SwitchedRun, simulate_switched_environments
from study.stability.transparency import (TransparencyEstimate, crossover_bandwidth,
                                          estimate_transparency, linear_chirp)

__all__ = [
    "passivity_margin",
    "max_passive_stiffness",
    "coupling_margin",
    "wall_impedance",
    "admittance_error",
    "no_force_error",
    "velocity_admittance_error",
    "integrator_floor",
    "design_coupling",
    "evaluate_coupling",
    "CouplingDesign",
    "PublishedCoupling",
    "EXAMPLE_000",
    "DEFAULT_WEIGHT",
    "simulate_switched_environments",
    "SwitchedRun",
    "estimate_transparency",
    "crossover_bandwidth",
    "linear_chirp",
    "TransparencyEstimate",
]
