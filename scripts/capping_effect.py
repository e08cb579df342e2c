"""What capping the sawn ends of a cored specimen does (issue 16, point 2):
each cored packing compressed twice, its ends capped (`CappedCompression`: a
rigid cap bonded to each end, as ASTM C617 capping gives) and uncapped (the
rough cut ends straight on the platens, `Compression`), printing the gauge
modulus, the platen modulus, the peak stress and strain of both.

    python scripts/capping_effect.py --diameter-mm 30 --seeds 0 1 2

The packings come from the cache (made where missing), as a study's cored runs
take them; default loading, steel platens (end friction 0.2) where uncapped.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from dem_size.config.loading import Loading
from dem_size.config.material import load_material
from dem_size.experiment.compression import run_compression
from dem_size.specimen.cache import cached_packing

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ("modulus_gpa", "platen_modulus_gpa", "peak_stress_mpa", "peak_strain")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--material", default=str(ROOT / "configs" / "concrete.yaml"))
    p.add_argument("--diameter-mm", type=float, default=30.0)
    p.add_argument("--aspect-ratio", type=float, default=2.0)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--end-friction", type=float, default=0.2)
    p.add_argument("--cache-dir", help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache)")
    a = p.parse_args()
    material = load_material(a.material)
    prm = material.model_parameters()
    d = a.diameter_mm * 1e-3
    loading = Loading(end_friction=a.end_friction)
    print(f"D {a.diameter_mm:g} mm, H/D {a.aspect_ratio:g}, cored, end friction "
          f"{a.end_friction:g} where uncapped")
    print(f"{'seed':>4} {'ends':>8} | {'E gauge':>8} {'E platen':>8} {'f_c':>7} {'eps_c':>8}"
          f" | {'s':>5}")
    results = {"capped": [], "uncapped": []}
    for seed in a.seeds:
        packing, _ = cached_packing(d, a.aspect_ratio * d, material.grading(), seed,
                                    a.cache_dir, threads=1, preparation="cored")
        for ends in results:
            t0 = time.perf_counter()
            r = run_compression(packing, prm, loading, threads=1, diameter=d, seed=seed,
                                capped=ends == "capped").attrs
            results[ends].append([r[k] for k in FIGURES])
            print(f"{seed:4d} {ends:>8} | {r['modulus_gpa']:8.2f} {r['platen_modulus_gpa']:8.2f} "
                  f"{r['peak_stress_mpa']:7.2f} {r['peak_strain']:8.5f} | "
                  f"{time.perf_counter() - t0:5.0f}", flush=True)
    print("\nmean over the seeds (GPa, GPa, MPa, -):")
    for ends, rows in results.items():
        m = np.mean(rows, axis=0)
        print(f"  {ends:>8}: " + ", ".join(f"{k} {v:.4g}" for k, v in zip(FIGURES, m)))
    c, u = np.mean(results["capped"], axis=0), np.mean(results["uncapped"], axis=0)
    print("  capped / uncapped: " + ", ".join(f"{k} {x / y:.3f}" for k, x, y in
                                             zip(FIGURES, c, u)))


if __name__ == "__main__":
    main()
