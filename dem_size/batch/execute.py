"""One run of a study as a worker executes it: the packing (from the cache), the
compression test, and the configuration its run file records.

Workers only compute. The process that holds the study's lock writes every file
of the results folder, so a folder has one writer, whichever scheduler (a local
process pool or a Dask cluster, possibly on other machines) ran the runs.
"""

from __future__ import annotations

import logging
import os
import socket
import tempfile
import time
import traceback
from dataclasses import dataclass

import yaml

from ..config.loading import FIXED_RATE, Loading, end_friction_setting, parse_end_friction
from ..config.material import Material
from ..config.study import RunSpec
from ..core import InstabilityError
from ..experiment.compression import run_compression
from ..experiment.observers import Observer
from ..experiment.protocol import TestResult
from ..experiment.triaxial import triaxial_loading
from ..specimen.cache import cached_packing
from ..specimen.generate import CAST, FIRE_GENERATOR
from ..specimen.wall_layer import wall_layer_of
from ..threads import allowed_cores, choose_threads

log = logging.getLogger(__name__)

#: the idle cores of a local study that its runs in flight may take up: a
#: multiprocessing.Value("i") shared by the runner and its pool's workers (set
#: in each worker by `runner._worker_init`); None elsewhere (a Dask worker, a
#: run outside a study)
SPARE_CORES = None


@dataclass(frozen=True)
class RunTask:
    """What a worker needs to execute one run (picklable)."""

    run_id: str
    spec: RunSpec
    material: Material
    threads: int = 1
    cache_dir: str | None = None


@dataclass
class RunOutcome:
    """A finished run: its result, or the error that stopped it."""

    run_id: str
    result: TestResult | None
    config_yaml: str
    error: str = ""      # one line; empty when the run succeeded
    detail: str = ""     # the traceback, for the log
    wall_s: float = 0.0
    worker: str = ""     # host:pid

    @property
    def ok(self) -> bool:
        return self.result is not None


class ThreadGrant(Observer):
    """A run in flight takes up cores that its study leaves idle.

    Once no run is left to start, the runner adds the threads of each run that
    ends to ``spare`` (and the cores idle then). Every ``every`` samples this
    observer claims what ``spare`` holds, up to ``limit`` threads for the run
    in all, and keeps the extra threads where `choose_threads`'s probe of the
    scene (on a copy) finds them faster; otherwise it gives them back and asks
    no more. `release` returns what it took (`execute_run` calls it however
    the run ends). The numbers are the same bit for bit on any number of
    threads (`dem_size.threads`): only the time changes. It never raises: a
    grant that fails leaves the run on the threads it has."""

    def __init__(self, spare, limit: int, every: int = 5):
        self.spare, self.limit, self.every = spare, int(limit), max(1, int(every))
        self.taken = 0          # cores taken from ``spare`` and not yet given back
        self.granted = 0        # extra threads the run got, in all
        self.granted_step = -1  # the step at which it last got some
        self.samples = 0
        self.done = False

    def observe(self, sim, sample):
        self.samples += 1
        if not self.done and self.samples % self.every == 0:
            try:
                self._claim(sim)
            except Exception as exc:  # noqa: BLE001 - the run goes on as it was
                log.debug("thread grant failed (%s): the run keeps its threads", exc)
                self.done = True
        return None

    def _give(self, n: int) -> None:
        if n > 0:
            with self.spare.get_lock():
                self.spare.value += n

    def _claim(self, sim) -> None:
        current = max(1, int(sim.threads or 1))
        room = self.limit - current
        if room <= 0:
            self.done = True
            return
        with self.spare.get_lock():
            k = min(int(self.spare.value), room)
            if k <= 0:
                return
            self.spare.value -= k
        self.taken += k
        try:
            chosen = choose_threads(sim, limit=current + k, free=current + k)
        except Exception:
            chosen = current
        if chosen > current:
            sim.threads = chosen
            self.granted += chosen - current
            self.granted_step = sim.step_count
            log.info("threads: %d -> %d at step %d (cores left idle by the study)",
                     current, chosen, sim.step_count)
        else:
            self.done = True  # more threads do not pay on this scene
        unused = current + k - max(chosen, current)
        self.taken -= unused
        self._give(unused)

    def release(self) -> None:
        """Give back the cores taken (once)."""
        taken, self.taken = self.taken, 0
        self._give(taken)
        self.done = True


