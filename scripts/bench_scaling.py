#!/usr/bin/env python
"""Cost per step against the number of particles, measured interleaved.

Builds the reference specimen stacked 1, 3 and 10 times along z (6,711 to 67,110
particles), then times each size in turn for several rounds in one process, so
that the slow and fast phases of a shared machine fall on every size alike.
Prints nanoseconds per particle-step per size (median over the rounds) and the
ratio to the smallest size; a linear cost gives equal figures.

    python scripts/bench_scaling.py [--tiles 1 3 10] [--rounds 5] [--threads 1] [--json]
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
    ap.add_argument("--tiles", type=int, nargs="+", default=[1, 3, 10])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--particle-steps", type=float, default=2e6,
                    help="particle-steps per timed block (steps = this / particles)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    numba.set_num_threads(args.threads)
    warm_up(args.threads)
    from dem_size.core import ModelParameters, Platens, Simulation, create_bonds
    from dem_size.specimen.packing import read_packing_csv

    base = read_packing_csv(args.packing)
    sims = {}
    for tile in args.tiles:
        pk = tiled(base, tile)
        lo, hi = pk.bounds_z()
        sim = Simulation(pk.x, pk.radius, pk.phase, create_bonds(pk.x, pk.radius, pk.phase, 0.5),
                         ModelParameters(), platens=Platens(lo, hi, speed=1e-4, end_friction=0.2),
                         threads=args.threads)
        sim.run(20)
        sims[tile] = sim
    times = {t: [] for t in sims}
    for _ in range(args.rounds):
        for tile, sim in sims.items():
            steps = max(10, int(args.particle_steps / sim.n))
            t0 = time.perf_counter()
            sim.run(steps)
            times[tile].append((time.perf_counter() - t0) / steps / sim.n * 1e9)
    rows = []
    first = None
    for tile, sim in sims.items():
        med = statistics.median(times[tile])
        first = first or med
        rows.append({"tile": tile, "particles": sim.n, "bonds": len(sim.bonds),
                     "ns_per_particle_step": med, "ratio_to_smallest": med / first,
                     "rounds_ns": times[tile], "broken_bonds": int(np.count_nonzero(sim.bond_state))})
    if args.json:
        print(json.dumps({"threads": args.threads, "rows": rows}))
    else:
        print(f"{'particles':>10} {'bonds':>8} {'ns/particle-step':>17} {'ratio':>6}")
        for r in rows:
            print(f"{r['particles']:>10} {r['bonds']:>8} {r['ns_per_particle_step']:>17.0f} "
                  f"{r['ratio_to_smallest']:>6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
