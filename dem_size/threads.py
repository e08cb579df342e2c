"""Numba threads: which threading layer, how many threads, and whether more than one pays.

- The threading layer is chosen here, once, when `dem_size.core` is imported
  (before any parallel kernel is compiled or run): `LAYER_PRIORITY`, with
  OpenMP's idle threads sleeping (`OMP_WAIT_POLICY`). Numba's own order puts
  TBB first (BENCHMARKS.md, "Threading layers", has the measurements). A layer
  named in NUMBA_THREADING_LAYER, an order in NUMBA_THREADING_LAYER_PRIORITY
  and a policy in OMP_WAIT_POLICY are the user's choice and are kept.
- `free_cores` is the number of cores this process may use (its CPU affinity)
  less those other processes keep busy now (the runnable tasks of /proc/stat,
  less this process's own; the 1-minute load average where /proc is missing).
- `choose_threads` gives a Simulation whose thread count was not set
  (``threads=None``) more than one thread only where the free cores, the number
  of force chunks and the process's Numba limit all allow it and a short timed
  probe of the scene (on a copy: the scene itself does not move) runs faster on
  them than on one; otherwise one thread. Results are bit-for-bit the same on
  any number of threads, so the choice changes only the time a run takes.
"""

from __future__ import annotations

import copy
import logging
import math
import os
import statistics
import time
from collections.abc import Callable

log = logging.getLogger(__name__)

#: the order in which Numba tries the threading layers (the first that loads is used)
LAYER_PRIORITY = ("omp", "workqueue", "tbb")
#: OpenMP's threads sleep at once when they run out of work, instead of spinning
#: for a while (GNU OpenMP's default): a spinning thread holds a core that the
#: thread with the work left, or another process, needs; on a loaded machine
#: that made 2 threads 25-90 times slower than 1 (BENCHMARKS.md)
OMP_WAIT_POLICY = "PASSIVE"
#: more than one thread only when the probe measures at least this speed-up: a tie
#: within the probe's noise goes to one thread, which a core that turns busy later
#: slows down least
MIN_SPEED_UP = 1.1
#: seconds one timed block of the probe aims at
PROBE_BLOCK_S = 0.02
#: timed blocks per thread count, taken in turn (1, N, 1, N, ...); the best of each counts
PROBE_ROUNDS = 3


def configure_layer() -> None:
    """Make Numba try `LAYER_PRIORITY` in order, unless the user named a layer or
    an order, and make OpenMP's idle threads sleep (OMP_WAIT_POLICY=PASSIVE)
    unless the user set a policy. Works through the environment, so that
    spawned workers (the process pool, Dask workers) and Numba's own reloads of
    its configuration agree; OpenMP reads it when Numba first loads it."""
    os.environ.setdefault("OMP_WAIT_POLICY", OMP_WAIT_POLICY)
    import numba

    if "NUMBA_THREADING_LAYER" in os.environ or numba.config.THREADING_LAYER != "default":
        return  # a layer named in the environment or set in numba.config by the caller
    os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", " ".join(LAYER_PRIORITY))
    numba.config.reload_config()


def set_threads(threads: int) -> int:
    """Make Numba's parallel kernels, called from this thread, use ``threads``
    threads (at most the process's NUMBA_NUM_THREADS); returns the number set.
    Each worker of a study (a pool process, a Dask worker's task) calls it, so
    that nothing starts a thread per core beside the other workers."""
    import numba

    n = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


def allowed_cores() -> int:
    """The cores this process may run on (its CPU affinity)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _runnable_tasks() -> int:
    """Runnable tasks on the machine now (including this one), from /proc/stat."""
    with open("/proc/stat") as f:
        for line in f:
            if line.startswith("procs_running"):
                return int(line.split()[1])
    raise OSError("no procs_running in /proc/stat")


def _own_running_threads() -> int:
    """This process's threads that are running or runnable now."""
    running = 0
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                stat = f.read()
        except OSError:  # the thread ended meanwhile
            continue
        if stat[stat.rindex(")") + 2] == "R":
            running += 1
    return running


def busy_cores(samples: int = 5, interval: float = 0.01) -> float:
    """Cores that other processes keep busy now: the median over a few samples of
    the runnable tasks less this process's own (the 1-minute load average where
    /proc cannot be read)."""
    try:
        counts = []
        for k in range(samples):
            if k:
                time.sleep(interval)
            counts.append(_runnable_tasks() - _own_running_threads())
        return max(0.0, float(statistics.median(counts)))
    except (OSError, ValueError):
        try:
            return max(0.0, os.getloadavg()[0])
        except OSError:
            return 0.0


def free_cores(allowed: int | None = None, busy: float | None = None) -> int:
    """Cores of this process's affinity that no other process keeps busy (at least 1)."""
    allowed = allowed_cores() if allowed is None else allowed
    busy = busy_cores() if busy is None else busy
    return max(1, min(allowed, allowed - int(math.floor(busy + 0.5))))


def candidate_threads(free: int, chunks: int, limit: int) -> int:
    """The most threads that can help: no more than the free cores, the force
    chunks (the unit of the parallel force sums) and the process's Numba limit."""
    return max(1, min(free, chunks, limit))


def speed_up_pays(t_one: float, t_many: float) -> bool:
    """Whether the probe's times (one thread, several) justify several threads."""
    return t_many > 0 and t_one / t_many >= MIN_SPEED_UP


def probe(step: Callable[[int, int], None], threads: int) -> tuple[float, float]:
    """Best seconds per step on 1 and on ``threads`` threads, from blocks of steps
    taken in turn. ``step(n_steps, n_threads)`` advances a scratch scene."""
    step(1, threads)  # start the thread pool outside the timing
    t0 = time.perf_counter()
    step(2, 1)
    per_step = max((time.perf_counter() - t0) / 2, 1e-7)
    n = int(min(200, max(2, PROBE_BLOCK_S / per_step)))
    best = {1: math.inf, threads: math.inf}
    for _ in range(PROBE_ROUNDS):
        for t in (1, threads):
            t0 = time.perf_counter()
            step(n, t)
            best[t] = min(best[t], (time.perf_counter() - t0) / n)
    return best[1], best[threads]


def choose_threads(sim, limit: int | None = None, free: int | None = None) -> int:
    """The thread count for a Simulation that was given none (see the module's
    docstring); logs the figures behind the choice."""
    import numba

    limit = numba.get_num_threads() if limit is None else limit
    chunks = int(sim.chunk_end.shape[0])
    if min(chunks, limit) <= 1:  # no need to look at the machine
        return 1
    free = free_cores() if free is None else free
    n = candidate_threads(free, chunks, limit)
    if n <= 1:
        log.debug("1 thread (free cores %d, chunks %d, limit %d)", free, chunks, limit)
        return 1
    scratch = copy.deepcopy(sim)

    def step(n_steps: int, n_threads: int) -> None:
        scratch.threads = n_threads
        scratch._with_threads(lambda: scratch._run(n_steps))

    try:
        t_one, t_many = probe(step, n)
    except Exception as exc:  # noqa: BLE001 - the run itself will say what is wrong
        log.debug("thread probe failed (%s): 1 thread", exc)
        return 1
    chosen = n if speed_up_pays(t_one, t_many) else 1
    log.info("threads: %d (probe: %.3g ms/step on 1, %.3g on %d; free cores %d)", chosen,
             t_one * 1e3, t_many * 1e3, n, free)
    return chosen
