#!/usr/bin/env python
"""Roofline of the DEM core: how far one step is from this CPU's limits.

Prints (a) the floating-point operations and the bytes each kernel of a step
does per element (bond, contact candidate, particle), counted by hand from
dem_size/core/kernels.py (the table `COUNTS` below, with the reasoning per
term); (b) this CPU's peak: its model and clock (/proc/cpuinfo), the vector
width the compiled kernels really use (counted in their generated assembly),
the floating-point peak that follows from it, and the bandwidth of a
numpy STREAM-like triad on one thread, at the step's working-set size and
on arrays larger than the last-level cache; (c) the measured time per step,
split by kernel, on the reference specimen (the packing of
scripts/bench_throughput.py, bonded and loaded as there), and from (a)-(c)
the achieved GFLOP/s and GB/s per kernel against the roofline, and each part's
ceiling: the least time its instructions (the issue limits of the core,
`FP_PER_CYCLE` and the load and store ports), its divisions and square roots
(timed) or its streamed bytes (at the triad's bandwidth) allow.

    python scripts/roofline.py                 # about 1-2 minutes, 1 thread
    python scripts/roofline.py --explain --json

Counting conventions: one flop per +, -, *, / and sqrt (an FMA is 2);
compares, min/max, selects, abs and copysign are not flops (listed apart as
"other"). Bytes are those a kernel's loads and stores touch per element,
split into *streamed* arrays (read in index order: prefetchable, full cache
lines used) and *gathered* ones (indexed by a particle number j of the
element: random access, a 64-byte line fetched for 24-48 useful bytes).
Scratch that stays in L1 (the bond block's tin/tout, 17 + 11 rows of 64
numbers) is listed apart; it is traffic of the load/store ports, not of the
memory system.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

# --------------------------------------------------------------------------
# (a) The counts, read off dem_size/core/kernels.py
# --------------------------------------------------------------------------
# Each row: kernel, element, flops, other ops, streamed bytes (read, written),
# gathered bytes (read, written), reasoning. "per bond" counts every live bond
# (the bond law runs on all of them, broken ones too); "per candidate" every
# entry of the contact list; "in contact" is the extra work of a candidate that
# overlaps (the fraction is measured on the scene).
COUNTS = [
    dict(kernel="bond gather", element="bond", flops=3, other=0,
         stream_r=8 + 8, stream_w=0, gather_r=48 + 48, gather_w=0, scratch=9 * 8,
         why="_gather_bond_block: reads bond_i, bond_j (8 B each, streamed); pstate[i] "
             "and pstate[j] (x and theta, 48 B of a 64-byte row each, gathered; pstate[i] "
             "repeats for the ~6 bonds of i, pstate[j] is a particle near i in the "
             "spatial order); 3 subtractions d = x_j - x_i; writes the 9 scratch rows of "
             "tin (L1): 14 loads and 9 stores a bond."),
    dict(kernel="bond law", element="bond", flops=151, other=12,
         stream_r=64 + 1 + 1 + 8 + 8, stream_w=0, gather_r=0, gather_w=0,
         scratch=(9 + 12) * 8,
         why="_bond_law_block: |d| 5 + sqrt; normal and arms (1 - rho, 1 / |d|, 9 mul) 11; "
             "du = (d - d0) + theta_j x d_cj - theta_i x d_ci 27; u_n 1; du.n 5; u_s 6; "
             "theta_j - theta_i 3; its n-component 5, twist 3, bending 3; beta Rb 1; "
             "kappa = max(kappa, u_n + beta Rb |th_b|) 8; uf 1; g (2 sub, 2 mul, 1 div) 5; "
             "tau (|u_s| 6, beta Rb |rn| 1, sum 1, g alpha 2) 10; f L0 1; tau_c 4; "
             "g k_n, g k_s, f_rot Rb^2, k_b, k_t 8; F_n 1; F_j 9; M 9; T_i 12; T_j 12 "
             "= 151, of them 3 sqrt and 2 div; other: 2 max, ~10 compares/selects "
             "(family, state, softening, codes). Streams the bond's 8 constants from the "
             "column-major bond_geom (64 B), bond_family and bond_state (1 B each), "
             "bond_kappa and bond_strength (8 B each); reads the 9 rows of tin, writes "
             "the 12 of tout."),
    dict(kernel="bond apply", element="bond", flops=12, other=2,
         stream_r=0, stream_w=8, gather_r=48, gather_w=48, scratch=12 * 8 + 8 + 8,
         why="_chunk_forces' loop over the block: bond_kappa written (8 B); bond_i, "
             "bond_j read again (L1 hits of the gather: scratch), the 12 rows of tout; "
             "6 adds into the running sums of i, 6 adds into the chunk buffer row of j "
             "(48 B of a 64-byte row, read and written, gathered); 2 compares (code, "
             "softens), and the branch where i changes. Breaking and softening bonds "
             "take other paths (none in the benchmark, where no bond softens)."),
    dict(kernel="contact test", element="candidate", flops=10, other=1,
         stream_r=8 + 8, stream_w=24, gather_r=8 + 8 + 24 + 24, gather_w=0, scratch=0,
         why="_contact_law up to the overlap test: pair_i, pair_j (streamed), radius[i], "
             "radius[j], x[i], x[j] (gathered; i repeats); d 3, |d|^2 5, r_i + r_j 1, its "
             "square 1 = 10; a candidate apart writes its zeroed spring pair_us (24 B)."),
    dict(kernel="contact law", element="in contact", flops=149, other=6,
         stream_r=24, stream_w=0, gather_r=48 + 48 + 2, gather_w=48, scratch=0,
         why="the rest of _contact_law for an overlapping pair: sqrt, delta, r_i / reach, "
             "normal and arms 14; k_n (pi Rb^2 / (r_i/E_i + r_j/E_j)) 6; k_t 1; "
             "relative velocity of the contact points 27; its normal part 5; spring "
             "rotated into the tangent plane (|s|^2, s.n, s -= (s.n) n, |s_t|^2, "
             "sqrt(ratio), rescale) 26; s += dv_t dt 12; F_n, |F_t|, cap 9; F_j 9; "
             "T_i, T_j 18; 12 adds into the sums (as for bonds) = 149; reads pair_us (24 B; "
             "the zeroing write above becomes this write), v and w of i and j (gathered, "
             "96 B), phase of both (2 B); buffer row of j read and written (48 B each)."),
    dict(kernel="chunk sums", element="particle", flops=6, other=2,
         stream_r=24 + 24 + 48, stream_w=48 + 48 + 48, gather_r=0, gather_w=0, scratch=0,
         why="interaction_forces around the chunks: the pstate mirror (reads x, theta "
             "48 B, writes 48 B of a 64-byte row), the zeroing of each buffer row (48 B "
             "written), and the final sums (reads the buffer row of each chunk that covers "
             "the particle, 48 B, ~1.1 of them, 6 adds; writes force and torque, 48 B)."),
    dict(kernel="platens", element="candidate", flops=30, other=4,
         stream_r=8, stream_w=0, gather_r=8 + 8 + 1 + 16 + 16 + 16 + 48, gather_w=16 + 48,
         scratch=0,
         why="platen_forces per platen candidate in contact: the candidate index "
             "(streamed); radius, z, phase, v_x,y, w_x,y, platen_us (16 B), force and "
             "torque (read and written) of that particle (gathered); overlap 2, k_n 2, "
             "F_n 1, force_z 2, reaction 1, contact-point velocity 4, trial spring 4, k_t 1, "
             "|F_t| 5, cap 1, F_t 2, force 2, torque 3 = 30."),
    dict(kernel="kick-drift", element="particle", flops=107, other=9,
         stream_r=24 * 7 + 8 * 3, stream_w=24 * 6 + 8, gather_r=0, gather_w=0, scratch=0,
         why="kick_drift: per component of force and torque (6) the damped kick "
             "(half f inv_m 2, + v 1, damping |f| 1, f - copysign 1, v + dt f inv_m 3) 48; "
             "damping work (f0 - f)(v0 + v1) + (t0 - t)(w0 + w1) + grip (...) 12 per axis "
             "36, its update 2; drift x += dt v, theta += dt w, |x - x_ref|^2 7 per axis 21 "
             "= 107; other: abs, copysign (6 each, not counted), 2 selects, the skin test. "
             "Reads force, torque, v, w, x, theta, x_ref (24 B each), inv_mass, "
             "inv_inertia, damping_work (8 B each); writes force, torque, v, w, x, theta "
             "and damping_work. All streamed."),
]


def count_totals(row, n_elements):
    by = row["stream_r"] + row["stream_w"] + row["gather_r"] + row["gather_w"]
    return row["flops"] * n_elements, by * n_elements


# --------------------------------------------------------------------------
# (b) This CPU: model, clock, the vector width of the compiled kernels, a triad
# --------------------------------------------------------------------------
def cpu_info():
    info = {}
    with open("/proc/cpuinfo") as f:
        text = f.read()
    first = text.split("\n\n")[0]
    for line in first.splitlines():
        if ":" in line:
            k, v = line.split(":", 1)
            info[k.strip()] = v.strip()
    flags = set(info.get("flags", "").split())
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    except OSError:
        lscpu = ""
    caches = dict(re.findall(r"^(L\w+) cache:\s+(.+)$", lscpu, re.M))
    return {
        "model": info.get("model name", "?"),
        "family_model": f"{info.get('cpu family', '?')}/{info.get('model', '?')}",
        "mhz": float(info.get("cpu MHz", "nan")),
        "avx2": "avx2" in flags, "fma": "fma" in flags, "avx512f": "avx512f" in flags,
        "cores": len(re.findall(r"^processor", text, re.M)),
        "caches": caches,
    }


def asm_census(kernel):
    """Register and instruction census of a compiled kernel's assembly. The
    kernel is compiled afresh (same options, no cache) for the signature it was
    called with: code loaded from Numba's cache carries no assembly text."""
    options = {k: v for k, v in kernel.targetoptions.items() if k not in ("cache", "nopython")}
    fresh = numba.njit(cache=False, **options)(kernel.py_func)
    sig = kernel.signatures[0]
    fresh.compile(sig)
    asm = fresh.inspect_asm(sig)
    regs = collections.Counter(re.findall(r"%(xmm|ymm|zmm)\d+", asm))
    fp = re.compile(r"^\s+(v(?:fn?m(?:add|sub)\d{3}|add|sub|mul|div|sqrt|min|max)(p|s)d)\s",
                    re.M)
    packed = collections.Counter()
    scalar = collections.Counter()
    packed_width = collections.Counter()
    for m in fp.finditer(asm):
        line = asm[m.start():asm.find("\n", m.start())]
        if m.group(2) == "p":
            packed[m.group(1)] += 1
            packed_width["zmm" if "zmm" in line else "ymm" if "ymm" in line else "xmm"] += 1
        else:
            scalar[m.group(1)] += 1
    gathers = len(re.findall(r"^\s+vgather\w+\s", asm, re.M))
    spills = len(re.findall(r"^\s+v\w+\s.*\(%rsp\)", asm, re.M))
    return {"registers": dict(regs), "packed_fp": sum(packed.values()),
            "gathers": gathers, "stack_operands": spills,
            "packed_width": dict(packed_width), "scalar_fp": sum(scalar.values()),
            "top_packed": packed.most_common(4), "top_scalar": scalar.most_common(4)}


