"""How the simulation's per-tick arithmetic is compiled.

A controller tick at 1 kHz in Python costs about as much per call whether the call works on three
numbers or fifty (a microsecond or two: ``benchmarks/trial_loop.py`` prints the library calls'
cost). The arithmetic between the library calls of a tick (Pinocchio's
dynamics, pymunk's step) therefore runs in small compiled functions that loop over the trials of
a batch: :func:`kernel` compiles them with numba.

* ``error_model="numpy"``: a division by zero gives inf or nan as numpy does (Python's error
  model would raise ``ZeroDivisionError`` where the numpy code the kernels keep the formulas of
  did not, e.g. at an exactly singular posture).
* ``cache=True``: the machine code is cached next to the source (``__pycache__``, or the user's
  cache directory where that is read-only; ``NUMBA_CACHE_DIR`` puts it elsewhere), so only the
  first run after a change compiles. Where no such directory is writable the kernels are
  compiled in every process, with one warning that says so.
* ``NUMBA_DISABLE_JIT=1`` runs the kernels as plain Python, for a debugger or a coverage tool
  (an arm batch then takes a closed chain's dynamics from Pinocchio, :data:`COMPILED`).

The kernels keep the order of the floating-point operations their formulas are written in; their
outputs are the callers' preallocated buffers, and they allocate nothing but a few scratch arrays
once per call (the rigid-body terms of a batch share one work space, whatever its number of
arms) and the least-squares fallback at a singular posture.
"""

from __future__ import annotations

import warnings
from typing import Callable, TypeVar

from numba import config, njit

_F = TypeVar("_F", bound=Callable)

COMPILED = not config.DISABLE_JIT
"""Whether the kernels run compiled (``NUMBA_DISABLE_JIT`` unset): where a library call does
the same work, plain-Python kernels would be far slower than it, and a caller may prefer it."""
_warned = False


def kernel(function: _F) -> _F:
    """Compile ``function`` (numba ``njit``, numpy error model, cached); see the module
    docstring."""
    try:
        return njit(cache=True, error_model="numpy")(function)
    except RuntimeError as error:  # numba found no writable cache directory for the file
        if "no locator available" not in str(error):
            raise
        global _warned
        if not _warned:
            _warned = True
            warnings.warn("no writable directory to cache the simulation's compiled kernels in "
                          "(set NUMBA_CACHE_DIR): they are compiled again in every run",
                          RuntimeWarning, stacklevel=2)
        return njit(error_model="numpy")(function)
