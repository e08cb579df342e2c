#!/usr/bin/env python
"""Throughput of the DEM core: particle-steps per second on a bonded packing.

Loads a packing CSV (x,y,z,radius,phase in metres), optionally stacks copies of
it along z (--tile) to make larger specimens, bonds it with gamma = 0.5 and the
default bond parameters, and compresses it between the platens slowly enough
that no bond breaks during the timed steps. The first Numba compile and a
warm-up are excluded from the timing; the timed steps are repeated and the
median and best repeat are reported, with the memory the scene holds.

    python scripts/bench_throughput.py --steps 2000 --threads 1 --json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import resource
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np


DEFAULT_PACKING = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / (
    "cylinder_d50_h100_r1.5mm.csv")


def current_rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()


def tiled(packing, tile: int):
    """The packing stacked ``tile`` times along z (copies touch, none overlap),
    ordered spatially."""
    from dem_size.specimen.packing import Packing

    zb, zt = packing.bounds_z()
    shift = np.zeros((tile, 1, 3))
    shift[:, 0, 2] = np.arange(tile) * (zt - zb)
    return Packing(np.ascontiguousarray((packing.x[None] + shift).reshape(-1, 3)),
                   np.tile(packing.radius, tile), np.tile(packing.phase, tile)).sorted_spatially()


def warm_up(threads: int) -> None:
    """Compile every kernel on a tiny scene, so that no compile is timed."""
    from dem_size.core import ModelParameters, Platens, Simulation, create_bonds

    g = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = g * 2.1e-3 + 1e-3
    r = np.full(len(x), 1e-3)
    ph = np.zeros(len(x), dtype=np.int8)
    ph[::5] = 1
    sim = Simulation(x, r, ph, create_bonds(x, r, ph, 0.5), ModelParameters(),
                     platens=Platens(0.0, 6.2e-3, speed=1e-3, end_friction=0.2),
                     threads=threads)
    sim.run(20)


def main(argv=None) -> int:
    started = time.time()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--packing", type=Path, default=DEFAULT_PACKING,
                    help="packing CSV (metres); default: the reference packing of 6,711 "
                         "spheres in a 50 x 100 mm cylinder, benchmarks/data/")
    ap.add_argument("--steps", type=int, default=2000, help="timed steps per repeat")
    ap.add_argument("--threads", type=int, default=1, help="Numba threads")
    ap.add_argument("--tile", type=int, default=1,
                    help="stack this many copies of the packing along z (scaling runs)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats (median and best)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)

    numba.set_num_threads(args.threads)
    warm_up(args.threads)

    from dem_size.core import ModelParameters, Platens, Simulation, create_bonds
    from dem_size.specimen.packing import read_packing_csv

    base = read_packing_csv(args.packing)
    zb, zt = base.bounds_z()
    height = zt - zb
    pk = tiled(base, args.tile)
    zb, zt = pk.bounds_z()
    rss_before = current_rss_bytes()  # the scene's memory counts from here
    prm = ModelParameters(gamma=0.5)
    bonds = create_bonds(pk.x, pk.radius, pk.phase, prm.gamma)
    n_bonds = len(bonds)

    # platen speed: 2e-5 of strain of one packing height over all the steps, far
    # below the first break (and the same speed at every --tile, so that the strain
    # next to the platens, v / c_p, is the same too)
    total_steps = args.steps * (args.repeats + 1)
    sim = Simulation(pk.x, pk.radius, pk.phase, bonds, prm,
                     platens=Platens(zb, zt, speed=0.0, end_friction=0.2),
                     threads=args.threads)
    del bonds, pk, base
    speed = 0.5 * 2e-5 * height / (total_steps * sim.dt)
    sim.platen_speed = speed

    sim.run(args.steps)  # warm-up on the real scene (caches, first neighbour list)
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        sim.run(args.steps)
        times.append(time.perf_counter() - t0)
    broken = int(np.count_nonzero(sim.bond_state))
    if broken:
        print(f"warning: {broken} bonds broke during the benchmark", file=sys.stderr)

    n = sim.n
    wall = statistics.median(times)
    out = {
        "packing": str(args.packing),
        "tile": args.tile,
        "particles": n,
        "bonds": n_bonds,
        "steps": args.steps,
        "speed_up_basis": "median of the repeats",
        "repeats": args.repeats,
        "threads": args.threads,
        "wall_s": wall,
        "best_wall_s": min(times),
        "particle_steps_per_s": n * args.steps / wall,
        "best_particle_steps_per_s": n * args.steps / min(times),
        "ns_per_particle_step": wall / (n * args.steps) * 1e9,
        "dt_s": sim.dt,
        "state_bytes_per_particle": sim.state_nbytes() / n,
        # resident memory the process gained for the scene, everything included
        "rss_growth_bytes_per_particle": (current_rss_bytes() - rss_before) / n,
        "broken_bonds": broken,
        "contact_candidates": int(sim.pair_j.shape[0]),
        "neighbour_rebuilds": sim.n_rebuilds,
        "stress_mpa": float(np.mean(sim.platen_reactions)
                            / (math.pi * (np.ptp(sim.x[:, 0]) / 2) ** 2) / 1e6),
        "state_sha256": hashlib.sha256(np.ascontiguousarray(sim.x).tobytes()
                                       + sim.v.tobytes() + sim.theta.tobytes()).hexdigest(),
        "numba": numba.__version__,
        # when it started and ended: a log of benches beside a study
        "time_start_unix_s": started,
        "time_unix_s": time.time(),
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{n} particles, {n_bonds} bonds, {args.threads} thread(s), "
              f"{args.repeats} x {args.steps} steps")
        print(f"  {out['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s median "
              f"({out['best_particle_steps_per_s'] / 1e6:.2f} M best), "
              f"{wall:.3f} s per {args.steps} steps")
        print(f"  memory: {out['state_bytes_per_particle']:.0f} B/particle in the scene's "
              f"arrays, {out['rss_growth_bytes_per_particle']:.0f} B/particle of RSS growth")
        print(f"  broken bonds {broken}, state sha256 {out['state_sha256'][:16]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
