#!/usr/bin/env python
"""How deep a mould's wall effect reaches, and where a packing's time goes.

For each case and seed, makes the packing of the mould (a cored specimen's
larger mould, `coring_mould`, or a cast specimen's own) uncached on one
thread with `pack_cylinder`, and prints

- its DEM steps, neighbour-list rebuilds and CPU seconds in the growth (the
  radii grown in `growth_stages` stages of `steps_per_stage` steps) and in the
  relaxation that follows (until the overlaps are small, taking out a few
  mortar spheres where it jams), its bulk solid fraction and aggregate share;
- the profile of solid fraction and aggregate share of the solid against the
  depth below the mould's wall and below its end plates, in bins of
  ``--bin-mm`` to ``--depth-mm`` (`specimen.wall_layer.depth_profile`), the
  mean over the seeds with its standard error and relative to the bulk;
- for a cored case, what a cored specimen's outer layer (the run's wall
  layer, `WALL_LAYER_PER_D_MAX` d_max) would hold at each coring margin: the
  mould's solid fraction and aggregate share between the margin and the
  margin plus that layer, relative to the bulk (today's margin is
  `CORING_MARGIN` d_max). A bin cut by the layer's bounds counts with the
  share of its depth inside them. This is the material's volume in that
  band of the mould, a proxy for the run's `wall_*` figures, which count the
  spheres whose centres lie in the layer (a cored specimen keeps the spheres
  its drill cuts).

Every "relative" figure is a ratio of means: the mean over the seeds of the
bin's (or layer's) figure over the mean of the bulk's. The +- is the standard
error over the seeds of the figure itself. ``--trace`` prints the mean and
largest overlap at every check of the relaxation (every 500 steps; version 2
of the generator, every 100).
``--from-json FILE`` prints the tables again from the JSON lines of an
earlier ``--json`` run (the profiles are in them), without packing (with
``--json``, the JSON line again, its margin table recomputed).

    python scripts/mould_profile.py --case cored:50:2 --seeds 0 1 2 3
    python scripts/mould_profile.py --case cored:50:2 --seeds 0 1 2 --growth-stages 12
    python scripts/mould_profile.py --from-json benchmarks/mould/cored50_default.txt

Cases are PREPARATION:D_MM:H_OVER_D. The growth and the relaxation are told
apart by the generator's last `scale_radii(1.0)`, which ends the growth; the
rebuilds and the run() calls are counted by wrapping `Simulation`'s methods.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np


def phase_counters():
    """Wrap Simulation.run, scale_radii and rebuild to count, per phase
    (growth, relaxation), the CPU seconds of run(), its steps and the rebuilds."""
    from dem_size.core import simulation

    c = {"phase": "growth", "cpu_s": {}, "steps": {}, "rebuilds": {}}
    S = simulation.Simulation
    run, scale, rebuild, minimize = S.run, S.scale_radii, S.rebuild, S.minimize

    def counted(method):
        def wrapped(self, n, *a, **k):
            t = time.process_time()
            out = method(self, n, *a, **k)
            p = c["phase"]
            c["cpu_s"][p] = c["cpu_s"].get(p, 0.0) + time.process_time() - t
            c["steps"][p] = c["steps"].get(p, 0) + n
            return out
        return wrapped

    def counted_scale(self, factor):
        if factor == 1.0:  # `_pack` rounds the radii to their sizes: the growth is over
            c["phase"] = "relaxation"
        return scale(self, factor)

    def counted_rebuild(self):
        p = c["phase"]
        c["rebuilds"][p] = c["rebuilds"].get(p, 0) + 1
        return rebuild(self)

    S.run, S.scale_radii, S.rebuild = counted(run), counted_scale, counted_rebuild
    S.minimize = counted(minimize)
    return c


def relaxation_trace():
    """Wrap the generator's relaxation check to print the overlaps at each one."""
    from dem_size.specimen import generate

    check = generate._relaxed

    def traced(sim, diameter, height):
        done = check(sim, diameter, height)
        mean, worst = generate.overlap_ratios(sim)
        print(f"    relaxation check at step {sim.step_count} of its Simulation: "
              f"{sim.n} spheres, mean overlap {mean:.2e}, largest {worst:.2e}"
              f"{', relaxed' if done else ''}", flush=True)
        return done

    generate._relaxed = traced


def layer_weights(edges: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The share of each bin's depth that lies between lo and hi."""
    return np.clip((np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo))
                   / np.diff(edges), 0.0, 1.0)


