"""Runs with a correlated strength field against the default on the same
packings (H/D 2): per run its peak, the paired ratio and the field's mean
factor over the specimen (`bonds.strength_factors` on the packing of its
seed, from the packing cache: a packing not cached is made); per (m, l,
friction, D) the means, CoVs, the ratio over the mean factor, and f(D) /
f(smallest D) both from the raw means and as the default's mean over all its
packings times the mean paired ratio (as scripts/paired_variants.py).
Markdown tables on stdout, with --csv the variant runs with their m and l.

    python scripts/field_pairs.py --base docs/results/size_effect/surface/summary.csv \\
        --variant 5:10:results/field_d50 --variant 10:10:results/field_m10_d50 ...
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from dem_size.config.material import load_material
from dem_size.core.bonds import create_bonds, strength_factors
from dem_size.specimen.cache import cached_packing

KEY = ["diameter_mm", "end_friction", "seed"]


def mean_factor(material, d_mm: float, seed: int, m: float, l_mm: float) -> float:
    packing, _ = cached_packing(d_mm * 1e-3, 2.0 * d_mm * 1e-3, material.grading(), seed)
    bonds = create_bonds(packing.x, packing.radius, packing.phase,
                         material.model_parameters().gamma)
    mid = 0.5 * (packing.x[bonds.i] + packing.x[bonds.j])
    return float(strength_factors(bonds.family, (m, m), seed, points=mid,
                                  correlation_length=l_mm * 1e-3).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", required=True, help="summary.csv of the default's runs")
    ap.add_argument("--variant", action="append", required=True, metavar="M:L_MM:FOLDER")
    ap.add_argument("--material", default="configs/concrete.yaml")
    ap.add_argument("--csv", help="write the variant runs (with m, l) here")
    args = ap.parse_args()
    material = load_material(args.material)
    base = pd.read_csv(args.base)
    base = base[(base.status == "done") & (base.aspect_ratio == 2.0) & (base.confinement_mpa == 0)]
    frames = []
    for spec in args.variant:
        m, l_mm, folder = spec.split(":", 2)
        df = pd.read_csv(Path(folder) / "summary.csv")
        df = df[df.status == "done"].copy()
        df["m"], df["l_mm"] = float(m), float(l_mm)
        frames.append(df)
    field = pd.concat(frames, ignore_index=True)
    if args.csv:
        field.to_csv(args.csv, index=False)
    p = field.merge(base[KEY + ["peak_stress_mpa"]], on=KEY, suffixes=("", "_base"))
    p["ratio"] = p.peak_stress_mpa / p.peak_stress_mpa_base
    p["fmean"] = [mean_factor(material, d, int(s), m, l)
                  for d, s, m, l in zip(p.diameter_mm, p.seed, p.m, p.l_mm)]
    p = p.sort_values(["m", "l_mm", "end_friction", "diameter_mm", "seed"],
                      ascending=[True, False, False, True, True])
    print("| m, l | D, friction, seed | default [MPa] | with the field [MPa] | ratio | field's mean factor "
          "| ratio / mean factor | gauge peak strain | steps | wall min |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in p.itertuples():
        print(f"| {r.m:g}, {r.l_mm:g} mm | {r.diameter_mm:.0f}, {r.end_friction:g}, {r.seed} "
              f"| {r.peak_stress_mpa_base:.2f} | {r.peak_stress_mpa:.2f} | {r.ratio:.3f} | {r.fmean:.3f} "
              f"| {r.ratio / r.fmean:.3f} | {r.peak_gauge_strain:.6f} | {int(r.steps):,} "
              f"| {r.wall_s / 60:.1f} |")
    print()
    print("| m, l | friction | D | runs | with the field [MPa] | CoV | default, same packings [MPa] "
          "| CoV | paired ratio | ratio / mean factor | f(D) / f(50), raw means "
          "| f(D) / f(50), default's 3-packing mean x paired ratio |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    cov = (lambda s: f"{100 * s.std() / s.mean():.1f} %" if len(s) > 1 else "")
    for (m, l_mm, mu), g in p.groupby(["m", "l_mm", "end_friction"], sort=False):
        ref = None
        for d, h in g.groupby("diameter_mm"):
            default = base[(base.diameter_mm == d) & (base.end_friction == mu)].peak_stress_mpa.mean()
            raw, est = h.peak_stress_mpa.mean(), default * h.ratio.mean()
            ref = ref or (raw, est)
            spread = f" ± {h.ratio.std():.3f}" if len(h) > 1 else ""
            print(f"| {m:g}, {l_mm:g} mm | {mu:g} | {d:.0f} | {len(h)} | {raw:.2f} "
                  f"| {cov(h.peak_stress_mpa)} | {h.peak_stress_mpa_base.mean():.2f} "
                  f"| {cov(h.peak_stress_mpa_base)} | {h.ratio.mean():.3f}{spread} "
                  f"| {(h.ratio / h.fmean).mean():.3f} | {raw / ref[0]:.3f} | {est / ref[1]:.3f} |")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
