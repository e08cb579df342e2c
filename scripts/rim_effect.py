"""What the loose rim of a cast packing does to the strength (issue 18's
diameter trend): each packing of a study's cast runs compressed as cast, and
*drilled*: the same generator and seed packing a mould CORING_MARGIN largest
aggregates wider all round but of the same height, of which the particles with
their centres inside the specimen's mantle are kept (the mantle cut through the
bulk as a drill cuts it, the end faces moulded against the end planes as a cast
specimen's are, so that the platens and their friction load them as they load a
cast one: no caps, unlike `preparation: cored`).

    python scripts/rim_effect.py --diameter-mm 50 --seeds 0 1 2 --end-friction 0.02 0.2 \
        --preparation cast drilled

One line per run: the peak stress, peak strain, post-peak slope, and the
packing's wall-layer figures (docs/model.md; `specimen.wall_layer`): solid
fraction of the outer 2.5 mm and of the core, and the end faces'. The loading
is the study's default (240 transits to the expected peak, the fixed rate), so
a cast line is the lab-size study's run of that packing on this machine.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from dem_size.config.loading import Loading, parse_end_friction
from dem_size.config.material import load_material
from dem_size.experiment.compression import run_compression
from dem_size.specimen.cache import cached_packing
from dem_size.specimen.generate import CORING_MARGIN
from dem_size.specimen.packing import Packing
from dem_size.specimen.wall_layer import wall_layer_of

ROOT = Path(__file__).resolve().parents[1]


def drilled(diameter: float, height: float, material, seed: int, cache_dir=None,
            threads: int = 1) -> Packing:
    """The drilled specimen of the module doc, from the cache's cast packing of
    the wider mould (made where missing)."""
    margin = CORING_MARGIN * material.grading().aggregate_diameters[1]
    mould, _ = cached_packing(diameter + 2.0 * margin, height, material.grading(), seed,
                              cache_dir, threads=threads)
    inside = np.hypot(mould.x[:, 0], mould.x[:, 1]) < 0.5 * diameter
    return Packing(np.ascontiguousarray(mould.x[inside]), mould.radius[inside].copy(),
                   mould.phase[inside].copy()).sorted_spatially()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--material", default=str(ROOT / "configs" / "concrete.yaml"))
    p.add_argument("--diameter-mm", type=float, default=50.0)
    p.add_argument("--aspect-ratio", type=float, default=2.0)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--end-friction", nargs="+", default=["0.02", "0.2"],
                   help="end frictions (numbers, or 'fixed')")
    p.add_argument("--preparation", nargs="+", choices=("cast", "drilled"),
                   default=["cast", "drilled"])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--cache-dir", help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache)")
    a = p.parse_args()
    material = load_material(a.material)
    prm = material.model_parameters()
    d = a.diameter_mm * 1e-3
    h = a.aspect_ratio * d
    for seed in a.seeds:
        for prep in a.preparation:
            if prep == "cast":
                packing, _ = cached_packing(d, h, material.grading(), seed, a.cache_dir,
                                            threads=a.threads)
            else:
                packing = drilled(d, h, material, seed, a.cache_dir, a.threads)
            layer = wall_layer_of(packing, d, material, (0.0, h))
            for mu in a.end_friction:
                t0 = time.perf_counter()
                r = run_compression(packing, prm, Loading(end_friction=parse_end_friction(mu)),
                                    threads=a.threads, diameter=d, seed=seed).attrs
                print(json.dumps({
                    "diameter_mm": a.diameter_mm, "aspect_ratio": a.aspect_ratio, "seed": seed,
                    "preparation": prep, "end_friction": mu, "n_particles": len(packing),
                    "peak_stress_mpa": round(r["peak_stress_mpa"], 4),
                    "peak_strain": round(r["peak_strain"], 6),
                    "modulus_gpa": round(r["modulus_gpa"], 3),
                    "post_peak_slope_gpa": round(r["post_peak_slope_gpa"], 2),
                    **{k: (None if math.isnan(v) else round(v, 4)) for k, v in layer.items()},
                    "wall_s": round(time.perf_counter() - t0, 1)}), flush=True)


if __name__ == "__main__":
    main()
