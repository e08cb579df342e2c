"""What the surface compensation (`bonds.surface_compensation`, docs/model.md)
gives one study run's specimen: per band of depth of the sphere centres below
the mantle, the spheres, their mean bond count, that count weighted by their
factor s (`bonds.surface_sphere_factors`) and the mean and largest s; then the
share of the bonds with s > 1, their mean s and the spheres at the cap. The
packing comes from the cache (made where missing), as the study's run takes it;
nothing is simulated.

    python scripts/surface_factors.py docs/results/size_effect/surface_d50.yaml 28d3e58b84c73798
"""

from __future__ import annotations

import argparse

import numpy as np

from dem_size.core.bonds import SURFACE_FACTOR_MAX, bonds_per_particle, surface_sphere_factors
from dem_size.experiment.protocol import Specimen, mantle_depth, specimen_bonds
from study_rerun import run_packing, study_runs

BANDS_MM = (0.0, 1.25, 2.5, 5.0, 10.0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study")
    p.add_argument("run_id")
    p.add_argument("--cache-dir", help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache)")
    a = p.parse_args()
    study, (spec,) = study_runs(a.study, [a.run_id])
    d = spec.diameter_mm * 1e-3
    packing = run_packing(study, spec, cache_dir=a.cache_dir)
    prm = study.material.model_parameters()
    zb, zt = packing.bounds_z()
    bonds = specimen_bonds(packing, prm, Specimen(zb, zt, d), spec.seed)
    n = bonds_per_particle(len(packing.radius), bonds)
    depth = mantle_depth(packing.x, d)
    s = surface_sphere_factors(n, packing.radius, packing.phase, depth, prm.gamma)
    print(f"run {a.run_id}: D {spec.diameter_mm:g} mm, H/D {spec.aspect_ratio:g}, seed {spec.seed}, "
          f"{len(n)} spheres, {len(bonds)} bonds, compensation "
          f"{'on' if prm.surface_compensation else 'off (the factors it would give)'}")
    print("centre depth [mm]  spheres  bonds/sphere  x s     mean s  max s")
    edges = (*BANDS_MM, np.inf)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (depth >= lo * 1e-3) & (depth < hi * 1e-3)
        label = f"{lo:g}-{hi:g}" if np.isfinite(hi) else f">{lo:g}"
        print(f"{label:>17} {sel.sum():8d} {n[sel].mean():13.2f} {(n * s)[sel].mean():6.2f} "
              f"{s[sel].mean():8.3f} {s[sel].max():6.2f}")
    f = 0.5 * (s[bonds.i] + s[bonds.j])
    print(f"bonds with s > 1: {np.mean(f > 1):.3f}; mean s of the bonds {f.mean():.4f}; "
          f"spheres at the cap ({SURFACE_FACTOR_MAX:g}) {int(np.sum(s >= SURFACE_FACTOR_MAX))}")


if __name__ == "__main__":
    main()
