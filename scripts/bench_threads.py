#!/usr/bin/env python
"""Speed-up on several threads, measured interleaved, and the identity of results.

Builds the same scene twice (by default the reference specimen stacked 10 times,
67,110 particles), one Simulation run on 1 thread and one on T threads, and
advances them in alternating blocks of steps, so that the slow and fast phases
of a shared machine fall on both alike. Prints the median time per step of each,
the speed-up, and whether the two states are bit-for-bit identical at the end.

    python scripts/bench_threads.py [--tile 10] [--threads 2] [--blocks 10] [--steps 40] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_throughput import DEFAULT_PACKING, tiled, warm_up  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--packing", type=Path, default=DEFAULT_PACKING)
    ap.add_argument("--tile", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--blocks", type=int, default=10, help="timed blocks per thread count")
    ap.add_argument("--steps", type=int, default=40, help="steps per block")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    warm_up(1)
    warm_up(args.threads)
    from dem_size.core import ModelParameters, Platens, Simulation, create_bonds
    from dem_size.specimen.packing import read_packing_csv

    base = read_packing_csv(args.packing)
    zb, zt = base.bounds_z()
    pk = tiled(base, args.tile)
    lo, hi = pk.bounds_z()
    bonds = create_bonds(pk.x, pk.radius, pk.phase, 0.5)
    sims = {}
    for threads in (1, args.threads):
        sims[threads] = Simulation(pk.x, pk.radius, pk.phase, bonds, ModelParameters(),
                                   platens=Platens(lo, hi, end_friction=0.2), threads=threads)
    # the platen speed of bench_throughput: 2e-5 strain of one packing height
    total = args.steps * (args.blocks + 1)
    for sim in sims.values():
        sim.platen_speed = 0.5 * 2e-5 * (zt - zb) / (total * sim.dt)
        sim.run(args.steps)  # warm-up
    times = {t: [] for t in sims}
    for _ in range(args.blocks):
        for threads, sim in sims.items():
            t0 = time.perf_counter()
            sim.run(args.steps)
            times[threads].append((time.perf_counter() - t0) / args.steps)
    one, many = sims[1], sims[args.threads]
    identical = all(np.array_equal(getattr(one, k), getattr(many, k))
                    for k in ("x", "v", "theta", "w", "force", "torque", "bond_kappa",
                              "bond_state", "platen_slots"))
    t1 = statistics.median(times[1])
    tn = statistics.median(times[args.threads])
    ratios = [a / b for a, b in zip(times[1], times[args.threads])]
    out = {"particles": one.n, "bonds": len(one.bonds), "threads": args.threads,
           "blocks": args.blocks, "steps_per_block": args.steps,
           "ms_per_step_1": t1 * 1e3, f"ms_per_step_{args.threads}": tn * 1e3,
           "speed_up": t1 / tn, "speed_up_per_block_median": statistics.median(ratios),
           "identical": identical, "broken_bonds": int(np.count_nonzero(one.bond_state)),
           "threading_layer": numba.threading_layer()}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{one.n} particles, {len(one.bonds)} bonds: {t1 * 1e3:.2f} ms/step on 1 thread, "
              f"{tn * 1e3:.2f} ms/step on {args.threads}: speed-up {t1 / tn:.2f} "
              f"(median of the block ratios {statistics.median(ratios):.2f}); "
              f"results identical: {identical}; threading layer {numba.threading_layer()}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
