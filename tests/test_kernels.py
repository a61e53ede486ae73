"""Tests of the kernels' compilation (study.kernels).

Reference: numpy's semantics, which the kernels keep: a division by zero gives inf or nan (not
``ZeroDivisionError``), and a kernel computes what the plain function it compiles computes, with
or without a directory to cache it in.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numba.core import caching

import study.kernels as kernels


def _ratio(a, b):
    return a / b


def test_a_kernel_divides_by_zero_as_numpy_does():
    ratio = kernels.kernel(_ratio)
    assert ratio(1.0, 0.0) == np.inf
    assert np.isnan(ratio(0.0, 0.0))
    assert ratio(3.0, 2.0) == _ratio(3.0, 2.0)


def test_without_a_writable_cache_directory_kernels_compile_uncached(monkeypatch):
    """No cache location (numba's locators all refuse): one warning per process, and the kernel
    works."""
    monkeypatch.setattr(caching.CacheImpl, "_locator_classes", [])
    monkeypatch.setattr(kernels, "_warned", False)
    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_DIR"):
        ratio = kernels.kernel(_ratio)
    assert ratio(1.0, 4.0) == 0.25
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert kernels.kernel(_ratio)(1.0, 8.0) == 0.125
