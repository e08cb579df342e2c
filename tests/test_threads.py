"""Thread counts: free cores, the start-up probe, the threading layer, and TBB."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import numpy as np
import pytest

import helpers
from dem_size import threads

STATE = ("x", "v", "theta", "w", "force", "torque", "bond_kappa", "bond_state", "pair_us",
         "platen_slots")


# free cores ---------------------------------------------------------------------------
def test_free_cores_subtracts_busy_cores_from_the_affinity():
    assert threads.free_cores(allowed=2, busy=0.0) == 2
    assert threads.free_cores(allowed=2, busy=1.0) == 1      # the other core busy
    assert threads.free_cores(allowed=2, busy=0.4) == 2      # rounds to the nearest core
    assert threads.free_cores(allowed=2, busy=0.6) == 1
    assert threads.free_cores(allowed=2, busy=7.0) == 1      # never below one
    assert threads.free_cores(allowed=8, busy=2.6) == 5
    assert threads.free_cores(allowed=1, busy=0.0) == 1


def test_allowed_cores_is_the_affinity(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3}, raising=False)
    assert threads.allowed_cores() == 1
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 5}, raising=False)
    assert threads.free_cores(busy=1.0) == 3


def test_busy_cores_are_the_runnable_tasks_of_others(monkeypatch):
    samples = iter([3, 4, 3, 9, 3])  # the median ignores a passing burst
    monkeypatch.setattr(threads, "_runnable_tasks", lambda: next(samples))
    monkeypatch.setattr(threads, "_own_running_threads", lambda: 1)
    assert threads.busy_cores(interval=0.0) == 2.0
    monkeypatch.setattr(threads, "_runnable_tasks", lambda: 1)
    assert threads.busy_cores(interval=0.0) == 0.0  # only this process runs


def test_busy_cores_fall_back_to_the_load_average(monkeypatch):
    def missing():
        raise OSError("no /proc")
    monkeypatch.setattr(threads, "_runnable_tasks", missing)
    monkeypatch.setattr(os, "getloadavg", lambda: (1.3, 0.5, 0.2))
    assert threads.busy_cores(interval=0.0) == 1.3
    assert threads.free_cores(allowed=2) == 1


def test_this_process_counts_itself_running():
    # the reading thread itself is running; the machine runs at least that
    assert threads._own_running_threads() >= 1
    assert threads._runnable_tasks() >= 1


# the choice -----------------------------------------------------------------------------
def test_candidate_is_capped_by_free_cores_chunks_and_limit():
    assert threads.candidate_threads(free=2, chunks=1, limit=2) == 1  # one force chunk
    assert threads.candidate_threads(free=2, chunks=6, limit=2) == 2
    assert threads.candidate_threads(free=1, chunks=6, limit=2) == 1
    assert threads.candidate_threads(free=8, chunks=6, limit=4) == 4
    assert threads.candidate_threads(free=8, chunks=3, limit=8) == 3


def test_fallback_to_one_thread_unless_the_speed_up_pays():
    assert threads.speed_up_pays(1.0, 0.5)        # 2x faster
    assert not threads.speed_up_pays(1.0, 2.0)    # slower: the oversubscribed case
    assert not threads.speed_up_pays(1.0, 1.0)    # a tie
    assert not threads.speed_up_pays(1.0, 1 / 1.05)  # within the probe's noise
    assert threads.speed_up_pays(1.0, 1 / 1.1)


class FakeClock:
    """A perf_counter that only the fake steps advance."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        return self.now

    def sleep(self, s):
        self.now += s


def test_probe_times_both_counts_in_turn(monkeypatch):
    clock = FakeClock()
    monkeypatch.setattr(threads, "time", clock)
    calls = []
    cost = {1: 1e-3, 2: 4e-3}  # seconds per step: 2 threads are 4x slower

    def step(n, t):
        calls.append((n, t))
        clock.now += n * cost[t] * (1.5 if len(calls) == 3 else 1.0)  # one slow block
    t_one, t_two = threads.probe(step, 2)
    assert (t_one, t_two) == (pytest.approx(1e-3), pytest.approx(4e-3))  # the best blocks
    assert calls[:2] == [(1, 2), (2, 1)]  # the pool started, then the step timed on 1 thread
    timed = calls[2:]
    assert [t for _, t in timed] == [1, 2] * threads.PROBE_ROUNDS
    # blocks of about PROBE_BLOCK_S on 1 thread, the same for both counts
    assert all(n == round(threads.PROBE_BLOCK_S / 1e-3) for n, _ in timed)
    assert not threads.speed_up_pays(t_one, t_two)


