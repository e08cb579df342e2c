"""How long a study takes on this machine: the estimate `dem-size plan` prints.

- **Throughput** (`machine_throughput`): particle-steps per second of one
  thread on a bonded specimen and in the packing generator, measured once by `measure_throughput` (a few seconds: a small packing made
  and timed, then stacked into a specimen of about `BENCH_PARTICLES` particles
  and run under slowly closing platens, as `scripts/bench_throughput.py` does)
  and cached in ``throughput.json`` of the cache folder ($DEM_SIZE_CACHE or
  ~/.cache/dem-size), keyed by the host name, the CPU model, MODEL_VERSION and
  a hash of the kernels' source: another machine, model or kernel measures
  anew. ``--remeasure`` measures again; $DEM_SIZE_THROUGHPUT (particle-steps/s)
  replaces the measurement (the test suite sets it, so that no test times
  anything).
- **A run's cost** (`run_estimates`): its estimated particles x steps
  (`config.study.estimated_cost`) over the throughput, times `size_factor`
  (the cost per particle-step grows by a third from the bench's size to
  67,000 particles, BENCHMARKS.md, Scaling with size) over
  `IN_STUDY_EFFICIENCY` (a study's runs are slower per process than the
  bench); plus, where its packing is not in the cache yet, the packing's
  particles (the mould's for a cored run) times the generator's steps
  (`packing_steps`, a fit: a rough figure) over the generator's measured
  throughput and the same efficiency, charged to the first of the study's
  runs that needs it.
- **The makespan** (`study_makespan`): the runs in the runner's order (the
  longest first, `longest_first`), each started on the first worker that is
  free, as the local process pool does; a run that shares its packing with a
  run still making it waits for it (the cache's lock), as in the runner.
"""

from __future__ import annotations

import hashlib
import heapq
import json
import math
import os
import platform
import socket
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from .. import MODEL_VERSION
from ..config.study import RunSpec, Study, estimated_cost, packing_particles
from ..specimen.cache import cache_paths, packing_key, usable_record
from ..specimen.generate import FIRE_GENERATOR, GENERATOR_VERSION

#: the throughput file in the cache folder
THROUGHPUT_FILE = "throughput.json"
#: replaces the measured throughput [particle-steps/s of one thread]
THROUGHPUT_ENV = "DEM_SIZE_THROUGHPUT"
#: the bench's packing: a cylinder of this diameter and height [m], default grading
BENCH_PACKING_M = (0.025, 0.025)
#: the generator of the bench's packing, whose particle-steps per second
#: `Throughput.packing_particle_steps_per_s` is (version 1: the bench's
#: specimen of every measurement before version 2 existed)
BENCH_GENERATOR = "1"
#: the bench's specimen: the packing stacked along z to about this many particles
BENCH_PARTICLES = 6000
#: timed steps per repeat, and repeats (the best counts: another job's burst
#: of load is not the study's)
BENCH_STEPS, BENCH_REPEATS = 300, 3
#: a study's run per process over the bench at the same size: its loading
#: alone ran at about 3.5-3.85 M particle-steps/s against 4.9 M for the bench at
#: 17,000 particles on one thread (docs/results/size_effect_30_60, D 60 H/D 2, the
#: runs that found their packing made; two processes on two cores: sampling,
#: the break log, the broken contacts and the shared memory system)
IN_STUDY_EFFICIENCY = 0.75
#: the cost per particle-step over the bench's (about 6,000 particles), at
#: 6,711, 20,133 and 67,110 particles (BENCHMARKS.md, Scaling with size:
#: 166, 212, 221 ns); interpolated in log n, flat outside
SIZE_COST = ((6711, 1.0), (20133, 1.28), (67110, 1.33))
#: the packing generator's steps: its 24 x 300 growth steps, and a relaxation
#: that shortens with the size: RELAX_STEPS up to 1,000 particles, then as
#: (n / 1,000)^RELAX_EXPONENT (fitted to the cache's records of cast packings
#: of the default grading: 33,700-38,700 steps up to 1,211 particles, 28,000-
#: 30,700 at 1,700-2,100, 20,700 at 3,366, 13,700-16,200 at 7,200; beyond that
#: an extrapolation)
GROWTH_STEPS, RELAX_STEPS, RELAX_EXPONENT = 24 * 300, 31000.0, -0.72
#: generator version 2 (FIRE, no growth): its steps, FIRE_STEPS x (n /
#: 1,000)^FIRE_EXPONENT but at least FIRE_MIN_STEPS (fitted to the means of 5
#: seeds: 17,020 steps at 1,191 particles and 12,780 at 1,670, where the narrow
#: mould jams and mortar spheres are taken out, 2,260 at 10,000; 1,000-1,700
#: from 18,600 to 126,800 particles, BENCHMARKS.md "A packing relaxed by
#: FIRE"), and the cost of its particle-step over version 1's, which
#: `measure_throughput` times (FIRE's sums and its more frequent rebuilds:
#: 1.5-1.9 on cast D 50 and D 100 and cored D 45-100 packings, 1.5-1.6 where
#: both versions ran beside the same job)
FIRE_STEPS, FIRE_EXPONENT, FIRE_MIN_STEPS, FIRE_STEP_COST = 20000.0, -0.95, 1300.0, 1.5