def triad_bandwidth(n, repeats):
    """Bytes per second of a = b + s c on n doubles with numpy, one thread: two
    passes (t = s c; a = b + t), 5 arrays of traffic of 8 n bytes (the write
    allocate of the stores not counted, as in STREAM)."""
    b = np.random.default_rng(0).random(n)
    c = np.random.default_rng(1).random(n)
    a = np.empty(n)
    t = np.empty(n)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.multiply(c, 3.0, out=t)
        np.add(b, t, out=a)
        best = min(best, time.perf_counter() - t0)
    return 5 * 8 * n / best


# Issue limits of the core, per cycle (Intel Golden Cove / Raptor Cove, the cores
# of Sapphire and Emerald Rapids: FMA units on ports 0 and 1, adders on 1 and 5;
# three load and two store ports). The ceilings below divide each part's
# instruction counts by them; division and square root, which run on one
# unpipelined unit, are timed instead (`divider_cycles`).
FP_PER_CYCLE = 3
LOADS_PER_CYCLE = 3
STORES_PER_CYCLE = 2


def divider_cycles(ghz, n=2048, calls=2000):
    """Cycles per element of a square root and of a division on this core,
    from numpy's vectorised loops on an array in L1 (their throughput per
    element is set by the divider and is the same at any vector width)."""
    a = np.random.default_rng(0).random(n) + 1.0
    out = np.empty(n)
    result = {}
    for name, fn in (("sqrt", lambda: np.sqrt(a, out=out)),
                     ("div", lambda: np.divide(a, a, out=out))):
        best = math.inf
        for _ in range(10):
            t0 = time.process_time()
            for _ in range(calls):
                fn()
            best = min(best, (time.process_time() - t0) / (calls * n))
        result[name] = best * ghz * 1e9
    return result