def test_choose_threads_falls_back_when_the_probe_finds_no_speed_up(monkeypatch):
    sim = helpers.breaking_block(threads=None)
    assert sim.chunk_end.shape[0] > 2
    monkeypatch.setattr(threads, "probe", lambda step, n: (1.0, 1.3))
    assert threads.choose_threads(sim, limit=2, free=2) == 1
    monkeypatch.setattr(threads, "probe", lambda step, n: (1.0, 0.55))
    assert threads.choose_threads(sim, limit=2, free=2) == 2
    # no probe where only one core is free or the scene has one chunk
    monkeypatch.setattr(threads, "probe", lambda step, n: pytest.fail("probed"))
    assert threads.choose_threads(sim, limit=2, free=1) == 1
    one_chunk = helpers.breaking_block(threads=None, chunk_particles=10_000)
    assert threads.choose_threads(one_chunk, limit=2, free=2) == 1


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 Numba threads")
def test_the_probe_leaves_the_scene_alone_and_results_stay_identical(monkeypatch):
    """threads=None with the probe run for real (2 free cores assumed) gives the
    numbers of 1 thread, whatever count it chose."""
    monkeypatch.setattr(threads, "free_cores", lambda: 2)
    probed = []
    real = threads.probe
    monkeypatch.setattr(threads, "probe", lambda step, n: probed.append(n) or real(step, n))
    auto = helpers.breaking_block(threads=None)
    before = {k: getattr(auto, k).copy() for k in STATE}
    chosen = threads.choose_threads(auto, limit=2)
    assert probed == [2] and chosen in (1, 2)
    for k in STATE:  # the probe ran on a copy
        np.testing.assert_array_equal(getattr(auto, k), before[k], err_msg=k)
    auto.run(600)
    assert auto.threads in (1, 2)
    one = helpers.breaking_block(threads=1)
    one.run(600)
    for k in STATE:
        np.testing.assert_array_equal(getattr(auto, k), getattr(one, k), err_msg=k)


def test_set_threads_caps_at_the_process_limit():
    old = numba.get_num_threads()
    try:
        assert threads.set_threads(1) == 1 and numba.get_num_threads() == 1
        assert threads.set_threads(10_000) == numba.config.NUMBA_NUM_THREADS
        assert threads.set_threads(0) == 1
    finally:
        numba.set_num_threads(old)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 Numba threads")
def test_a_dask_task_runs_on_the_threads_of_its_run(monkeypatch):
    """A Dask worker's thread starts at Numba's default (a thread per core)."""
    from types import SimpleNamespace

    from dem_size.batch import runner
    seen = []
    monkeypatch.setattr(runner, "execute_run",
                        lambda task: seen.append(numba.get_num_threads()) or "outcome")
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        assert runner._execute_on_dask(SimpleNamespace(threads=1)) == "outcome"
        assert seen == [1]
    finally:
        numba.set_num_threads(old)


# the threading layer ----------------------------------------------------------------------
def test_a_layer_the_user_names_is_kept(monkeypatch):
    monkeypatch.setenv("NUMBA_THREADING_LAYER", "workqueue")
    monkeypatch.delenv("NUMBA_THREADING_LAYER_PRIORITY", raising=False)
    threads.configure_layer()
    assert "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ
    monkeypatch.delenv("NUMBA_THREADING_LAYER")
    monkeypatch.setenv("NUMBA_THREADING_LAYER_PRIORITY", "workqueue omp tbb")
    threads.configure_layer()
    assert os.environ["NUMBA_THREADING_LAYER_PRIORITY"] == "workqueue omp tbb"


TESTS = Path(__file__).resolve().parent

SCRIPT = textwrap.dedent("""
    import json, sys, time
    sys.path.insert(0, {tests!r})
    import numba, numpy as np
    import helpers
    t0 = time.perf_counter()
    out = {{}}
    sims = {{}}
    for t in {counts!r}:
        sim = helpers.breaking_block(threads=t)
        sim.run(1000)
        sims[t] = sim
    ref = sims[1]
    out["identical"] = all(np.array_equal(getattr(ref, k), getattr(s, k))
                           for s in sims.values() for k in ("x", "v", "w", "bond_state"))
    out["layer"] = numba.threading_layer()
    out["auto_threads"] = sims[None].threads if None in sims else None
    out["seconds"] = time.perf_counter() - t0
    print(json.dumps(out))
""")


