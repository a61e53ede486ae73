"""Cost of a tick of the pick-and-place task, measured in one run.

Prints the pymunk scene's step with the object resting on the table (two contact points) against
free flight, and the cost per tick of a whole trial through the arm (virtual) against the real
object carried by the hand (real), with their ratios.
Run: .venv/bin/python benchmarks/pick_place_tick.py [--quick]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from study.environments.pick_place import PickPlaceScene
from study.environments.pick_place_config import PickPlaceConfig
from study.protocol import load_protocol
from study.run.session import draw_participant
from timing import best_of, sized

PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "friction_compensation.yaml"
DT = 1e-3
TICKS = sized(5000, 500)


def scene_step_us(lift: float, force: tuple[float, float]) -> float:
    """Wall time of one scene tick, us, the object starting ``lift`` m above the table."""
    scene = PickPlaceScene(PickPlaceConfig(type="pick_and_place"))

    def setup() -> None:
        scene.reset(lift=lift)

    def ticks() -> None:
        for _ in range(TICKS):
            scene.step(force, DT)

    return best_of(ticks, repeats=5, setup=setup) / TICKS * 1e6


def main() -> None:
    contact = scene_step_us(0.0, (0.1, 0.0))
    free = scene_step_us(0.3, (0.0, 4.6107))  # the object's weight held: it floats
    print(f"scene step: {contact:.1f} us in contact, {free:.1f} us free "
          f"(contact / free {contact / free:.2f})")

    protocol = load_protocol(PROTOCOL, overrides=["task.hold_s=0.2"])
    participant = draw_participant(protocol, 0)
    simulate = protocol.task.simulator()
    params = protocol.trial_params(protocol.conditions[-1])
    costs = {}
    for kind in ("virtual", "real"):
        def trial() -> None:
            simulate(params, participant, np.random.default_rng(0), kind=kind)

        n = simulate(params, participant, np.random.default_rng(0), kind=kind).n_samples
        costs[kind] = best_of(trial, repeats=3) / n * 1e6
    print(f"trial tick: {costs['virtual']:.0f} us virtual (a trial alone), "
          f"{costs['real']:.0f} us real (virtual / real {costs['virtual'] / costs['real']:.1f})")


if __name__ == "__main__":
    main()