def copy_bandwidth(n, repeats):
    src = np.random.default_rng(0).random(n)
    dst = np.empty(n)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t0)
    return 2 * 8 * n / best


# --------------------------------------------------------------------------
# (c) The reference specimen, and the time of each part of a step
# --------------------------------------------------------------------------
def reference_scene(packing, steps_hint):
    from bench_throughput import warm_up
    from dem_size.core import ModelParameters, Platens, Simulation, create_bonds
    from dem_size.specimen.packing import read_packing_csv

    warm_up(1)
    pk = read_packing_csv(packing)
    zb, zt = pk.bounds_z()
    prm = ModelParameters(gamma=0.5)
    bonds = create_bonds(pk.x, pk.radius, pk.phase, prm.gamma)
    sim = Simulation(pk.x, pk.radius, pk.phase, bonds, prm,
                     platens=Platens(zb, zt, speed=0.0, end_friction=0.2), threads=1)
    sim.platen_speed = 0.5 * 2e-5 * (zt - zb) / (steps_hint * sim.dt)  # as the benchmark
    return sim


def dispatch_each_kernel(sim):
    """Call each kernel of the census once from Python, with arguments of the
    step's types and no effect on the state, so that its dispatcher holds the
    compiled code (one loaded from the cache by a caller does not)."""
    from dem_size.core import kernels
    p, b, law = sim._particles(), sim._live_bonds(), sim._law()
    tin = np.zeros(kernels.N_IN * kernels.BLOCK)
    tout = np.zeros(kernels.N_OUT * kernels.BLOCK)
    n = min(kernels.BLOCK, b.i.shape[0])
    kernels._gather_bond_block(0, n, p.pstate, b.i, b.j, tin)
    kernels._bond_law_block(0, n, b.geom, b.family, b.state, b.kappa.copy(), b.strength,
                            law.family_params, law.rotational_factor, tin, tout)
    us = np.zeros((1, 3))
    kernels._contact_law(0, 1, p.x, p.v, p.w, p.radius, law.phase_modulus, law.phase_friction,
                         p.phase, law.contact_shear_ratio, sim.dt, us, 0,
                         np.zeros((0, kernels.N_ROLL)), 0.0)
    none = np.zeros(0, dtype=np.int64)
    kernels.platen_forces(p.x, p.v, p.w, p.radius, law.phase_modulus, p.phase,
                          law.contact_shear_ratio, law.end_friction, sim.dt, none, 1, 0.0,
                          sim.platen_us, p.force, p.torque)
    kernels.kick_drift(p, sim.params.local_damping, sim.dt, 1.0, False, False)