def core_limit() -> int:
    """The most threads a run of this process can use: its cores and Numba's limit."""
    import numba

    return max(1, min(allowed_cores(), numba.config.NUMBA_NUM_THREADS))


def run_config(material: Material, specimen: dict, loading: Loading, **extra) -> str:
    """The YAML a run file keeps: the resolved material and how the run was made."""
    config = {"material": material.data, "material_file": material.source,
              "specimen": specimen,
              "loading": {"end_friction": end_friction_setting(loading.end_friction),
                          "transits_to_peak": loading.transits_to_peak,
                          "elastic_rate_factor": loading.elastic_rate_factor,
                          "expected_peak_strain": loading.expected_peak_strain,
                          "stop_fraction": loading.stop_fraction,
                          "strain_limit": loading.strain_limit,
                          "gauge_length_ratio": loading.gauge_length_ratio,
                          "confinement_mpa": loading.confinement_mpa,
                          **adaptive_settings(loading)},
              **extra}
    return yaml.safe_dump(config, sort_keys=False)


def adaptive_settings(loading: Loading) -> dict:
    """What a run file records of an adaptive loading rate (`Loading.rate`);
    nothing for the fixed rate, whose records stay as they were."""
    if loading.rate == FIXED_RATE:
        return {}
    return {"rate": loading.rate, "min_rate_factor": loading.min_rate_factor}


def run_loading(spec: RunSpec) -> Loading:
    """The Loading of a study's run: compression, or the triaxial test where the
    run has a confinement (with that test's stop rule, `triaxial_loading`)."""
    kw = {"end_friction": parse_end_friction(spec.end_friction),
          "transits_to_peak": spec.transits_to_peak,
          "gauge_length_ratio": spec.gauge_length_ratio, "rate": spec.rate}
    if spec.confinement_mpa > 0:
        return triaxial_loading(spec.confinement_mpa, **kw)
    return Loading(**kw)


def capped(preparation: str) -> bool:
    """Whether a specimen's ends are capped: the sawn ends of a cored one are
    (`compression.CappedCompression`); the moulded ends of a cast one meet the
    platens."""
    return preparation != CAST


def specimen_attrs(packing, diameter: float, height: float | None, material: Material,
                   preparation: str) -> dict:
    """What a run file records of its specimen: the preparation and the
    wall-layer figures (`specimen.wall_layer`), over the nominal cylinder (the
    packing's own extent where ``height`` is None)."""
    ends = None if height is None else (0.0, height)
    return {"preparation": preparation, **wall_layer_of(packing, diameter, material, ends)}


