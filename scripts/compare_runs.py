#!/usr/bin/env python
"""Whether two results folders of the same runs hold the same numbers, bit for
bit, and how their times compare: the check behind every "changes no number"
of BENCHMARKS.md (a code change against the code before, one CPU against
another).

    python scripts/compare_runs.py results/before results/after
    python scripts/compare_runs.py docs/results/size_effect/surface/summary.csv results/after

For the run ids both folders have done: each summary figure (identical or
not), every array of the run files (curves, break records, particle fields)
compared with NaNs equal, the other attributes but the times, threads and
versions (and the packing file's path in the config), and after's wall and loading seconds over before's
(median and range). Where ``before`` is a summary CSV (a committed study's,
whose run files are not kept), the summary figures of after's run files are
compared with its rows, which hold every figure to the last bit (Python's
shortest repr). Exit status 1 when any number differs.

    python scripts/compare_runs.py --by-parameters results/model4 results/model5

With --by-parameters, for runs of two model versions (whose run ids differ):
the runs are matched by diameter, aspect ratio, preparation, end friction,
confinement and seed (each side a results folder or a summary CSV), and each
summary figure's relative difference after - before is printed (median and
largest in size, and the mean with its sign) beside the scatter of that
figure between the seeds of a case (the coefficient of variation of before's
seeds, median over the cases): what a change of rounding moves against what
the packing moves; then the same for the means of each case over its seeds,
beside the standard error of before's mean. Exit status 0 (a report, not a
check).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from dem_size.store.runfile import read_run

FIGURES = ("peak_stress_mpa", "peak_strain", "peak_gauge_strain", "modulus_gpa",
           "poisson_ratio", "post_peak_slope_gpa", "steps", "n_particles", "n_bonds")
# attributes that say how a run was made, not what it gave
HOW = ("wall_s", "compression_wall_s", "worker", "threads", "threads_granted", "threads_granted_step",
       "version", "bond_compactions", "bond_drops", "bond_handovers")


def without_packing_path(config):
    """A run's config (YAML text) without its ``specimen.packing`` line: two
    folders made with their own packing caches name different files for the
    same packing (whose bytes the packing attributes and the arrays compare)."""
    if not isinstance(config, str):
        return config
    return "\n".join(line for line in config.split("\n")
                     if not line.startswith("  packing: "))


def run_files(folder: Path) -> dict[str, Path]:
    return {p.stem: p for p in sorted((folder / "runs").glob("*.h5"))}


def arrays(run: dict) -> dict[str, np.ndarray]:
    out = {k: v for k, v in run.items() if isinstance(v, np.ndarray)}
    for group in ("breaks", "particles"):
        out.update({f"{group}/{k}": v for k, v in run[group].items()})
    return out


def against_summary(csv: Path, after: Path) -> int:
    import pandas as pd
    rows = pd.read_csv(csv, dtype={"run_id": str}).set_index("run_id")
    files = run_files(after)
    ids = sorted(set(files) & set(rows.index))
    if not ids:
        print(f"no run of {after} is in {csv}", file=sys.stderr)
        return 2
    same = {f: 0 for f in FIGURES}
    for rid in ids:
        attrs = read_run(files[rid])["attrs"]
        for f in FIGURES:
            v1, v2 = rows.loc[rid, f], attrs.get(f)
            same[f] += bool(v1 == v2 or (v1 != v1 and v2 != v2))
            if not (v1 == v2 or (v1 != v1 and v2 != v2)):
                print(f"  {rid}: {f} {v1!r} in {csv.name}, {v2!r} now")
    print(f"{after} against {csv}: {len(ids)} run ids in both")
    for f in FIGURES:
        print(f"{f}: {same[f]} of {len(ids)} identical")
    return int(any(v < len(ids) for v in same.values()))


CASE = ("diameter_mm", "aspect_ratio", "preparation", "end_friction", "confinement_mpa",
        "seed")


def _summary(path: Path):
    import pandas as pd
    csv = path if path.suffix == ".csv" else path / "summary.csv"
    rows = pd.read_csv(csv, dtype={"run_id": str})
    return rows[rows["status"] == "done"] if "status" in rows else rows


def by_parameters(before: Path, after: Path) -> int:
    one, two = _summary(before), _summary(after)
    for side, rows in ((before, one), (after, two)):
        lacking = [c for c in CASE if c not in rows]
        if lacking:
            print(f"{side}: no column {', '.join(lacking)}: its runs cannot be matched",
                  file=sys.stderr)
            return 2
        twice = rows.duplicated(list(CASE))
        if twice.any():
            print(f"{side}: {int(twice.sum())} runs share their case and seed with another "
                  "(another material, rate or gauge?): not matched", file=sys.stderr)
            return 2
    both = one.merge(two, on=list(CASE), suffixes=("_1", "_2"), validate="one_to_one")
    if both.empty:
        print(f"no case done in both {before} and {after}", file=sys.stderr)
        return 2
    print(f"{after} against {before}: {len(both)} runs matched by {', '.join(CASE)}")
    figures = [f for f in FIGURES if f in one and f in two]
    for f in FIGURES:
        if f not in figures:
            sides = [str(p) for p, rows in ((before, one), (after, two)) if f not in rows]
            print(f"{f}: not in {' nor '.join(sides)}; not compared")
    cases = [c for c in CASE if c != "seed"]
    print(f"{'figure':<22} {'identical':>9} {'median |rel|':>13} {'largest |rel|':>14} "
          f"{'mean rel':>10} {'seed CV':>9}")
    for f in figures:
        a, b = both[f + "_1"].to_numpy(float), both[f + "_2"].to_numpy(float)
        same = int(np.sum((a == b) | (np.isnan(a) & np.isnan(b))))
        ok = np.isfinite(a) & np.isfinite(b) & (a != 0)
        rel = (b[ok] - a[ok]) / np.abs(a[ok])
        spread = one.groupby(cases)[f].agg(lambda v: np.std(v, ddof=1) / abs(np.mean(v))
                                           if len(v) > 1 and np.mean(v) != 0 else np.nan)
        cv = float(np.nanmedian(spread)) if np.isfinite(spread).any() else float("nan")
        if rel.size:
            print(f"{f:<22} {same:>5}/{len(both):<3} {np.median(np.abs(rel)):>13.2e} "
                  f"{np.abs(rel).max():>14.2e} {rel.mean():>+10.2e} {cv:>9.2e}")
        else:
            print(f"{f:<22} {same:>5}/{len(both):<3} {'':>13} {'':>14} {'':>10} {cv:>9.2e}")
    # the cases' means over the seeds both have done, against the standard error of
    # before's mean (its seeds' standard deviation over the square root of their number)
    print(f"case means over their seeds ({both.groupby(cases).ngroups} cases):")
    print(f"{'figure':<22} {'median |rel|':>13} {'largest |rel|':>14} {'std error':>10}")
    for f in [f for f in FIGURES[:6] if f in figures]:
        g = both.groupby(cases)
        m1, m2 = g[f + "_1"].mean(), g[f + "_2"].mean()
        se = g[f + "_1"].agg(lambda v: np.std(v, ddof=1) / np.sqrt(len(v)) / abs(np.mean(v))
                             if len(v) > 1 and np.mean(v) != 0 else np.nan)
        ok = np.isfinite(m1) & np.isfinite(m2) & (m1 != 0)
        rel = ((m2[ok] - m1[ok]) / m1[ok].abs()).abs()
        if len(rel):
            print(f"{f:<22} {rel.median():>13.2e} {rel.max():>14.2e} "
                  f"{float(np.nanmedian(se)) if np.isfinite(se).any() else float('nan'):>10.2e}")
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    p.add_argument("--by-parameters", action="store_true",
                   help="match runs by their parameters (two model versions) and print "
                        "the relative differences")
    a = p.parse_args()
    if a.by_parameters:
        return by_parameters(a.before, a.after)
    if a.before.suffix == ".csv":
        return against_summary(a.before, a.after)
    one, two = run_files(a.before), run_files(a.after)
    ids = sorted(set(one) & set(two))
    if not ids:
        print(f"no run done in both {a.before} and {a.after}", file=sys.stderr)
        return 2
    same = {f: 0 for f in FIGURES}
    n_arrays = n_differ = n_attrs_differ = 0
    wall, load = [], []
    for rid in ids:
        r1, r2 = read_run(one[rid]), read_run(two[rid])
        for f in FIGURES:
            v1, v2 = r1["attrs"].get(f), r2["attrs"].get(f)
            same[f] += v1 == v2 or (v1 != v1 and v2 != v2)
        for k in sorted(set(r1["attrs"]) | set(r2["attrs"])):
            if k in HOW or k.startswith("time_") or k in FIGURES:
                continue
            v1, v2 = r1["attrs"].get(k), r2["attrs"].get(k)
            if k == "config":  # where the packing file lay says how, not what
                v1, v2 = without_packing_path(v1), without_packing_path(v2)
            if not (v1 == v2 or (v1 != v1 and v2 != v2)):
                n_attrs_differ += 1
                print(f"  {rid}: attribute {k} differs: {v1!r} / {v2!r}")
        x1, x2 = arrays(r1), arrays(r2)
        for name in sorted(set(x1) | set(x2)):
            n_arrays += 1
            if name not in x1 or name not in x2 or not np.array_equal(
                    x1[name], x2[name], equal_nan=x1[name].dtype.kind == "f"):
                n_differ += 1
                print(f"  {rid}: {name} differs")
        for key, out in (("wall_s", wall), ("time_loading_s", load)):
            t1, t2 = r1["attrs"].get(key), r2["attrs"].get(key)
            if t1 and t2:
                out.append(t2 / t1)
    print(f"{a.after} against {a.before}: {len(ids)} run ids in both")
    for f in FIGURES:
        print(f"{f}: {same[f]} of {len(ids)} identical")
    print(f"run-file arrays (curves, break records, particle fields): {n_arrays} compared, "
          f"{n_differ} differ")
    print(f"other attributes (energies, packing, gauges; not times, threads or versions): "
          f"{n_attrs_differ} differ")
    for name, r in (("wall_s", wall), ("loading alone", load)):
        if r:
            print(f"{name} after over before: median {np.median(r):.3f}, range "
                  f"{min(r):.3f}-{max(r):.3f}")
    return int(n_differ > 0 or n_attrs_differ > 0 or any(v < len(ids) for v in same.values()))


if __name__ == "__main__":
    sys.exit(main())
