"""Cost of one virtual-wall trial, its loop and its recording, measured in one run.

Prints the cost per controller step of the closed loop, of the pymunk wall query the step cannot
avoid, their ratio, the real-time factor of the loop alone and with the trial recorded to MCAP.
Run: .venv/bin/python benchmarks/wall_trial.py [--quick]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from study.environments.virtual_wall import VirtualWall
from study.protocol import load_protocol
from study.run.session import draw_participant
from timing import best_of, recording_cost

PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "virtual_wall.yaml"


def main() -> None:
    protocol = load_protocol(PROTOCOL)
    condition = protocol.conditions[-1]
    params = protocol.trial_params(condition)
    participant = draw_participant(protocol, 0)
    task = protocol.task
    simulate = task.simulator()  # the physics; the answers after it are not timed
    result = simulate(params, participant, np.random.default_rng(1))
    n = result.n_samples

    loop = best_of(lambda: simulate(params, participant, np.random.default_rng(1)))
    wall = VirtualWall(params.environment, params.controller.period_s)
    xs = np.linspace(-0.01, 0.01, n).tolist()
    query = best_of(lambda: [wall.penetration(x) for x in xs])

    rec = recording_cost(task, result)

    sim_s = result.duration_s
    print(f"trial: {condition.name}, {n} steps ({sim_s:.3f} s simulated)")
    print(f"loop step            {loop / n * 1e6:8.2f} us")
    print(f"pymunk wall query    {query / n * 1e6:8.2f} us   (the one library call per step)")
    print(f"step / query         {loop / query:8.2f}")
    print(f"recording per step   {rec / n * 1e6:8.2f} us   (+{rec / loop:.0%} of the loop)")
    print(f"real-time factor     {sim_s / loop:8.1f} x without recording, "
          f"{sim_s / (loop + rec):.1f} x with")


if __name__ == "__main__":
    main()
