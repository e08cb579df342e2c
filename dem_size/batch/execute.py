"""One run of a study as a worker executes it: the packing (from the cache), the
compression test, and the configuration its run file records.

Workers only compute. The process that holds the study's lock writes every file
of the results folder, so a folder has one writer, whichever scheduler (a local
process pool or a Dask cluster, possibly on other machines) ran the runs.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import dataclass

import yaml

from ..config.loading import FIXED_RATE, Loading, end_friction_setting, parse_end_friction
from ..config.material import Material
from ..config.study import RunSpec
from ..core import InstabilityError
from ..experiment.compression import run_compression
from ..experiment.protocol import TestResult
from ..experiment.triaxial import triaxial_loading
from ..specimen.cache import cached_packing
from ..specimen.generate import CAST
from ..specimen.wall_layer import wall_layer_of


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
                                         preparation=spec.preparation)
        packing_s = time.perf_counter() - t0
        config = run_config(task.material,
                            {"diameter_mm": spec.diameter_mm, "aspect_ratio": spec.aspect_ratio,
                             "preparation": spec.preparation,
                             "packing": record["file"], "seed": spec.seed},
                            loading, run_id=task.run_id)
        result = run_compression(packing, task.material.model_parameters(), loading,
                                 threads=task.threads, diameter=d, seed=spec.seed,
                                 capped=capped(spec.preparation))
        result.attrs.update(specimen_attrs(packing, d, spec.aspect_ratio * d, task.material,
                                           spec.preparation))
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
                         "threads": task.threads})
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
    packing, _ = pack_cylinder(8e-3, 8e-3, grading, seed=0, threads=1)
    run_compression(packing, ModelParameters(), Loading(transits_to_peak=2.0, strain_limit=3e-3),
                    threads=1)
    return time.perf_counter() - t0
