"""What the first run on a machine pays to compile the simulation's kernels (study.kernels).

Runs one virtual trial of the friction study (condition C8, alone) in two fresh Python
processes that share an empty numba cache directory (``NUMBA_CACHE_DIR``, which numba prefers to
the cache next to the source): the first compiles every kernel the trial calls and caches it,
the second loads them. Prints both processes' times for the trial and their difference, the
compile time. A session with ``--jobs 2`` compiles in both workers at once, so its first run
pays about this once in wall time.
Run: .venv/bin/python benchmarks/kernel_compile.py [--quick]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_TRIAL = """
import time
from pathlib import Path
import numpy as np
from study.protocol import load_protocol
from study.run.session import draw_participant
protocol = load_protocol(Path({protocol!r}), overrides={overrides!r})
params = protocol.trial_params(protocol.conditions[-1])
participant = draw_participant(protocol, 0)
simulate = protocol.task.simulator()
start = time.perf_counter()
simulate(params, participant, np.random.default_rng(2))
print(time.perf_counter() - start)
"""


QUICK = "--quick" in sys.argv[1:]
"""Quick mode (CI's): a shorter friction trial; the kernels to compile are the same, so the
figures are those of the full run, bar the trial's own time."""
PROTOCOL = ROOT / "protocols" / "friction_compensation.yaml"


def _trial_seconds(cache: str) -> float:
    """One trial's time in a fresh process with numba's cache in ``cache``, s."""
    code = _TRIAL.format(protocol=str(PROTOCOL), overrides=("task.hold_s=0.2",) if QUICK else ())
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, check=True,
                          capture_output=True, text=True)
    return float(done.stdout.split()[-1])


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold = _trial_seconds(cache)
        warm = _trial_seconds(cache)
    print(f"one friction trial, empty kernel cache   {cold:7.2f} s")
    print(f"one friction trial, kernels cached       {warm:7.2f} s")
    print(f"compiling the kernels                    {cold - warm:7.2f} s")


if __name__ == "__main__":
    main()
