#!/usr/bin/env python
"""Packing generation against the run it serves (issue 17, "Also").

For each case (preparation, diameter, aspect ratio) and seed: makes the packing
uncached, as a run that finds no packing in the cache does (`make_packing`,
one thread, then the CSV written and read back as `cached_packing` does), and
prints its CPU and wall time (on a shared machine the CPU time is the figure
to compare), its particles (the specimen's and the packing DEM's:
the mould's for a cored specimen), its DEM steps and neighbour-list rebuilds,
a SHA-256 of its positions, radii and phases (the same seed must give the
same packing bit for bit), and its share of the run's time:

    share = packing / (packing + loading)

in CPU seconds, with the loading estimated as `dem-size plan` does
(`config.study.estimated_cost` particles x steps, `batch.estimate.size_factor`)
over this machine's one-thread throughput measured at the start
(`batch.estimate.measure_throughput`, timed in CPU seconds here), both as one
process (no IN_STUDY_EFFICIENCY: it would slow both alike).

    python scripts/bench_packing.py --case cast:45:2 --case cored:45:2 --seeds 0 1
    python scripts/bench_packing.py --case cast:45:2 --profile 25   # cProfile, top 25
    python scripts/bench_packing.py --case cored:50:2 --generator 2  # FIRE (version 2)

Cases are PREPARATION:D_MM:H_OVER_D. The kernels are compiled (or loaded from
Numba's cache) before anything is timed.
"""

from __future__ import annotations

import argparse
import cProfile
import hashlib
import json
import os
import pstats
import sys
import tempfile
import time
import types
from pathlib import Path


def packing_hash(packing) -> str:
    """The first 16 hex digits of the SHA-256 of x, radius and phase (bytes)."""
    h = hashlib.sha256()
    for a in (packing.x, packing.radius, packing.phase):
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def count_rebuilds():
    """Wrap Simulation.rebuild to count the neighbour-list rebuilds."""
    from dem_size.core import simulation

    counter = {"n": 0}
    original = simulation.Simulation.rebuild

    def rebuild(self):
        counter["n"] += 1
        return original(self)

    simulation.Simulation.rebuild = rebuild
    return counter


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", action="append", default=[],
                    help="PREPARATION:D_MM:H_OVER_D (repeatable; default: cast:100:2, "
                         "cored:100:2, cored:45:2, cast:45:2)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--throughput", type=float, default=None,
                    help="one-thread particle-steps/s of the core (default: measured now)")
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="cProfile each packing and print the top N functions")
    ap.add_argument("--generator", default=None,
                    help="the packing generator's version (default: GENERATOR_VERSION)")
    ap.add_argument("--json", action="store_true", help="one JSON line per packing too")
    args = ap.parse_args(argv)
    cases = args.case or ["cast:100:2", "cored:100:2", "cored:45:2", "cast:45:2"]

    from dem_size.batch.estimate import measure_throughput, size_factor
    from dem_size.batch.execute import warm_kernels
    from dem_size.config.material import load_material
    from dem_size.config.study import RunSpec, estimated_cost, packing_particles
    from dem_size.specimen.generate import GENERATOR_VERSION, make_packing
    from dem_size.specimen.packing import read_packing_csv, write_packing_csv
    from dem_size.threads import set_threads

    set_threads(1)
    warm_kernels()
    material = load_material()
    grading = material.grading()
    if args.throughput is None:
        # timed in CPU seconds, as the packings are: the machine's load then
        # slows neither figure
        from dem_size.batch import estimate

        estimate.time = types.SimpleNamespace(perf_counter=time.process_time,
                                              strftime=time.strftime, gmtime=time.gmtime)
        try:
            tp = measure_throughput()
        finally:
            estimate.time = time
        rate = tp.particle_steps_per_s
        print(f"throughput {rate / 1e6:.2f} M particle-steps/s per CPU second (one thread, "
              f"{tp.bench_particles} particles, load {tp.load_average:.2f})")
    else:
        rate = args.throughput
    generator = args.generator or GENERATOR_VERSION
    print(f"generator version {generator}")
    rebuilds = count_rebuilds()
    print(f"load {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}")
    print("case           seed  particles  dem_particles  steps  rebuilds  cpu_s   wall_s  "
          "loading_cpu_s  share   hash")
    for case in cases:
        prep, d_mm, ratio = case.split(":")
        d_mm, ratio = float(d_mm), float(ratio)
        for seed in args.seeds:
            spec = RunSpec(d_mm, ratio, 0.2, seed, 240.0, preparation=prep)
            n_est, steps_est = estimated_cost(spec, material)
            loading = n_est * steps_est * size_factor(n_est) / rate
            d = d_mm * 1e-3
            rebuilds["n"] = 0
            prof = cProfile.Profile() if args.profile else None
            with tempfile.TemporaryDirectory() as tmp:
                c0 = time.process_time()
                t0 = time.perf_counter()
                if prof:
                    prof.enable()
                packing, report = make_packing(d, ratio * d, grading, seed, prep, threads=1,
                                               generator=generator)
                if prof:
                    prof.disable()
                t1 = time.perf_counter()
                csv = Path(tmp) / "packing.csv"
                write_packing_csv(packing, csv)
                read_packing_csv(csv)
                t2 = time.perf_counter()
                cpu = time.process_time() - c0
            share = cpu / (cpu + loading)
            print(f"{case:<14} {seed:>4}  {len(packing):>9}  "
                  f"{packing_particles(spec, material):>13}  {report.steps:>5}  "
                  f"{rebuilds['n']:>8}  {cpu:>6.1f}  {t2 - t0:>6.1f}  {loading:>13.1f}  "
                  f"{100 * share:>4.1f} %  {packing_hash(packing)}", flush=True)
            if args.json:
                print(json.dumps({"case": case, "seed": seed, "particles": len(packing),
                                  "steps": report.steps, "rebuilds": rebuilds["n"],
                                  "generate_s": t1 - t0, "csv_s": t2 - t1,
                                  "cpu_s": cpu, "loading_cpu_s": loading,
                                  "load": os.getloadavg()[0],
                                  "share": share, "hash": packing_hash(packing), "generator": generator,
                                  "solid_fraction": report.solid_fraction,
                                  "mean_overlap_ratio": report.mean_overlap_ratio,
                                  "max_overlap_ratio": report.max_overlap_ratio}), flush=True)
            if prof:
                pstats.Stats(prof, stream=sys.stdout).sort_stats("tottime").print_stats(
                    args.profile)
    return 0


if __name__ == "__main__":
    sys.exit(main())
