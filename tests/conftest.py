"""Test setup: two Numba threads are available even on a one-core machine, so
that the 1-thread / 2-thread equality tests always run."""

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "2")