@dataclass(frozen=True)
class Throughput:
    """What `measure_throughput` measures: the particle-steps per second of one
    thread on a bonded specimen of ``bench_particles`` particles, and in the
    packing generator."""

    particle_steps_per_s: float
    packing_particle_steps_per_s: float
    bench_particles: int = 0
    measured_utc: str = ""
    source: str = "measured"
    load_average: float | None = None  # the 1-minute load when measured
    cores: int = 0  # the cores this process could use then

    def note(self) -> str:
        """When and under which load it was measured, for `dem-size plan`."""
        if self.source != "measured":
            return self.source
        text = f"measured {self.measured_utc}".rstrip()
        if self.load_average is not None and self.cores:
            text += f" at a load of {self.load_average:.1f} on {self.cores} cores"
            if self.load_average > self.cores - 0.5:
                text += " (a busy machine: --remeasure when it is idle)"
        return text


def cache_root() -> Path:
    """$DEM_SIZE_CACHE, or ~/.cache/dem-size (the packings are in its packings/)."""
    return Path(os.environ.get("DEM_SIZE_CACHE", Path.home() / ".cache" / "dem-size"))


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), or the platform's word for it."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def kernel_hash() -> str:
    """The first 16 hex digits of the SHA-256 of the kernels' source."""
    from ..core import kernels

    return hashlib.sha256(Path(kernels.__file__).read_bytes()).hexdigest()[:16]


def machine_key() -> str:
    """What a cached throughput holds for: this host, its CPU, the model and the kernels."""
    return (f"{socket.gethostname()} | {cpu_model()} | model {MODEL_VERSION} | "
            f"kernels {kernel_hash()}")


def _stacked(packing, copies: int):
    """The packing stacked ``copies`` times along z (copies touch, none
    overlap), ordered spatially (as `scripts/bench_throughput.py --tile`)."""
    import numpy as np

    from ..specimen.packing import Packing

    zb, zt = packing.bounds_z()
    shift = np.zeros((copies, 1, 3))
    shift[:, 0, 2] = np.arange(copies) * (zt - zb)
    return Packing(np.ascontiguousarray((packing.x[None] + shift).reshape(-1, 3)),
                   np.tile(packing.radius, copies), np.tile(packing.phase, copies)
                   ).sorted_spatially()


