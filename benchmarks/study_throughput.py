"""Throughput of whole studies: every shipped protocol run by the ``study`` command, beside its
trial loop alone, and how a study's time and memory grow with its participants.

For each protocol in ``protocols/``: the simulated seconds of its trials (``duration_s`` summed
over ``trials.csv``) per wall second of the whole ``study run`` command (start-up, kernels,
recording and parallel workers included) at ``--jobs 1`` and ``--jobs 2``, and, measured in this
process, the real-time factor of one trial of its first condition alone (warm). Then the growth
table: the friction study at 1, 2, 4, 8 and 16 participants with ``--jobs 2``, wall time and the
peak memory of its largest process and of all its processes together (time should grow
linearly, memory stay flat).

Each figure is one run on a shared machine: quote ratios taken in one run, and medians of
several runs (``farm-bench``) for absolute times.
Run: .venv/bin/python benchmarks/study_throughput.py [--quick]
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from study.protocol import load_protocol
from study.run.session import draw_participant
from timing import QUICK, sized

REPO = Path(__file__).resolve().parents[1]
PROTOCOLS = sorted((REPO / "protocols").glob("*.yaml"))
GROWTH = REPO / "protocols" / "friction_compensation.yaml"

_MEASURE = """
import json, subprocess, sys, time
import psutil
t = time.perf_counter()
done = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
largest = total = 0
root = psutil.Process(done.pid)
while done.poll() is None:
    try:
        rss = [p.memory_info().rss for p in [root, *root.children(recursive=True)]]
    except psutil.Error:  # a process ended while it was read
        continue
    largest, total = max(largest, max(rss)), max(total, sum(rss))
    time.sleep(0.05)
wall = time.perf_counter() - t
stderr = done.stderr.read()
print(json.dumps({"code": done.returncode, "wall_s": wall, "peak_mib": largest / 2**20,
                  "peak_all_mib": total / 2**20, "stderr": stderr[-500:]}))
"""
"""Runs a command and reports its wall time and the peak resident memory of its largest
process and of all its processes together (the command, its fork server and workers, sampled
every 50 ms), MiB."""


def run_study(protocol: Path, out: Path, participants: int | None, jobs: int,
              overrides: tuple[str, ...] = ()) -> dict:
    """``study run`` in a fresh process: wall s, peak MiB and the simulated s of its trials."""
    command = [sys.executable, "-m", "study.cli", "run", str(protocol), "--out", str(out),
               "--force", "--jobs", str(jobs)]
    if participants is not None:
        command += ["--participants", str(participants)]
    for override in overrides:
        command += ["--set", override]
    done = subprocess.run([sys.executable, "-c", _MEASURE, *command], capture_output=True,
                          text=True, cwd=REPO)
    figures = json.loads(done.stdout)
    if figures["code"] != 0:
        raise SystemExit(f"study run {protocol.name} failed: {figures['stderr']}")
    with (out / "trials.csv").open(newline="") as f:
        figures["simulated_s"] = sum(float(r["duration_s"] or 0.0) for r in csv.DictReader(f))
    return figures


def loop_factor(protocol: Path, overrides: tuple[str, ...]) -> float:
    """Simulated over wall seconds of one trial of the protocol's first condition, warm (its
    first participant's; the protocol's own count, which a logged study cannot go below)."""
    loaded = load_protocol(protocol, overrides=list(overrides))
    params = loaded.trial_params(loaded.conditions[0])
    participant = draw_participant(loaded, 0)
    simulate = loaded.task.simulator()
    record = simulate(params, participant, np.random.default_rng(0))  # compile / load kernels
    t = time.perf_counter()
    record = simulate(params, participant, np.random.default_rng(0))
    return record.n_samples * params.controller.period_s / (time.perf_counter() - t)


def main() -> None:
    quick_cut = {"transparency.yaml": ("task.duration_s=2.0",),
                 "optimal_posture.yaml": ("task.duration_s=0.5",)}
    protocols = sized(PROTOCOLS, [REPO / "protocols" / "virtual_wall.yaml"])
    participants = sized(None, 1)
    print(f"{'protocol':24s} {'sim s':>8s} {'jobs 1 x':>9s} {'jobs 2 x':>9s} {'loop x':>8s}"
          "   (simulated s per wall s)")
    with tempfile.TemporaryDirectory() as scratch:
        for protocol in protocols:
            overrides = quick_cut.get(protocol.name, ()) if QUICK else ()
            one = run_study(protocol, Path(scratch) / "j1", participants, 1, overrides)
            two = run_study(protocol, Path(scratch) / "j2", participants, 2, overrides)
            loop = loop_factor(protocol, overrides)
            print(f"{protocol.stem:24s} {one['simulated_s']:8.1f} "
                  f"{one['simulated_s'] / one['wall_s']:9.1f} "
                  f"{two['simulated_s'] / two['wall_s']:9.1f} {loop:8.1f}")
        counts = sized((1, 2, 4, 8, 16), (1, 2))
        growth = sized(GROWTH, REPO / "protocols" / "virtual_wall.yaml")
        print(f"\ngrowth: {growth.stem} with --jobs 2")
        print(f"{'participants':>12s} {'wall s':>8s} {'s / participant':>16s} {'peak MiB':>9s} "
              f"{'all MiB':>8s}   (largest process; all processes together)")
        for n in counts:
            figures = run_study(growth, Path(scratch) / f"g{n}", n, 2)
            print(f"{n:12d} {figures['wall_s']:8.2f} {figures['wall_s'] / n:16.2f} "
                  f"{figures['peak_mib']:9.1f} {figures['peak_all_mib']:8.1f}")


if __name__ == "__main__":
    main()
