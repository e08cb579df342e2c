"""`dem-size run`: execute a study's runs and keep its results folder whole.

The parent process holds the folder's lock and writes every file in it; workers
(a local process pool, or Dask workers) only compute and send back results. A
run counts as done when its run file exists: the file is written under a
temporary name and renamed into place, so a study killed at any moment -- by
SIGINT, SIGTERM or SIGKILL -- loses at most the runs still in flight and leaves
no half-written file, and running it again does what is left.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import dataclasses
import json
import logging
import multiprocessing
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..config.study import RunSpec, Study, estimated_cost
from ..store.folder import (failed_path, run_path, runs_dir, stale_temporaries, write_atomic,
                            write_plan)
from ..store.runfile import ResultError, write_run
from ..store.summary import counts, run_file_readable, stray_runs, write_summary
from .estimate import packing_file
from .execute import RunOutcome, RunTask, execute_run, warm_kernels
from .lock import StudyLock

log = logging.getLogger("dem_size.run")

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_LOCKED = 0, 1, 2, 3
# the summary is rewritten after a finished run at most this often [s] (and at the end)
SUMMARY_INTERVAL_S = 5.0


class ClusterLost(RuntimeError):
    """The Dask scheduler went away: the runs not finished stay missing."""


class Interrupted(Exception):
    """SIGINT or SIGTERM reached the study: stop, keep what is done."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.exit_code = 128 + signum


@dataclass
class RunOptions:
    out: Path | None = None          # results folder (default results/<name>)
    workers: int | None = None       # default: cores / threads_per_run
    threads_per_run: int = 1
    scheduler: str | None = None     # None: local process pool; 'local-dask'; tcp://HOST:PORT
    retry_failed: bool = False
    wait: bool = False               # wait for another run holding the folder
    quiet: bool = False
    progress: bool | None = None     # None: when stderr is a terminal and not quiet
    cache_dir: str | None = None     # packing cache


@dataclass
class StudyOutcome:
    results: Path
    planned: int
    skipped: int      # already done before this run
    done: int         # done in this run
    failed: int       # failed in this run
    summary: dict     # counts of the whole folder: done / failed / missing
    exit_code: int


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def results_folder(study: Study, out: Path | None) -> Path:
    return Path(out) if out is not None else Path("results") / study.name


def plan_record(study: Study) -> dict:
    """plan.json: the study's runs in order, what `collect` and `report` read."""
    runs = []
    for spec in study.runs:
        n, steps = estimated_cost(spec, study.material)
        runs.append({"run_id": spec.run_id(study.material), **dataclasses.asdict(spec),
                     "height_mm": spec.height_mm, "estimated_particles": n,
                     "estimated_steps": steps})
    return {"study": study.name, "study_file": str(Path(study.path).resolve()),
            "material_file": study.material.source, "material": study.material.data,
            "runs": runs}


# --- signals -------------------------------------------------------------------

