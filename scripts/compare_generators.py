#!/usr/bin/env python
"""The packing generator's versions side by side: what a specimen is made of.

For each case (preparation, diameter, aspect ratio), generator version and
seed, makes the specimen's packing uncached on one thread (`make_packing`)
and prints one row: its particles, DEM steps, CPU seconds, solid fraction,
aggregate share of the solid, and the wall-layer figures every run records
(`specimen.wall_layer.wall_layer_of` over the nominal cylinder, as
`batch.execute.specimen_attrs` takes them: solid fraction, bonds per particle and
aggregate share of the outer layer and of the core, the solid fraction next
to the end faces). Then, per case, the mean of every figure over the seeds
with its standard error for each version, and the difference of each version
from the first, paired seed by seed (the versions draw the same spheres from a
seed, in the same order, and differ only in where they put them), as mean +-
standard error of the paired differences.

    python scripts/compare_generators.py --case cast:50:2 --seeds 0 1 2 3 4 5 6 7 8 9
    python scripts/compare_generators.py --case cast:50:2 --generators 1 2 --json > FILE
    python scripts/compare_generators.py --from-json FILE [FILE ...]   # the tables again

Cases are PREPARATION:D_MM:H_OVER_D. ``--from-json`` reads the JSON lines of
earlier runs (one per packing, as ``--json`` prints them) and prints the tables
without packing. The kernels are compiled (or loaded from Numba's cache)
before anything is timed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

FIGURES = ("particles", "steps", "cpu_s", "solid_fraction", "aggregate_share",
           "wall_solid_fraction", "core_solid_fraction", "wall_bonds_per_particle",
           "core_bonds_per_particle", "wall_aggregate_fraction", "core_aggregate_fraction",
           "end_solid_fraction")


def mean_se(values: list[float]) -> tuple[float, float]:
    """The mean and its standard error (nan for one value)."""
    n = len(values)
    m = sum(values) / n
    if n < 2:
        return m, math.nan
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    return m, math.sqrt(var / n)


def summary(rows: list[dict]) -> str:
    """The per-case table: each version's mean +- standard error, and each
    version's paired difference from the first version listed."""
    out = []
    for case in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == case]
        versions = list(dict.fromkeys(r["generator"] for r in mine))
        by = {v: {r["seed"]: r for r in mine if r["generator"] == v} for v in versions}
        out.append(f"\n{case}: " + ", ".join(f"version {v} {len(by[v])} seeds"
                                            for v in versions))
        head = f"{'figure':<26}" + "".join(f"{'version ' + v:>22}" for v in versions)
        head += "".join(f"{v + ' - ' + versions[0] + ' (paired)':>26}" for v in versions[1:])
        out.append(head)
        for f in FIGURES:
            line = f"{f:<26}"
            for v in versions:
                m, se = mean_se([r[f] for r in by[v].values()])
                line += f"{m:>13.5g} +- {se:<6.2g}"
            for v in versions[1:]:
                seeds = sorted(set(by[v]) & set(by[versions[0]]))
                base = [by[versions[0]][s][f] for s in seeds]
                diff = [by[v][s][f] - b for s, b in zip(seeds, base)]
                m, se = mean_se(diff) if diff else (math.nan, math.nan)
                rel = m / (sum(base) / len(base)) if diff and sum(base) else math.nan
                line += f"{m:>12.4g} +- {se:<6.2g}({100 * rel:+.1f} %)"
            out.append(line)
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", action="append", default=[],
                    help="PREPARATION:D_MM:H_OVER_D (repeatable; default cast:50:2)")
    ap.add_argument("--generators", nargs="+", default=["1", "2"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--from-json", nargs="+", default=None, metavar="FILE",
                    help="print the tables from the JSON lines of earlier runs")
    ap.add_argument("--json", action="store_true", help="one JSON line per packing too")
    args = ap.parse_args(argv)

    if args.from_json:
        rows = []
        for name in args.from_json:
            with open(name) as fh:
                rows += [json.loads(line) for line in fh if line.startswith("{")]
        print(summary(rows))
        return 0

    from dem_size.config.material import load_material
    from dem_size.specimen.generate import GENERATORS, make_packing
    from dem_size.specimen.wall_layer import wall_layer_of
    from dem_size.threads import set_threads

    for v in args.generators:
        if v not in GENERATORS:
            ap.error(f"--generators: {v!r} is not one of {', '.join(GENERATORS)}")
    set_threads(1)
    material = load_material()
    grading = material.grading()
    for v in args.generators:  # the kernels compiled or loaded first, not timed
        make_packing(0.02, 0.02, grading, 0, threads=1, generator=v)
    rows = []
    print(f"{'case':<12} {'gen':>3} {'seed':>4} {'particles':>9} {'steps':>6} {'cpu_s':>6} "
          f"{'solid':>6} {'agg':>6} {'wall/core solid':>16} {'wall/core bonds':>16} "
          f"{'wall/core agg':>14} {'ends':>6}")
    for case in args.case or ["cast:50:2"]:
        prep, d_mm, ratio = case.split(":")
        d = float(d_mm) * 1e-3
        for v in args.generators:
            for seed in args.seeds:
                c0 = time.process_time()
                packing, report = make_packing(d, float(ratio) * d, grading, seed, prep,
                                               threads=1, generator=v)
                cpu = time.process_time() - c0
                # over the nominal cylinder, as a run records them (`specimen_attrs`)
                w = wall_layer_of(packing, d, material, (0.0, float(ratio) * d))
                row = {"case": case, "generator": v, "seed": seed, "particles": len(packing),
                       "steps": report.steps, "cpu_s": cpu,
                       "solid_fraction": report.solid_fraction,
                       "aggregate_share": report.aggregate_volume_fraction, **w}
                rows.append(row)
                print(f"{case:<12} {v:>3} {seed:>4} {len(packing):>9} {report.steps:>6} "
                      f"{cpu:>6.1f} {row['solid_fraction']:>6.3f} "
                      f"{row['aggregate_share']:>6.3f} "
                      f"{w['wall_solid_fraction']:>7.3f}/{w['core_solid_fraction']:<8.3f} "
                      f"{w['wall_bonds_per_particle']:>7.2f}/{w['core_bonds_per_particle']:<8.2f} "
                      f"{w['wall_aggregate_fraction']:>6.3f}/{w['core_aggregate_fraction']:<7.3f} "
                      f"{w['end_solid_fraction']:>6.3f}", flush=True)
                if args.json:
                    print(json.dumps(row), flush=True)
    print(summary(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