def measure_throughput() -> Throughput:
    """Measure this machine's `Throughput` on one thread, in a few seconds (the
    kernels compiled, or loaded from Numba's cache, first and not timed)."""
    from ..config.material import load_material
    from ..core import Platens, Simulation, create_bonds
    from ..specimen.generate import pack_cylinder
    from ..threads import allowed_cores, set_threads
    from .execute import warm_kernels

    set_threads(1)
    warm_kernels()
    material = load_material()
    t0 = time.perf_counter()
    packing, report = pack_cylinder(*BENCH_PACKING_M, material.grading(), seed=0, threads=1,
                                    generator=BENCH_GENERATOR)
    packing_rate = len(packing) * report.steps / (time.perf_counter() - t0)
    specimen = _stacked(packing, max(1, round(BENCH_PARTICLES / len(packing))))
    params = material.model_parameters()
    zb, zt = specimen.bounds_z()
    bonds = create_bonds(specimen.x, specimen.radius, specimen.phase, params.gamma)
    sim = Simulation(specimen.x, specimen.radius, specimen.phase, bonds, params,
                     platens=Platens(zb, zt, speed=0.0, end_friction=0.2), threads=1)
    # 2e-5 strain over all the steps: far below the first break
    sim.platen_speed = 0.5 * 2e-5 * (zt - zb) / ((BENCH_REPEATS + 1) * BENCH_STEPS * sim.dt)
    sim.run(BENCH_STEPS)  # the first neighbour list, the caches
    best = math.inf
    for _ in range(BENCH_REPEATS):
        t0 = time.perf_counter()
        sim.run(BENCH_STEPS)
        best = min(best, time.perf_counter() - t0)
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return Throughput(sim.n * BENCH_STEPS / best, packing_rate, sim.n,
                      time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                      load_average=load, cores=allowed_cores())


def throughput_from_env(text: str) -> Throughput:
    """The throughput $DEM_SIZE_THROUGHPUT gives [particle-steps/s], for the
    packing generator too."""
    try:
        rate = float(text)
    except ValueError:
        rate = math.nan
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"${THROUGHPUT_ENV} must be a number of particle-steps per second "
                         f"> 0, got {text!r}")
    return Throughput(rate, rate, source=f"${THROUGHPUT_ENV}")


def machine_throughput(remeasure: bool = False, measure=measure_throughput,
                       root: Path | None = None) -> tuple[Throughput, bool]:
    """This machine's throughput and whether it was measured now: from
    $DEM_SIZE_THROUGHPUT, else from the cache file (`THROUGHPUT_FILE` in
    ``root``, default `cache_root`) unless ``remeasure``, else measured
    (``measure``) and stored there for the next time."""
    if os.environ.get(THROUGHPUT_ENV):
        return throughput_from_env(os.environ[THROUGHPUT_ENV]), False
    path = (cache_root() if root is None else Path(root)) / THROUGHPUT_FILE
    key = machine_key()
    try:
        entries = json.loads(path.read_text())
        if not isinstance(entries, dict):
            entries = {}
    except (OSError, ValueError):
        entries = {}
    if not remeasure and isinstance(entries.get(key), dict):
        try:
            return Throughput(**entries[key]), False
        except TypeError:  # written by another version: measure again
            pass
    found = measure()
    entries[key] = asdict(found)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        tmp.write_text(json.dumps(entries, indent=1))
        tmp.replace(path)
    except OSError:
        pass  # a read-only cache: measure again next time
    return found, True


def size_factor(n: float) -> float:
    """The cost of a particle-step at ``n`` particles over the bench's (`SIZE_COST`)."""
    (n0, f0) = SIZE_COST[0]
    if n <= n0:
        return f0
    for (n1, f1) in SIZE_COST[1:]:
        if n <= n1:
            return f0 + (f1 - f0) * math.log(n / n0) / math.log(n1 / n0)
        n0, f0 = n1, f1
    return f0


def packing_steps(n: float, generator: str = GENERATOR_VERSION) -> float:
    """The packing generator's steps for a packing of ``n`` particles, roughly
    (`GROWTH_STEPS`, `RELAX_STEPS`), in steps of version 1's cost: version 2's
    (`FIRE_STEPS`, `FIRE_MIN_STEPS`) times `FIRE_STEP_COST`."""
    if generator == FIRE_GENERATOR:
        steps = FIRE_STEPS * (max(n, 1.0) / 1000.0) ** FIRE_EXPONENT
        return max(FIRE_MIN_STEPS, steps) * FIRE_STEP_COST
    return GROWTH_STEPS + RELAX_STEPS * min(1.0, (max(n, 1.0) / 1000.0) ** RELAX_EXPONENT)


