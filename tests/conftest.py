"""Test setup: two Numba threads are available even on a one-core machine, so
that the 1-thread / 2-thread equality tests always run."""

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "2")
# `dem-size plan` estimates from this throughput instead of measuring the machine:
# no test times anything (tests/test_estimate.py unsets it where it tests the cache)
os.environ.setdefault("DEM_SIZE_THROUGHPUT", "5e6")