def execute_run(task: RunTask) -> RunOutcome:
    """Make (or reuse) the packing and compress it. Never raises for a failed run:
    the error comes back in the outcome, so one bad run cannot stop a study."""
    t0 = time.perf_counter()
    started = time.time()
    spec = task.spec
    worker = f"{socket.gethostname()}:{os.getpid()}"
    loading = run_loading(spec)
    d = spec.diameter_mm * 1e-3
    config = ""
    try:
        packing, record = cached_packing(d, spec.aspect_ratio * d, task.material.grading(),
                                         spec.seed, task.cache_dir, threads=task.threads,
                                         preparation=spec.preparation,
                                         generator=spec.generator)
        packing_s = time.perf_counter() - t0
        config = run_config(task.material,
                            {"diameter_mm": spec.diameter_mm, "aspect_ratio": spec.aspect_ratio,
                             "preparation": spec.preparation, "generator": spec.generator,
                             "packing": record["file"], "seed": spec.seed},
                            loading, run_id=task.run_id)
        grant = None if SPARE_CORES is None else ThreadGrant(SPARE_CORES, core_limit())
        try:
            result = run_compression(packing, task.material.model_parameters(), loading,
                                     threads=task.threads, diameter=d, seed=spec.seed,
                                     capped=capped(spec.preparation),
                                     observers=() if grant is None else (grant,))
        finally:
            if grant is not None:
                grant.release()
        result.attrs.update(specimen_attrs(packing, d, spec.aspect_ratio * d, task.material,
                                           spec.preparation))
        result.attrs["generator"] = spec.generator
    except InstabilityError as exc:
        return RunOutcome(task.run_id, None, config, f"unstable: {exc}",
                          traceback.format_exc(), time.perf_counter() - t0, worker)
    except Exception as exc:  # noqa: BLE001 - any failure is recorded, the study goes on
        return RunOutcome(task.run_id, None, config, f"{type(exc).__name__}: {exc}",
                          traceback.format_exc(), time.perf_counter() - t0, worker)
    result.attrs.update({f"packing_{k}": v for k, v in record["report"].items()})
    result.attrs.update({"run_id": task.run_id, "aspect_ratio": spec.aspect_ratio,
                         "end_friction": end_friction_setting(loading.end_friction),
                         "nominal_diameter_mm": spec.diameter_mm,
                         "nominal_height_mm": spec.height_mm,
                         "transits_to_peak": spec.transits_to_peak,
                         "gauge_length_ratio": spec.gauge_length_ratio,
                         "confinement_mpa": spec.confinement_mpa, "worker": worker,
                         "threads": task.threads,
                         "threads_granted": 0 if grant is None else grant.granted,
                         "threads_granted_step": -1 if grant is None else grant.granted_step})
    wall = time.perf_counter() - t0
    # wall_s: the whole run as the study sees it, packing included; the phases
    # (run_test's, the packing here, the writing in store.runfile) and when the
    # run started and ended (seconds since the epoch, for a study's wall time)
    result.attrs.update(compression_wall_s=result.attrs["wall_s"], wall_s=wall,
                        time_packing_s=packing_s, time_start_unix_s=started,
                        time_end_unix_s=started + wall)
    return RunOutcome(task.run_id, result, config, wall_s=wall, worker=worker)


def warm_kernels() -> float:
    """Compile (or load from Numba's cache) every kernel a run uses, by making and
    compressing a specimen of a few dozen particles; returns the seconds it took.
    Called in the parent before workers start, so they find the cache ready."""
    from ..core.params import ModelParameters
    from ..specimen.generate import pack_cylinder
    from ..specimen.grading import Grading

    t0 = time.perf_counter()
    grading = Grading((2.0e-3, 2.5e-3), 0.5, 0.3, (1.6e-3, 2.0e-3))
    # a cast specimen of generator version 1 (the damped DEM's kernels) ...
    packing, _ = pack_cylinder(8e-3, 8e-3, grading, seed=0, threads=1, generator="1")
    loading = Loading(transits_to_peak=2.0, strain_limit=3e-3)
    run_compression(packing, ModelParameters(), loading, threads=1)
    # ... and a cored one of version 2 (FIRE's), as a run takes it (from the
    # cache's CSV) and caps it: its kernels take other argument types (6 s of
    # compiling in the first cored run of each worker otherwise)
    with tempfile.TemporaryDirectory() as tmp:
        cored, _ = cached_packing(8e-3, 8e-3, grading, 0, tmp, threads=1, preparation="cored",
                                  generator=FIRE_GENERATOR)
    run_compression(cored, ModelParameters(), loading, threads=1, capped=True)
    return time.perf_counter() - t0