def run_child(env_extra: dict, counts, timeout: float) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")}
    env.update(env_extra)
    env["NUMBA_NUM_THREADS"] = "2"
    proc = subprocess.run([sys.executable, "-c", SCRIPT.format(tests=str(TESTS), counts=counts)],
                          env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0 or "threading layer" in proc.stderr, proc.stderr[-2000:]
    if proc.returncode:
        pytest.skip(f"the layer could not load: {proc.stderr.strip().splitlines()[-1]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_default_layer_is_not_tbb():
    """Numba's own order tries TBB first; ours takes OpenMP, else the workqueue."""
    env = {"LD_LIBRARY_PATH": os.pathsep.join(
        p for p in (str(Path(sys.prefix) / "lib"), os.environ.get("LD_LIBRARY_PATH")) if p)}
    out = run_child(env, (1, 2), timeout=120)
    assert out["layer"] in ("omp", "workqueue")
    assert out["identical"]


def tbb_installed() -> bool:
    """The tbb package (its wheel has no Python module to import) or a libtbb."""
    import ctypes
    import importlib.metadata
    try:
        importlib.metadata.version("tbb")
        return True
    except importlib.metadata.PackageNotFoundError:
        pass
    try:
        ctypes.CDLL("libtbb.so.12")
        return True
    except OSError:
        return False


def test_two_threads_under_tbb_finish_in_bounded_time():
    """TBB, where it is installed (pip install tbb), on 2 threads and on the
    automatic count: the run ends well within the bound, with the numbers of 1
    thread. The pip wheel puts libtbb in <prefix>/lib, outside the loader's path."""
    if not tbb_installed():
        pytest.skip("TBB is not installed (pip install tbb)")
    env = {"NUMBA_THREADING_LAYER": "tbb",
           "LD_LIBRARY_PATH": os.pathsep.join(
               p for p in (str(Path(sys.prefix) / "lib"), os.environ.get("LD_LIBRARY_PATH"))
               if p)}
    out = run_child(env, (1, 2, None), timeout=120)
    assert out["layer"] == "tbb"
    assert out["identical"]
    assert out["auto_threads"] in (1, 2)


# cores a study leaves idle, taken up by a run in flight (batch.execute.ThreadGrant) ------
def _spare(n):
    import multiprocessing
    value = multiprocessing.get_context("spawn").Value("i", 0)
    value.value = n
    return value


def _grant_every_sample(spare, limit=2):
    from dem_size.batch.execute import ThreadGrant
    return ThreadGrant(spare, limit=limit, every=1)


def test_a_grant_takes_the_spare_core_where_the_probe_finds_it_faster(monkeypatch):
    from dem_size.batch import execute
    offered = []
    monkeypatch.setattr(execute, "choose_threads",
                        lambda sim, limit, free: offered.append((limit, free)) or limit)
    sim = helpers.breaking_block(threads=1)
    spare = _spare(1)
    grant = _grant_every_sample(spare)
    assert grant.observe(sim, None) is None
    assert offered == [(2, 2)] and sim.threads == 2
    assert spare.value == 0 and grant.granted == 1 and grant.granted_step == sim.step_count
    grant.observe(sim, None)  # at its limit: asks no more
    assert offered == [(2, 2)] and grant.done
    grant.release()
    assert spare.value == 1 and grant.taken == 0
    grant.release()  # once only
    assert spare.value == 1


def test_a_grant_gives_the_core_back_when_more_threads_do_not_pay(monkeypatch):
    from dem_size.batch import execute
    calls = []
    monkeypatch.setattr(execute, "choose_threads",
                        lambda sim, limit, free: calls.append(limit) or 1)
    sim = helpers.breaking_block(threads=1)
    spare = _spare(1)
    grant = _grant_every_sample(spare)
    grant.observe(sim, None)
    assert sim.threads == 1 and spare.value == 1 and grant.granted == 0 and grant.done
    grant.observe(sim, None)  # asks no more
    assert calls == [2]


def test_a_grant_waits_for_a_spare_core_and_samples_only_every_few(monkeypatch):
    from dem_size.batch import execute
    from dem_size.batch.execute import ThreadGrant
    monkeypatch.setattr(execute, "choose_threads", lambda sim, limit, free: limit)
    sim = helpers.breaking_block(threads=1)
    spare = _spare(0)
    grant = ThreadGrant(spare, limit=2, every=3)
    for _ in range(6):
        grant.observe(sim, None)
    assert sim.threads == 1 and not grant.done  # nothing idle yet
    spare.value = 1  # a run of the study ended
    grant.observe(sim, None)
    grant.observe(sim, None)
    assert sim.threads == 1  # not a sample it looks at
    grant.observe(sim, None)
    assert sim.threads == 2 and spare.value == 0


def test_a_failing_grant_never_stops_the_run():
    class Broken:
        def get_lock(self):
            raise RuntimeError("no lock")
    sim = helpers.breaking_block(threads=1)
    grant = _grant_every_sample(Broken())
    assert grant.observe(sim, None) is None and grant.done and sim.threads == 1


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 Numba threads")
def test_threads_taken_up_mid_run_give_the_numbers_of_one_thread(monkeypatch):
    """The grant's probe for real, then the rest of the run on what it chose."""
    from dem_size.batch import execute
    monkeypatch.setattr(execute, "choose_threads",
                        lambda sim, limit, free: threads.choose_threads(sim, limit, free))
    grown = helpers.breaking_block(threads=1)
    grown.run(300)
    spare = _spare(1)
    grant = _grant_every_sample(spare)
    grant.observe(grown, None)
    assert grown.threads in (1, 2) and spare.value + grant.taken == 1
    grown.threads = 2  # whatever the probe chose, the rest runs on 2
    grown.run(300)
    one = helpers.breaking_block(threads=1)
    one.run(600)
    assert int(one.bond_state.astype(bool).sum()) > 0  # bonds broke: contacts in play
    for k in STATE:
        np.testing.assert_array_equal(getattr(grown, k), getattr(one, k), err_msg=k)