class _Signals:
    """SIGINT and SIGTERM raise Interrupted in the parent, except while a file is
    being put into place (`critical`), where they wait until it is."""

    def __init__(self):
        self.pending: int | None = None
        self.depth = 0
        self.saved = {}

    def _handler(self, signum, frame):
        if self.depth:
            self.pending = signum
        else:
            raise Interrupted(signum)

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            self.saved[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc):
        for s, h in self.saved.items():
            signal.signal(s, h)

    @contextlib.contextmanager
    def critical(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
            if not self.depth and self.pending is not None:
                signum, self.pending = self.pending, None
                raise Interrupted(signum)


def _worker_init(threads: int, spare=None) -> None:
    """In each pool worker: the parent alone answers Ctrl-C, the worker dies with
    the parent (even when the parent is SIGKILLed), Numba uses ``threads``, and
    the runs take up the cores ``spare`` counts (`execute.ThreadGrant`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the parent died before prctl took effect
            os._exit(1)
    from ..threads import set_threads
    from . import execute
    set_threads(threads)
    execute.SPARE_CORES = spare


# --- the study -------------------------------------------------------------------

class _Study:
    """The parent's bookkeeping of one `dem-size run`."""

    def __init__(self, study: Study, results: Path, options: RunOptions, signals: _Signals):
        self.study, self.results, self.options, self.signals = study, results, options, signals
        self.ids = {spec: spec.run_id(study.material) for spec in study.runs}
        self.cost = {spec: (lambda n, s: n * s)(*estimated_cost(spec, study.material))
                     for spec in study.runs}
        self.n_done = self.n_failed = 0
        self.cost_done = 0.0
        self.running: set[RunSpec] = set()
        self.t0 = time.perf_counter()
        self.bar = None
        self.total = 0
        self.todo_cost = 0.0
        self.summary_written = 0.0
        self.capacity = 1  # runs that can run at once

    # files
    def to_do(self) -> tuple[list[RunSpec], int, int]:
        """The runs to do now, and how many are done and failed from before."""
        todo, done, failed = [], 0, 0
        for spec in self.study.runs:
            run_id = self.ids[spec]
            path = run_path(self.results, run_id)
            if path.exists() and not run_file_readable(path):
                # cut short by a crash of the disk or the machine: set it aside, run again
                aside = path.with_name(path.name + ".corrupt")
                os.replace(path, aside)
                log.warning("run file %s cannot be read; moved to %s and run again", path, aside)
                # also with --quiet: a file moved aside is news for the person
                print(f"run file {path} is incomplete; moved to {aside} and run again",
                      file=sys.stderr, flush=True)
            if path.exists():
                done += 1
            elif failed_path(self.results, run_id).exists() and not self.options.retry_failed:
                failed += 1
            else:
                todo.append(spec)
        # the longest runs first, so that the last minutes are not one long run
        todo.sort(key=lambda s: -self.cost[s])
        return todo, done, failed

    def record(self, spec: RunSpec, outcome: RunOutcome) -> None:
        """Put a finished run's file in place and refresh the summary."""
        run_id = self.ids[spec]
        self.running.discard(spec)
        error = outcome.error
        with self.signals.critical():
            if outcome.ok:
                try:
                    write_run(run_path(self.results, run_id), outcome.result, outcome.config_yaml,
                              spec.seed)
                except (ResultError, OSError) as exc:
                    error = f"{type(exc).__name__}: {exc}"
                else:
                    failed_path(self.results, run_id).unlink(missing_ok=True)
            if error:
                record = {"run_id": run_id, "spec": {**dataclasses.asdict(spec),
                                                     "height_mm": spec.height_mm},
                          "error": error, "traceback": outcome.detail, "worker": outcome.worker,
                          "wall_s": outcome.wall_s,
                          "finished": time.strftime("%Y-%m-%d %H:%M:%S %Z")}
                write_atomic(failed_path(self.results, run_id), json.dumps(record, indent=1))
            if time.perf_counter() - self.summary_written > SUMMARY_INTERVAL_S:
                write_summary(self.results)
                self.summary_written = time.perf_counter()
        if error:
            self.todo_cost -= self.cost[spec]  # a failed run is no progress
        else:
            self.cost_done += self.cost[spec]
        label = (f"D {spec.diameter_mm:g} mm, H/D {spec.aspect_ratio:g}, "
                 f"friction {spec.end_friction}, seed {spec.seed}"
                 + ("" if spec.preparation == "cast" else f", {spec.preparation}")
                 + (f", confinement {spec.confinement_mpa:g} MPa" if spec.confinement_mpa
                    else ""))
        finished = self.n_done + self.n_failed + 1
        if error:
            self.n_failed += 1
            log.error("run %s (%s) failed after %.1f s on %s: %s", run_id, label, outcome.wall_s,
                      outcome.worker, error)
            if outcome.detail:
                log.info("traceback of run %s:\n%s", run_id, outcome.detail.rstrip())
            self.say(f"[{finished}/{self.total}] FAILED {run_id} ({label}): {error}")
        else:
            self.n_done += 1
            a = outcome.result.attrs
            text = (f"peak {a['peak_stress_mpa']:.2f} MPa at strain {a['peak_strain']:.5f}, "
                    f"modulus {a['modulus_gpa']:.1f} GPa, {a['n_particles']} particles, "
                    f"{outcome.wall_s:.1f} s")
            log.info("run %s (%s) done on %s (%s thread(s)): %s", run_id, label, outcome.worker,
                     a.get("threads", "?"), text)
            self.say(f"[{finished}/{self.total}] done {run_id} ({label}): {text}")
        self.update_bar()

    # display
    def say(self, text: str) -> None:
        if self.options.quiet:
            return
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr, flush=True)

    def open_bar(self, total: int) -> None:
        self.total = total
        show = self.options.progress
        if show is None:
            show = not self.options.quiet and sys.stderr.isatty()
        self.t0 = time.perf_counter()  # the estimate counts from the first run on
        if show and total:
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True,
                            bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} runs [{elapsed}{postfix}]")
            self.update_bar(count=False)

    def update_bar(self, count: bool = True) -> None:
        if self.bar is None:
            return
        if count:
            self.bar.update(1)
        left = self.time_left()
        left = "time left: after the first run" if left is None else (
            f"about {left / 60:.0f} min left" if left >= 90 else f"about {left:.0f} s left")
        self.bar.set_postfix_str(f"running {len(self.running)}, failed {self.n_failed}, {left}")

    def time_left(self) -> float | None:
        """Seconds left: the estimated cost (particle-steps) still to run over
        the rate the finished runs achieved, less the part of the runs in flight
        that has already run (taken as half of them)."""
        if self.cost_done <= 0:
            return None
        elapsed = time.perf_counter() - self.t0
        rate = self.cost_done / elapsed  # with `capacity` runs at a time
        flying = sum(self.cost[s] for s in self.running)
        left = self.todo_cost - self.cost_done - 0.5 * flying
        return max(0.0, left / rate)

    def close_bar(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _terminate_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Stop a process pool now: cancel what has not started, kill the workers."""
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.kill()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(timeout=5)


def next_run(queue: list[RunSpec], packing: dict[RunSpec, Path], making: set[Path]) -> int:
    """The index in ``queue`` of the run to start next: the first whose packing
    (``packing``: its file in the cache) no run in flight is still making
    (``making``; a packing is made once its file exists), else the first. A
    run that shares a packing with a run that makes it would wait on the
    cache's lock, its core idle: the runs after it go first."""
    for k, spec in enumerate(queue):
        if packing[spec] not in making or packing[spec].exists():
            return k
    return 0


def run_threads(free: int, left: int, per_run: int, limit: int) -> int:
    """The threads of a run about to start: ``per_run`` (--threads-per-run), or,
    when the ``left`` runs still to start (this one included) leave some of the
    ``free`` cores idle, an even share of them, the remainder going to the
    first (the longest: the runs start longest first); at most ``limit``
    (the machine's cores, Numba's limit). Results are the same bit for bit
    on any number of threads (`dem_size.threads`), only the time changes."""
    if left * per_run >= free:
        return per_run
    return max(per_run, min(limit, -(-free // left)))


def _run_local(state: _Study, todo: list[RunSpec], tasks: dict, workers: int,
               budget: int | None = None) -> None:
    """A spawn-started process pool, kept ``workers`` runs in flight on at most
    ``budget`` cores (default workers x threads per run): when fewer runs are
    left to start than cores idle, the last runs get more threads
    (`run_threads`), and once none is left to start, the cores that runs
    leave as they end go to the runs still in flight (`execute.ThreadGrant`,
    through a shared counter of spare cores). When a worker process dies (killed, out of memory, a crash
    in native code), the pool breaks and every run in flight with it comes back
    unfinished; those runs are then run again one at a time, so that the run
    that kills its worker is recorded as failed and the others are not."""
    import numba

    per_run = max(1, int(state.options.threads_per_run))
    budget = workers * per_run if budget is None else max(budget, per_run)
    limit = max(per_run, min(cores(), numba.config.NUMBA_NUM_THREADS))
    context = multiprocessing.get_context("spawn")
    packing = {s: packing_file(s, state.study.material, state.options.cache_dir) for s in todo}
    queue = list(todo)
    suspects: list[RunSpec] = []
    while queue or suspects:
        alone = bool(suspects)
        size = 1 if alone else workers
        spare = context.Value("i", 0)  # cores idle with no run left to start
        pool = cf.ProcessPoolExecutor(max_workers=size, mp_context=context,
                                      initializer=_worker_init,
                                      initargs=(state.options.threads_per_run, spare))
        flying: dict[cf.Future, RunSpec] = {}
        threads: dict[cf.Future, int] = {}
        broken = False
        lending = False  # whether the idle cores are in ``spare``
        try:
            while (suspects if alone else queue) or flying:
                source = suspects if alone else queue
                while (source and len(flying) < size and not broken
                       and budget - sum(threads.values()) >= per_run):
                    free = budget - sum(threads.values())
                    k = 0 if alone else next_run(source, packing,
                                                 {packing[s] for s in flying.values()})
                    task = dataclasses.replace(
                        tasks[source[k]], threads=per_run if alone else
                        run_threads(free, len(source), per_run, limit))
                    spec = source.pop(k)
                    try:
                        future = pool.submit(execute_run, task)
                    except cf.process.BrokenProcessPool:
                        source.insert(k, spec)
                        broken = True
                        break
                    flying[future] = spec
                    threads[future] = task.threads
                    state.running.add(spec)
                if not flying:
                    break
                if not alone and not queue and not lending:
                    lending = True  # nothing left to start: the idle cores are the runs'
                    with spare.get_lock():
                        spare.value += max(0, budget - sum(threads.values()))
                state.update_bar(count=False)
                finished, _ = cf.wait(flying, timeout=2.0, return_when=cf.FIRST_COMPLETED)
                for future in finished:
                    spec = flying.pop(future)
                    if lending:
                        with spare.get_lock():
                            spare.value += threads.pop(future)
                    else:
                        threads.pop(future)
                    try:
                        outcome = future.result()
                    except cf.process.BrokenProcessPool:
                        broken = True
                        state.running.discard(spec)
                        if alone:
                            state.record(spec, RunOutcome(
                                tasks[spec].run_id, None, "",
                                "the worker process died during this run (killed, out of "
                                "memory, or a crash in native code)", "", 0.0, "?"))
                        else:
                            log.warning("run %s: a worker process died while it ran; it runs "
                                        "again on its own", tasks[spec].run_id)
                            suspects.append(spec)
                    except Exception as exc:  # noqa: BLE001 - e.g. a result that cannot be unpickled
                        state.record(spec, RunOutcome(tasks[spec].run_id, None, "",
                                                      f"{type(exc).__name__}: {exc}", "", 0.0, "?"))
                    else:
                        state.record(spec, outcome)
                if broken and not flying:
                    break
        except BaseException:
            _terminate_pool(pool)
            raise
        if broken:
            _terminate_pool(pool)
        else:
            pool.shutdown(wait=True)


def _execute_on_dask(task: RunTask) -> RunOutcome:
    """`execute_run` in a Dask worker, on the run's threads: a worker's thread
    starts at Numba's default (a thread per core), which the other workers'
    runs would oversubscribe."""
    from ..threads import set_threads
    set_threads(task.threads)
    return execute_run(task)


def _run_dask(state: _Study, todo: list[RunSpec], tasks: dict, workers: int) -> None:
    """The same runs on a Dask cluster: an existing one (tcp://HOST:PORT) or a
    LocalCluster of ``workers`` single-threaded processes. A run whose worker
    died (KilledWorker) is recorded as failed; losing the scheduler is not a
    failure of the runs: they stay missing, and ClusterLost is raised."""
    from distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    scheduler = state.options.scheduler
    cluster = None
    if scheduler == "local-dask":
        # the workers inherit an ignored SIGINT: Ctrl-C is the parent's to answer
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
        finally:
            signal.signal(signal.SIGINT, previous)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="30s")
        except OSError as exc:
            raise ClusterLost(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
    log.info("Dask scheduler %s", client.scheduler.address)
    futures = {}
    try:
        state.capacity = max(1, sum(client.nthreads().values()))
        for spec in todo:
            future = client.submit(_execute_on_dask, tasks[spec], pure=False,
                                   key=f"dem-size-run-{tasks[spec].run_id}-{os.getpid()}",
                                   priority=int(state.cost[spec] // 1e6))
            futures[future] = spec
        state.running = set(todo[:state.capacity])
        for future in as_completed(list(futures)):
            spec = futures[future]
            try:
                outcome = future.result()
            except KilledWorker as exc:
                outcome = RunOutcome(tasks[spec].run_id, None, "",
                                     f"the Dask workers running this run died: {exc}")
            except Exception as exc:  # cancelled, connection lost: the cluster is gone
                raise ClusterLost(f"lost the Dask cluster {scheduler} "
                                  f"({type(exc).__name__}: {exc})") from None
            state.record(spec, outcome)
            left = [s for f, s in futures.items() if not f.done()]
            state.running = set(left[:state.capacity])
    finally:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()


def _log_to(results: Path) -> logging.Handler:
    handler = logging.FileHandler(results / "run.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s",
                                           "%Y-%m-%d %H:%M:%S"))
    handler.setLevel(logging.INFO)
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    return handler


def run_study(study: Study, options: RunOptions) -> StudyOutcome:
    """Run what is left of a study; see the module's docstring. Raises
    FolderLocked when another process writes the folder (and not ``wait``),
    Interrupted on SIGINT / SIGTERM (after the workers are stopped)."""
    results = results_folder(study, options.out)
    threads = max(1, int(options.threads_per_run))
    runs_dir(results).mkdir(parents=True, exist_ok=True)
    with _Signals() as signals, StudyLock(
            results, options.wait,
            on_wait=lambda who: None if options.quiet else print(
                f"{results} is being written by {who}; waiting", file=sys.stderr)):
        handler = _log_to(results)
        try:
            return _run_locked(study, results, options, threads, signals)
        except Interrupted as exc:
            log.warning("stopped by %s; completed runs are kept, run the same command to "
                        "finish the rest", exc)
            raise
        finally:
            log.removeHandler(handler)
            handler.close()


def _run_locked(study: Study, results: Path, options: RunOptions, threads: int,
                signals: _Signals) -> StudyOutcome:
    for stale in stale_temporaries(runs_dir(results)) + stale_temporaries(results):
        stale.unlink(missing_ok=True)  # left by a process killed while writing
    write_plan(results, plan_record(study))
    state = _Study(study, results, options, signals)
    todo, done_before, failed_before = state.to_do()
    skipped = done_before + failed_before
    state.todo_cost = float(sum(state.cost[s] for s in todo))
    workers = options.workers or max(1, cores() // threads)
    budget = workers * threads  # cores the study may keep busy
    workers = max(1, min(workers, len(todo) or 1))
    where = options.scheduler or f"local pool of {workers} process(es)"
    before = f"{done_before} done before" + (
        f", {failed_before} failed before (--retry-failed runs them again)"
        if failed_before else "")
    log.info("study %s (%s): %d runs, %s, %d to run on %s, %d thread(s) per run", study.name,
             study.path, len(study.runs), before, len(todo), where, threads)
    for run_id in stray_runs(results):
        log.info("run file %s is not in the plan (an earlier version of the study); kept, "
                 "not summarised", run_id)
    state.say(f"study '{study.name}': {len(study.runs)} runs, {before}, {len(todo)} to run"
              + (f" on {where}" if todo else "") + f" -> {results}")
    if todo:
        tasks = {s: RunTask(state.ids[s], s, study.material, threads, options.cache_dir)
                 for s in todo}
        if not options.scheduler or options.scheduler == "local-dask":
            seconds = warm_kernels()  # compile once; workers then load the cache
            log.info("kernels ready in %.1f s", seconds)
        state.capacity = workers
        state.open_bar(len(todo))
        try:
            if options.scheduler:
                _run_dask(state, todo, tasks, workers)
            else:
                _run_local(state, todo, tasks, workers, budget)
        finally:
            state.close_bar()
            with signals.critical():
                write_summary(results)  # also when stopped: the summary is up to date
    table = write_summary(results)
    summary = counts(table)
    code = EXIT_OK if summary["done"] == len(study.runs) else EXIT_FAILED
    log.info("study %s: %d done, %d failed, %d missing -> %s", study.name, summary["done"],
             summary["failed"], summary["missing"], results / "summary.csv")
    return StudyOutcome(results, len(study.runs), skipped, state.n_done, state.n_failed,
                        summary, code)