def report(case: str, mould_d: float, rows: list[dict], edges: np.ndarray, d_max: float,
           cored: bool, layer: float, margin_now: float) -> list[dict]:
    """Print the seeds' lines, the profile and (cored) the margin table; return the
    margin table's rows."""
    g = lambda r, k, p: r.get(f"{k}_{p}", 0)  # noqa: E731
    print(" seed  particles  steps growth/relax  rebuilds growth/relax  cpu_s growth/relax/all"
          "  bulk solid  bulk aggregate  mean/max overlap")
    for r in rows:
        print(f" {r['seed']:>4}  {r['particles']:>9}  {g(r, 'steps', 'growth'):>6} / "
              f"{g(r, 'steps', 'relaxation'):<6}  {g(r, 'rebuilds', 'growth'):>8} / "
              f"{g(r, 'rebuilds', 'relaxation'):<7}  {g(r, 'cpu_s', 'growth'):>7.1f} / "
              f"{g(r, 'cpu_s', 'relaxation'):.1f} / {r['cpu_s']:.1f}  {r['bulk_solid']:>10.4f}"
              f"  {r['bulk_aggregate']:>14.4f}  {r['mean_overlap_ratio']:.1e} / "
              f"{r['max_overlap_ratio']:.1e}")
    n = len(rows)
    nb = edges.shape[0] - 1
    arr = {k: np.array([r[k] for r in rows], float)
           for k in ("radial_solid", "radial_aggregate", "end_solid", "end_aggregate",
                     "bulk_solid", "bulk_aggregate")}

    def mean_se(v):
        se = v.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(v.shape[1:], np.nan)
        return v.mean(axis=0), se

    stats = {k: mean_se(v) for k, v in arr.items()}
    (bs, bs_se), (ba, ba_se) = stats["bulk_solid"], stats["bulk_aggregate"]
    deep = edges[-1]
    print(f"mean over {n} seeds: bulk solid {bs:.4f} +- {bs_se:.4f}, bulk aggregate share "
          f"{ba:.4f} +- {ba_se:.4f} (the bulk: over {deep * 1e3:g} mm from the wall and the "
          f"ends); (rel): the mean of the bin's figure over the mean of the bulk's")
    print(" depth mm  | below the wall: solid (rel)   aggregate (rel)  "
          "| below the ends: solid (rel)   aggregate (rel)")
    for i in range(nb):
        cells = []
        for k, ref in (("radial_solid", bs), ("radial_aggregate", ba), ("end_solid", bs),
                       ("end_aggregate", ba)):
            m, se = stats[k][0][i], stats[k][1][i]
            cells.append(f"{m:.3f}+-{se:.3f} ({m / ref:.3f})")
        print(f" {edges[i] * 1e3:4.1f}-{edges[i + 1] * 1e3:<4.1f} | {cells[0]}  {cells[1]} | "
              f"{cells[2]}  {cells[3]}")
    margins = []
    if not cored:
        return margins
    print(f"a cored specimen's outer layer ({layer * 1e3:g} mm) at each coring margin "
          f"(today's {margin_now:g} d_max): the mould's figures between the margin and the "
          f"margin plus the layer (bins cut by its bounds in part), mean over the seeds "
          f"+- standard error, and over the bulk's mean")
    r_out = mould_d / 2
    vol = math.pi * ((r_out - edges[:-1]) ** 2 - (r_out - edges[1:]) ** 2)

    def layer_figures(lo):
        """Solid fraction and aggregate share of each seed's layer from lo."""
        w = vol * layer_weights(edges, lo, lo + layer)
        solid = arr["radial_solid"] @ w / w.sum()
        agg = (arr["radial_aggregate"] * arr["radial_solid"]) @ w / (arr["radial_solid"] @ w)
        return solid, agg

    agg_now = layer_figures(margin_now * d_max)[1]
    print("  (paired: each seed's aggregate share over its own at today's margin, less 1, "
          "mean +- standard error)")
    for m in np.arange(0.25, (deep - layer) / d_max + 1e-9, 0.25):
        lo = m * d_max
        solid, agg = layer_figures(lo)
        (sm, sse), (am, ase), (pm, pse) = mean_se(solid), mean_se(agg), mean_se(agg / agg_now - 1)
        margins.append({"margin_d_max": float(m), "depth_mm": [lo * 1e3, (lo + layer) * 1e3],
                        "solid": float(sm), "solid_rel": float(sm / bs),
                        "aggregate": float(am), "aggregate_rel": float(am / ba),
                        "aggregate_paired": float(pm), "aggregate_paired_se": float(pse)})
        print(f"  margin {m:4.2f} d_max ({lo * 1e3:4.1f}-{(lo + layer) * 1e3:4.1f} mm): solid "
              f"{sm:.3f} +- {sse:.3f} ({sm / bs:.3f}), aggregate share {am:.3f} +- {ase:.3f} "
              f"({am / ba:.3f}; paired {100 * pm:+.1f} +- {100 * pse:.1f} %)")
    return margins


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", action="append", default=[],
                    help="PREPARATION:D_MM:H_OVER_D (repeatable; default cored:50:2)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--bin-mm", type=float, default=1.0)
    ap.add_argument("--depth-mm", type=float, default=None,
                    help="deepest bin edge (default 2 d_max)")
    ap.add_argument("--growth-stages", type=int, default=None,
                    help="the generator's growth stages (default: its own, 24)")
    ap.add_argument("--steps-per-stage", type=int, default=None,
                    help="the generator's steps per growth stage (default: its own, 300)")
    ap.add_argument("--generator", default=None,
                    help="the generator's version (default: GENERATOR_VERSION; 2 has no "
                         "growth, its steps all count as the relaxation's)")
    ap.add_argument("--trace", action="store_true",
                    help="print the overlaps at every relaxation check")
    ap.add_argument("--from-json", type=argparse.FileType("r"), default=None, metavar="FILE",
                    help="print the tables from the JSON lines of an earlier --json run")
    ap.add_argument("--json", action="store_true", help="one JSON line per case too")
    args = ap.parse_args(argv)

    from dem_size.config.material import load_material
    from dem_size.specimen.generate import (CAST, CORING_MARGIN, FIRE_GENERATOR,
                                            GENERATOR_VERSION, coring_mould, pack_cylinder)
    from dem_size.specimen.wall_layer import WALL_LAYER_PER_D_MAX, depth_profile

    grading = load_material().grading()
    d_max = grading.aggregate_diameters[1]
    layer = WALL_LAYER_PER_D_MAX * d_max
    if args.from_json:
        for line in args.from_json:
            if not line.startswith("{"):
                continue
            saved = json.loads(line)
            edges = np.array(saved["edges_mm"]) * 1e-3
            prep, d_mm, ratio = saved["case"].split(":")
            d = float(d_mm) * 1e-3
            mould_d = d if prep == CAST else coring_mould(d, float(ratio) * d, grading)[0]
            print(f"\n{saved['case']} (from {args.from_json.name}): mould D "
                  f"{mould_d * 1e3:g} mm; generator options {saved['options'] or 'its own'}")
            saved["margins"] = report(saved["case"], mould_d, saved["seeds"], edges, d_max,
                                      prep != CAST, layer, CORING_MARGIN)
            if args.json:
                print(json.dumps(saved))
        return 0

    from dem_size.threads import set_threads

    set_threads(1)
    options = {}
    if args.growth_stages is not None:
        options["growth_stages"] = args.growth_stages
    if args.steps_per_stage is not None:
        options["steps_per_stage"] = args.steps_per_stage
    if args.generator is not None:
        options["generator"] = args.generator
    depth = 2.0 * d_max if args.depth_mm is None else args.depth_mm * 1e-3
    nb = int(round(depth / (args.bin_mm * 1e-3)))
    edges = np.linspace(0.0, depth, nb + 1)
    pack_cylinder(0.02, 0.02, grading, 0, threads=1, **options)  # the kernels compiled first
    counters = phase_counters()
    if args.trace:
        relaxation_trace()
    print(f"grading d_max {d_max * 1e3:g} mm; generator options {options or 'its own'}; "
          f"load {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    for case in args.case or ["cored:50:2"]:
        prep, d_mm, ratio = case.split(":")
        d = float(d_mm) * 1e-3
        h = float(ratio) * d
        mould_d, mould_h = (d, h) if prep == CAST else coring_mould(d, h, grading)[:2]
        print(f"\n{case}: mould D {mould_d * 1e3:g} x H {mould_h * 1e3:g} mm")
        rows = []
        for seed in args.seeds:
            for key in ("cpu_s", "steps", "rebuilds"):
                counters[key].clear()
            counters["phase"] = ("relaxation" if options.get("generator", GENERATOR_VERSION)
                                 == FIRE_GENERATOR else "growth")
            c0 = time.process_time()
            packing, rep = pack_cylinder(mould_d, mould_h, grading, seed, threads=1, **options)
            cpu = time.process_time() - c0
            prof = depth_profile(packing, mould_d, mould_h, edges)
            rows.append({"case": case, "seed": seed, "particles": len(packing),
                         "steps": rep.steps, "cpu_s": cpu,
                         **{f"{k}_{p}": counters[k].get(p, 0)
                            for k in ("steps", "rebuilds", "cpu_s")
                            for p in ("growth", "relaxation")},
                         "mean_overlap_ratio": rep.mean_overlap_ratio,
                         "max_overlap_ratio": rep.max_overlap_ratio,
                         **{k: (v.tolist() if isinstance(v, np.ndarray) else v)
                            for k, v in prof.items()}})
            print(f"  seed {seed}: {len(packing)} spheres, {cpu:.1f} CPU s", flush=True)
        margins = report(case, mould_d, rows, edges, d_max, prep != CAST, layer, CORING_MARGIN)
        if args.json:
            print(json.dumps({"case": case, "options": options, "mould_d_mm": mould_d * 1e3,
                              "mould_h_mm": mould_h * 1e3, "edges_mm": (edges * 1e3).tolist(),
                              "seeds": rows, "margins": margins}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
