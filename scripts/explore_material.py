"""Material variants on one specimen: peak, modulus, ductility, softening and
tension ratio of each (issue 7, docs/calibration.md).

Each variant is a set of material overrides (dotted keys, as `--set` takes them)
applied to the default concrete or to ``--material``. For each the script runs
the compression test (steel platens, end friction 0.2, the default loading) and,
with ``--tension``, the direct tension test of the same packing, and prints one
JSON line:

  f, E, eps     peak stress [MPa], chord modulus [GPa], strain at the peak
  r             the dimensionless peak strain eps E / f (1: linear up to the peak)
  eps_gauge, nu the gauge strain at the peak, and the ASTM C469 Poisson's ratio
  de80          strain beyond the peak at which the stress has fallen to 80 %
                of the peak (the softening branch's steepness)
  ft, ratio     tensile strength [MPa] and f / ft (with --tension)
  f_cc, k       peak axial stress of the triaxial test at --confinement-mpa P
                [MPa] and k = (f_cc - f) / P, Richart's slope from two points
  steps, wall_s the compression run's steps and wall time

Example (one variant per key; about 5 minutes a variant at D = 50 mm, 1 thread):

    python scripts/explore_material.py --diameter-mm 50 --tension \\
        '{"beta0": {"bonds.mm.moment_factor": 0, "bonds.itz.moment_factor": 0}}'
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from dem_size.config import load_material
from dem_size.experiment.compression import Loading, run_compression
from dem_size.experiment.tension import run_tension
from dem_size.experiment.triaxial import triaxial_loading
from dem_size.specimen.cache import cached_packing


def measure(packing, material, diameter: float, threads: int, tension: bool,
            confinement_mpa: float = 0.0, end_friction: float = 0.2) -> dict:
    prm = material.model_parameters()
    t0 = time.perf_counter()
    res = run_compression(packing, prm, Loading(end_friction=end_friction), threads=threads,
                          diameter=diameter)
    wall = time.perf_counter() - t0
    a = res.attrs
    s, e = res.curve["stress_mpa"], res.curve["strain"]
    f, eps, modulus = a["peak_stress_mpa"], a["peak_strain"], a["modulus_gpa"]
    k = int(np.argmax(s))
    below = np.flatnonzero(s[k:] < 0.8 * f)
    out = {"f": round(f, 2), "E": round(modulus, 2), "eps": round(eps, 6),
           "r": round(eps * modulus * 1e3 / f, 3),
           "eps_gauge": round(float(res.curve["gauge_strain"][k]), 6),
           "nu": round(float(a["poisson_ratio"]), 3),
           "de80": round(float(e[k + below[0]] - eps), 6) if below.shape[0] else None,
           "stop": a["stop_reason"], "steps": a["steps"], "wall_s": round(wall, 1)}
    if tension:
        ft = run_tension(packing, prm, threads=threads, diameter=diameter).attrs[
            "peak_stress_mpa"]
        out.update(ft=round(ft, 3), ratio=round(f / ft, 2))
    if confinement_mpa > 0:
        f_cc = run_compression(packing, prm, triaxial_loading(confinement_mpa, end_friction=end_friction),
                               threads=threads, diameter=diameter).attrs["peak_stress_mpa"]
        out.update(f_cc=round(f_cc, 2), k=round((f_cc - f) / confinement_mpa, 2))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("variants", help="JSON object: name -> {dotted key: value}, or @FILE")
    ap.add_argument("--diameter-mm", type=float, default=30.0)
    ap.add_argument("--aspect-ratio", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--material", default=None, help="material YAML (default: the default)")
    ap.add_argument("--end-friction", type=float, default=0.2,
                    help="particle-platen friction of every test (default 0.2, steel)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--tension", action="store_true", help="also the direct tension test")
    ap.add_argument("--confinement-mpa", type=float, default=0.0,
                    help="also the triaxial test at this lateral pressure (MPa)")
    args = ap.parse_args(argv)
    text = args.variants
    if text.startswith("@"):
        with open(text[1:]) as f:
            text = f.read()
    variants = json.loads(text)
    d = args.diameter_mm * 1e-3
    for name, overrides in variants.items():
        material = load_material(args.material, overrides)
        packing, _ = cached_packing(d, args.aspect_ratio * d, material.grading(), args.seed,
                                    threads=args.threads)
        row = {"name": name, "diameter_mm": args.diameter_mm,
               "aspect_ratio": args.aspect_ratio, "end_friction": args.end_friction,
               **overrides}
        row.update(measure(packing, material, d, args.threads, args.tension,
                           args.confinement_mpa, args.end_friction))
        print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
