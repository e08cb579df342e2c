"""Element-by-element transcendental functions of the C library, for every
number that decides a specimen or its run.

NumPy picks its build of a ufunc by the CPU that runs it: on an AVX-512 CPU
(X86_V4) ``np.power``, ``np.log1p``, ``np.exp``, ``np.sin`` and others are
SIMD builds (some Intel's SVML) that round some results 1 ulp differently from
the C library, which an AVX2 CPU's NumPy calls. One ulp in a sphere's mass
or in a packing's start is another packing after the packing DEM, another
curve after a compression run. These functions compute element by element
with Python's ``math`` module, that is with the C library, as Python's float
arithmetic does, so that the same inputs give the same bytes on either CPU.
They are for arrays of up to some million entries (about 0.1 us an entry).

``NPY_DISABLE_CPU_FEATURES=X86_V4`` makes an AVX-512 machine's NumPy take its
AVX2 builds; `tests/test_generate.py` runs a specimen both ways."""

from __future__ import annotations

import math

import numpy as np


def _map(fn, *arrays: np.ndarray) -> np.ndarray:
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in arrays))
    shape = arrays[0].shape
    values = map(fn, *(a.ravel().tolist() for a in arrays))
    return np.fromiter(values, np.float64, count=arrays[0].size).reshape(shape)


def power(base, exponent) -> np.ndarray:
    """base ** exponent with the C library's pow (as Python's float ** does)."""
    return _map(math.pow, base, exponent)


def log1p(x) -> np.ndarray:
    """ln(1 + x) with the C library's log1p."""
    return _map(math.log1p, x)


def cos(angle) -> np.ndarray:
    """cos with the C library's cos."""
    return _map(math.cos, angle)


def cos_sin(angle) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin with the C library's."""
    return _map(math.cos, angle), _map(math.sin, angle)
