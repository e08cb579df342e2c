"""The wall layer of the packings: solid fraction, bonds per particle and
aggregate share in the outer layer of the specimen against its core, for cast
and cored specimens (the measurement is dem_size/specimen/wall_layer.py's,
which every run records in its run file).

    python scripts/wall_layer.py --diameter-mm 30 45 60 --aspect-ratio 2 --seeds 0 1 2 \
        --preparation cast cored

It uses the packing cache (the packings a study made), making any packing that
is missing. Each line is one packing; the last of a group its mean over the seeds,
with the outer layer's figures relative to the core's.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dem_size.config.material import load_material
from dem_size.specimen.cache import cached_packing
from dem_size.specimen.generate import PREPARATIONS
from dem_size.specimen.wall_layer import wall_layer_of

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ("solid_fraction", "bonds_per_particle", "aggregate_fraction")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--material", default=str(ROOT / "configs" / "concrete.yaml"))
    p.add_argument("--diameter-mm", type=float, nargs="+", default=[30.0, 45.0, 60.0])
    p.add_argument("--aspect-ratio", type=float, default=2.0)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--preparation", nargs="+", choices=PREPARATIONS, default=["cast"])
    p.add_argument("--cache-dir", help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache)")
    a = p.parse_args()
    material = load_material(a.material)
    print(f"{'D mm':>5} {'prep':>5} {'seed':>4} {'layer':>5} | {'solid':>13} | {'bonds':>11} | "
          f"{'aggregate':>11} | end solid")
    print(f"{'':>23} | {'wall   core':>13} | {'wall  core':>11} | {'wall  core':>11} |")
    for dmm in a.diameter_mm:
        diameter = dmm * 1e-3
        height = a.aspect_ratio * diameter
        for prep in a.preparation:
            rows = []
            for seed in a.seeds:
                packing, _ = cached_packing(diameter, height, material.grading(), seed,
                                            a.cache_dir, preparation=prep)
                rows.append(wall_layer_of(packing, diameter, material, (0.0, height)))
                print(line(dmm, prep, str(seed), rows[-1]))
            mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
            print(line(dmm, prep, "mean", mean) + "   wall / core: " + ", ".join(
                f"{k.split('_')[0]} {mean['wall_' + k] / mean['core_' + k]:.3f}"
                for k in FIGURES))


def line(dmm: float, prep: str, seed: str, f: dict) -> str:
    return (f"{dmm:5g} {prep:>5} {seed:>4} {f['wall_layer_mm']:5.2f} | "
            + " | ".join(f"{f['wall_' + k]:6.3f} {f['core_' + k]:6.3f}" for k in FIGURES)
            + f" | {f['end_solid_fraction']:.3f}")


if __name__ == "__main__":
    main()