def empty_bonds(sim):
    from dem_size.core import kernels
    n = sim.n
    z = np.zeros(0, dtype=np.int64)
    geom = np.zeros((kernels.N_GEOM, 0))
    return kernels.Bonds(z, z.copy(), geom, np.zeros(0, np.int8), np.zeros(0),
                         np.zeros(0, np.int8), np.zeros(n + 1, np.int64), np.zeros(0),
                         np.zeros((0, kernels.N_ROLL)))


def empty_pairs(sim):
    from dem_size.core import kernels
    z = np.zeros(0, dtype=np.int64)
    return kernels.Pairs(z, z.copy(), np.zeros((0, 3)), np.zeros(sim.n + 1, np.int64),
                         np.zeros((0, kernels.N_ROLL)))


def time_part(sim, part, repeats, rounds, bonds=None, pairs=None):
    """Median over ``rounds`` of the CPU time of one call of a probe part [s]
    (CPU time of the process: on one thread the share of a busy machine's
    cores that other processes take is left out; cache and clock sharing are
    not)."""
    from dem_size.core import kernels
    args = (sim._particles(), bonds if bonds is not None else sim._live_bonds(),
            pairs if pairs is not None else sim._pairs(), sim._chunks(), sim._platen_state(),
            sim._law(), sim.dt, sim.params.local_damping)
    kernels.roofline_probe(part, 2, *args)  # compile, caches warm
    times = []
    for _ in range(rounds):
        t0 = time.process_time()
        kernels.roofline_probe(part, repeats, *args)
        times.append((time.process_time() - t0) / repeats)
    return statistics.median(times)