def longest_first(specs: list[RunSpec], study: Study) -> list[RunSpec]:
    """The runs in the order the runner starts them: the largest estimated
    particle-steps first (a stable sort: ties keep the study's order)."""
    cost = {s: (lambda n, k: n * k)(*estimated_cost(s, study.material)) for s in specs}
    return sorted(specs, key=lambda s: -cost[s])


@dataclass(frozen=True)
class RunEstimate:
    """A run's estimated seconds: the loading (and the rest of the test) and
    the packing it has to make first (0 where the cache or an earlier run of
    the study has it)."""

    spec: RunSpec
    particles: int
    steps: int
    loading_s: float
    packing_s: float
    packing: str = ""  # the packing's file in the cache

    @property
    def seconds(self) -> float:
        return self.loading_s + self.packing_s


def packing_file(spec: RunSpec, material, packings: Path | str | None = None) -> Path:
    """The file a run's packing has in the cache (``packings``: the packing
    cache, default the cache folder's packings/), as `execute_run` keys it."""
    return cache_paths(_packing_key(spec, material), packings)[0]


def _packing_key(spec: RunSpec, material) -> dict:
    d = spec.diameter_mm * 1e-3
    return packing_key(d, spec.aspect_ratio * d, material.grading(), spec.seed,
                       spec.preparation, spec.generator)


def run_estimates(study: Study, throughput: Throughput, packings: Path | None = None
                  ) -> list[RunEstimate]:
    """Every run's `RunEstimate`, in the runner's order (`longest_first`);
    ``packings``: the packing cache (default: the cache folder's packings/)."""
    made: set[str] = set()
    out = []
    for spec in longest_first(list(study.runs), study):
        n, steps = estimated_cost(spec, study.material)
        loading = n * steps * size_factor(n) / (throughput.particle_steps_per_s
                                               * IN_STUDY_EFFICIENCY)
        key = _packing_key(spec, study.material)
        csv = cache_paths(key, packings)[0]
        packing = 0.0
        # an entry the next run makes again (from before today's arithmetic) counts
        # as not cached
        if str(csv) not in made and usable_record(key, packings) is None:
            n_pack = packing_particles(spec, study.material)
            packing = n_pack * packing_steps(n_pack, spec.generator) / (
                throughput.packing_particle_steps_per_s * IN_STUDY_EFFICIENCY)
        made.add(str(csv))
        out.append(RunEstimate(spec, n, steps, loading, packing, str(csv)))
    return out


def study_makespan(runs: list[RunEstimate], workers: int) -> float:
    """The wall time of ``runs`` in this order on ``workers`` workers, as the
    runner schedules them (`runner.next_run`): a worker that is free starts the
    first run whose packing no run in flight is still making, else the first
    (which then waits for that packing: the cache's lock). A packing not in the
    cache is made by the first of its runs to start."""
    cost: dict[str, float] = {}
    for r in runs:
        cost[r.packing] = max(cost.get(r.packing, 0.0), r.packing_s)
    free = [0.0] * max(1, int(workers))
    cached: dict[str, float] = {}  # packing -> when it is in the cache
    queue = list(runs)
    while queue:
        start = heapq.heappop(free)
        k = next((i for i, r in enumerate(queue)
                  if cached.get(r.packing, -math.inf) <= start), 0)
        r = queue.pop(k)
        if r.packing not in cached:
            cached[r.packing] = start + cost[r.packing]
        begin = max(start, cached[r.packing])
        heapq.heappush(free, begin + r.loading_s)
    return max(free)


def makespan(seconds: list[float], workers: int) -> float:
    """The wall time of runs taking ``seconds``, started in this order, each on
    the first of ``workers`` workers to be free."""
    free = [0.0] * max(1, int(workers))
    for s in seconds:
        heapq.heappush(free, heapq.heappop(free) + s)
    return max(free)