def contact_fraction(sim):
    d = sim.x[sim.pair_j] - sim.x[sim.pair_i]
    reach = sim.radius[sim.pair_i] + sim.radius[sim.pair_j]
    return float(np.mean((d * d).sum(axis=1) < reach * reach)) if len(d) else 0.0


def platen_contacts(sim):
    from dem_size.core import kernels
    z, r = sim.x[:, 2], sim.radius
    zb = sim.platen_slots[kernels.PLATEN_Z_BOTTOM]
    zt = sim.platen_slots[kernels.PLATEN_Z_TOP]
    b = sim.bottom_candidates
    t = sim.top_candidates
    return (len(b) + len(t),
            int(np.count_nonzero(zb - (z[b] - r[b]) > 0) + np.count_nonzero(z[t] + r[t] - zt > 0)))


def main(argv=None) -> int:
    from bench_throughput import DEFAULT_PACKING
    from dem_size.core import kernels

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--packing", type=Path, default=DEFAULT_PACKING,
                    help="packing CSV; default: the reference packing (benchmarks/data/)")
    ap.add_argument("--steps", type=int, default=500, help="steps of the whole-step timing")
    ap.add_argument("--repeats", type=int, default=100, help="calls per timed round of a part")
    ap.add_argument("--rounds", type=int, default=5, help="timed rounds (median)")
    ap.add_argument("--json", action="store_true", help="also print one JSON object")
    ap.add_argument("--explain", action="store_true",
                    help="print the reasoning behind each count of (a)")
    args = ap.parse_args(argv)
    numba.set_num_threads(1)

    # ---------------- (b) the CPU
    cpu = cpu_info()
    ghz = cpu["mhz"] / 1e3
    sim = reference_scene(args.packing, args.steps * (args.rounds + 1))
    dispatch_each_kernel(sim)
    census = {name: asm_census(getattr(kernels, name))
              for name in ("_bond_law_block", "_gather_bond_block", "_contact_law",
                           "platen_forces", "kick_drift")}
    law_width = census["_bond_law_block"]["packed_width"]
    used_bits = 512 if law_width.get("zmm") else 256 if law_width.get("ymm") else 128
    lanes = used_bits // 64
    peak_isa = 2 * 2 * (8 if cpu["avx512f"] else 4 if cpu["avx2"] else 2) * ghz  # 2 FMA ports
    peak_used = 2 * 2 * lanes * ghz
    peak_scalar = 2 * 2 * 1 * ghz
    state_bytes = sim.state_nbytes()
    ws = max(state_bytes, 1 << 20)
    bw_ws = triad_bandwidth(ws // (5 * 8), 20)
    bw_l2 = triad_bandwidth((1 << 20) // (5 * 8), 50)
    bw_dram = triad_bandwidth(1 << 26, 3)  # 5 arrays of 512 MiB of traffic: > the L3
    copy_dram = copy_bandwidth(1 << 26, 3)
    divider = divider_cycles(ghz)

    # ---------------- (c) the scene and its timings
    sim.run(args.steps)  # the first neighbour list, caches warm
    n, n_bonds, n_pairs = sim.n, sim._live_i.shape[0], sim.pair_j.shape[0]
    frac = contact_fraction(sim)
    n_plat, n_plat_contact = platen_contacts(sim)
    step_times, step_walls = [], []
    for _ in range(args.rounds):
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run(args.steps)
        step_walls.append((time.perf_counter() - t0) / args.steps)
        step_times.append((time.process_time() - c0) / args.steps)
    t_step = statistics.median(step_times)
    t_step_wall = statistics.median(step_walls)
    R, K = args.repeats, args.rounds
    _ = time_part(sim, kernels.PROBE_INTERACTIONS, R, K)
    t_bonds_only = time_part(sim, kernels.PROBE_INTERACTIONS, R, K, pairs=empty_pairs(sim))
    t_pairs_only = time_part(sim, kernels.PROBE_INTERACTIONS, R, K, bonds=empty_bonds(sim))
    t_frame = time_part(sim, kernels.PROBE_INTERACTIONS, R, K, bonds=empty_bonds(sim),
                        pairs=empty_pairs(sim))
    t_gather = time_part(sim, kernels.PROBE_BOND_GATHER, R, K)
    t_law = time_part(sim, kernels.PROBE_BOND_LAW, R, K) - t_gather
    t_apply = t_bonds_only - t_frame - t_gather - t_law
    t_contacts = t_pairs_only - t_frame
    t_platens = time_part(sim, kernels.PROBE_PLATENS, R, K)
    t_kick = time_part(sim, kernels.PROBE_KICK_DRIFT, R, K)

    c = {r["kernel"]: r for r in COUNTS}
    # the ceiling of each part, in cycles per element, and what sets it
    law_fp = census["_bond_law_block"]["packed_fp"] / lanes / FP_PER_CYCLE
    law_div = 3 * divider["sqrt"] + 2 * divider["div"]
    ceilings = {
        "bond gather": (max(14 / LOADS_PER_CYCLE, 9 / STORES_PER_CYCLE),
                        "14 loads, 9 stores a bond"),
        "bond law": (max(law_fp, law_div),
                     f"divider: 3 sqrt + 2 div = {law_div:.1f} cycles (FP issue "
                     f"{law_fp:.1f} cycles at {lanes} lanes)"),
        "bond apply": (max(19 / LOADS_PER_CYCLE, 7 / STORES_PER_CYCLE),
                       "19 loads (tout, i, j, buffer row), 7 stores a bond"),
        "contacts": (None, "bandwidth"),
        "chunk sums": (None, "bandwidth"),
        "platens": (None, "bandwidth"),
        "kick-drift": (c["kick-drift"]["flops"] / FP_PER_CYCLE,
                       f"scalar FP issue, {c['kick-drift']['flops']} flops at "
                       f"{FP_PER_CYCLE} a cycle (bandwidth about the same; over 100 %: "
                       f"the clock is above the nominal one)"),
    }
    parts = [  # name, time, [(count row, elements)]
        ("bond gather", t_gather, [("bond gather", n_bonds)]),
        ("bond law", t_law, [("bond law", n_bonds)]),
        ("bond apply", t_apply, [("bond apply", n_bonds)]),
        ("contacts", t_contacts if n_pairs else 0.0, [("contact test", n_pairs),
                                                      ("contact law", frac * n_pairs)]),
        ("chunk sums", t_frame, [("chunk sums", n)]),
        ("platens", t_platens, [("platens", n_plat_contact)]),
        ("kick-drift", t_kick, [("kick-drift", n)]),
    ]

    print("(a) counts per element, from dem_size/core/kernels.py (flops; bytes streamed "
          "r+w / gathered r+w / L1 scratch)")
    for r in COUNTS:
        print(f"  {r['kernel']:13s} per {r['element']:10s} {r['flops']:4d} flops "
              f"(+{r['other']:2d} other)  streamed {r['stream_r']:3d}+{r['stream_w']:3d} B  "
              f"gathered {r['gather_r']:3d}+{r['gather_w']:3d} B  scratch {r['scratch']} B")
        if args.explain:
            print(f"      {r['why']}")
    print(f"\n(b) CPU: {cpu['model']} (family/model {cpu['family_model']}), {cpu['cores']} "
          f"cores, {cpu['mhz']:.0f} MHz (cpuinfo), caches {cpu['caches']}")
    print(f"  ISA: AVX2 {cpu['avx2']}, FMA {cpu['fma']}, AVX-512F {cpu['avx512f']}")
    for name, cs in census.items():
        print(f"  {name:18s} registers {cs['registers']}; packed FP {cs['packed_fp']} "
              f"{cs['packed_width']}, scalar FP {cs['scalar_fp']}, gathers {cs['gathers']}, "
              f"vector ops on the stack {cs['stack_operands']}; "
              f"{cs['top_packed'][:3]} / {cs['top_scalar'][:3]}")
    print(f"  the bond law is compiled {used_bits}-bit wide ({lanes} doubles a vector); "
          f"the other kernels are scalar")
    print(f"  DP peak per core: {peak_isa:.1f} GFLOP/s with the ISA's widest vectors "
          f"(2 FMA ports), {peak_used:.1f} at the width used, {peak_scalar:.1f} scalar")
    print(f"  divider: sqrt {divider['sqrt']:.2f}, div {divider['div']:.2f} cycles an "
          f"element (numpy, L1)")
    print(f"  triad (numpy, 1 thread): {bw_l2 / 1e9:.1f} GB/s at 1 MiB, "
          f"{bw_ws / 1e9:.1f} GB/s at the step's working set ({state_bytes / 2**20:.1f} MiB), "
          f"{bw_dram / 1e9:.1f} GB/s on arrays of 512 MiB, above the L3 (copy "
          f"{copy_dram / 1e9:.1f} GB/s)")
    ridge_ws = peak_used * 1e9 / bw_ws
    ridge_dram = peak_used * 1e9 / bw_dram
    print(f"  ridge point at the width used: {ridge_ws:.1f} flop/B (working-set bandwidth), "
          f"{ridge_dram:.1f} flop/B (memory)")

    print(f"\n(c) reference specimen: {n} particles, {n_bonds} bonds, {n_pairs} contact "
          f"candidates ({100 * frac:.1f} % in contact), {n_plat} platen candidates "
          f"({n_plat_contact} in contact); 1 thread")
    print(f"  whole step (Simulation.run, {args.steps} steps, median of {args.rounds}): "
          f"{t_step * 1e6:.0f} us of CPU = {n / t_step / 1e6:.2f} M particle-steps/s "
          f"({t_step_wall * 1e6:.0f} us of wall time = {n / t_step_wall / 1e6:.2f} M)")
    print(f"  times below: CPU time of the process per step, median of {K} rounds of {R} "
          f"calls of kernels.roofline_probe; {'load ' + open('/proc/loadavg').read()[:14]}")
    total = sum(p[1] for p in parts)
    print(f"  {'part':12s} {'us/step':>8s} {'share':>6s} {'ns/elem':>8s} {'GFLOP/s':>8s} "
          f"{'GB/s':>6s} {'flop/B':>6s} {'%FMApk':>6s} {'% bw':>5s} {'ceil ns':>7s} "
          f"{'% ceil':>6s}  bound")
    rows = []
    t_ceiling = 0.0
    for name, t, terms in parts:
        fl = sum(count_totals(c[k], m)[0] for k, m in terms)
        by = sum(count_totals(c[k], m)[1] for k, m in terms)
        elements = terms[0][1]
        if elements == 0:
            print(f"  {name:12s} {'-':>8s}   (none in this scene)")
            continue
        gf = fl / t / 1e9
        gb = by / t / 1e9
        ai = fl / by if by else float("nan")
        cycles, why = ceilings[name]
        # the streamed bytes at the working-set triad's bandwidth; the gathered rows
        # (pstate, buffer rows of particles near i in the spatial order) come back
        # from L1 and L2 again and again (the gather moves them faster than the triad)
        streamed = sum((c[k]["stream_r"] + c[k]["stream_w"]) * m for k, m in terms)
        t_bw = streamed / bw_ws
        if cycles is None or t_bw > cycles / (ghz * 1e9) * elements:
            ceiling = t_bw
            why = (f"bandwidth, {streamed / elements:.0f} B streamed at the triad's "
                   f"{bw_ws / 1e9:.0f} GB/s")
        else:
            ceiling = cycles / (ghz * 1e9) * elements
        t_ceiling += ceiling
        rows.append(dict(part=name, us=t * 1e6, ns_per_element=t / elements * 1e9,
                         gflops=gf, gbs=gb, intensity=ai, fma_peak_fraction=gf / peak_used,
                         bw_fraction=gb * 1e9 / bw_ws, ceiling_us=ceiling * 1e6,
                         ceiling_fraction=ceiling / t, bound=why))
        print(f"  {name:12s} {t * 1e6:8.1f} {100 * t / total:5.1f}% "
              f"{t / elements * 1e9:8.2f} {gf:8.2f} {gb:6.1f} {ai:6.2f} "
              f"{100 * gf / peak_used:5.1f}% {100 * gb * 1e9 / bw_ws:4.0f}% "
              f"{ceiling / elements * 1e9:7.2f} {100 * ceiling / t:5.0f}%  {why}")
    print(f"  sum of parts {total * 1e6:.0f} us (the whole step {t_step * 1e6:.0f} us; "
          f"the rest: the step loop, the stability checks, rebuilds)")
    fl_all = sum(count_totals(c[k], m)[0] for _, _, terms in parts for k, m in terms)
    by_all = sum(count_totals(c[k], m)[1] for _, _, terms in parts for k, m in terms)
    t_bound = max(fl_all / (peak_used * 1e9), by_all / bw_ws)
    print(f"  a step: {fl_all / 1e6:.2f} Mflop, {by_all / 2**20:.2f} MiB touched; "
          f"{fl_all / t_step / 1e9:.2f} GFLOP/s achieved "
          f"({100 * fl_all / t_step / 1e9 / peak_used:.1f} % of {peak_used:.1f}), "
          f"{by_all / t_step / 1e9:.1f} GB/s ({100 * by_all / t_step / bw_ws:.0f} % "
          f"of the working-set triad)")
    print(f"  classic roofline of a step (all flops at the FMA peak, all bytes at the "
          f"triad): {t_bound * 1e6:.0f} us = {n / t_bound / 1e6:.1f} M particle-steps/s")
    print(f"  sum of the parts' ceilings: {t_ceiling * 1e6:.0f} us = "
          f"{n / t_ceiling / 1e6:.1f} M particle-steps/s; the step reaches "
          f"{100 * t_ceiling / t_step:.0f} % of it")
    print(f"  8 M particle-steps/s needs {n / 8e6 * 1e6:.0f} us a step: "
          f"{100 * t_ceiling / (n / 8e6):.0f} % of the ceilings on average")
    if args.json:
        print(json.dumps(dict(cpu=cpu, census=census, peak_gflops=peak_used,
                              peak_isa_gflops=peak_isa, triad_ws=bw_ws, triad_1mib=bw_l2,
                              triad_dram=bw_dram, particles=n, bonds=n_bonds,
                              candidates=n_pairs, contact_fraction=frac, step_us=t_step * 1e6,
                              step_wall_us=t_step_wall * 1e6, divider_cycles=divider,
                              ceiling_us=t_ceiling * 1e6, parts=rows), default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
