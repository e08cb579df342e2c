"""The wall layer of the packings: how solid fraction, aggregate share and
bonds change with the distance from the cylinder's mantle.

The packings are grown inside a rigid cylindrical wall (docs/model.md), so the
spheres next to it are ordered and looser than the bulk, as aggregates are at a
mould's wall (the 'wall effect'). The thinner the specimen, the larger the
share of its cross section in that layer. This script prints, for each
diameter, the profile in shells of the distance s from the mantle, and the
share of the cross section within one largest aggregate diameter of it; and
the solid fraction next to the two end faces, where the platens bear.

    python scripts/wall_layer.py --diameter-mm 30 45 60 --aspect-ratio 2 --seeds 0 1 2

It uses the packing cache (the packings a study made), making any packing
that is missing. Figures per shell, all averaged over the seeds:
  solid   solid fraction (sphere volume with its centre in the shell / shell volume)
  agg     aggregate share of that sphere volume
  bonds   bond coordination: the bonds a particle in the shell has, on average
  k_zz    axial bond stiffness per volume, sum(A L0 n_z^2) / V, relative to the core
          (s > d_max / 2): what the shell adds to the axial modulus
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dem_size.config.material import load_material
from dem_size.core.bonds import create_bonds
from dem_size.core.params import AGGREGATE
from dem_size.specimen.cache import cached_packing

ROOT = Path(__file__).resolve().parents[1]


def profile(diameter: float, height: float, material, seed: int, edges: np.ndarray) -> dict:
    packing, _ = cached_packing(diameter, height, material.grading(), seed)
    x, r, ph = packing.x, packing.radius, packing.phase
    radius = diameter / 2.0
    s = radius - np.hypot(x[:, 0], x[:, 1])
    bonds = create_bonds(x, r, ph, material.model_parameters().gamma)
    d = x[bonds.j] - x[bonds.i]
    nz2 = (d[:, 2] / bonds.l0) ** 2
    mid = 0.5 * (x[bonds.i] + x[bonds.j])
    s_bond = radius - np.hypot(mid[:, 0], mid[:, 1])
    vol = 4.0 / 3.0 * np.pi * r ** 3
    aggregate = ph == AGGREGATE
    shell_volume = np.pi * ((radius - edges[:-1]) ** 2 - (radius - edges[1:]) ** 2) * height
    part = np.clip(np.digitize(s, edges) - 1, 0, len(edges) - 2)
    bond_bin = np.clip(np.digitize(s_bond, edges) - 1, 0, len(edges) - 2)
    count = np.bincount(part, minlength=len(edges) - 1)
    per_particle = (np.bincount(bonds.i, minlength=len(r))
                    + np.bincount(bonds.j, minlength=len(r))).astype(float)
    solid = np.bincount(part, weights=vol, minlength=len(edges) - 1)
    agg = np.bincount(part, weights=vol * aggregate, minlength=len(edges) - 1)
    kzz = np.bincount(bond_bin, weights=np.pi * bonds.rb ** 2 * bonds.l0 * nz2,
                      minlength=len(edges) - 1)
    # the same layer at the two end faces: solid fraction within one shell of
    # an end face, and beyond d_max of both
    zb, zt = packing.bounds_z()
    t = np.minimum(x[:, 2] - zb, zt - x[:, 2])
    shell, d_max = edges[1] - edges[0], 2.0 * float(np.max(r))
    area = np.pi * radius ** 2
    end = np.sum(vol[t < shell]) / (2.0 * shell * area)
    inner = np.sum(vol[t >= d_max]) / ((zt - zb - 2.0 * d_max) * area)
    return {"end": np.array([end, inner]), "solid": solid / shell_volume,
            "agg": agg / np.maximum(solid, 1e-30),
            "bonds": np.bincount(part, weights=per_particle, minlength=len(edges) - 1)
            / np.maximum(count, 1),
            "kzz": kzz / shell_volume}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--material", default=str(ROOT / "configs" / "concrete.yaml"))
    p.add_argument("--diameter-mm", type=float, nargs="+", default=[30.0, 45.0, 60.0])
    p.add_argument("--aspect-ratio", type=float, default=2.0)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--shell-mm", type=float, default=2.5, help="shell thickness")
    a = p.parse_args()
    material = load_material(a.material)
    d_max = material.grading().aggregate_diameters[1]
    for dmm in a.diameter_mm:
        diameter = dmm * 1e-3
        height = a.aspect_ratio * diameter
        edges = np.arange(0.0, diameter / 2.0 + 1e-12, a.shell_mm * 1e-3)
        if edges[-1] < diameter / 2.0 - 1e-9:
            edges = np.append(edges, diameter / 2.0)
        runs = [profile(diameter, height, material, seed, edges) for seed in a.seeds]
        mean = {k: np.mean([run[k] for run in runs], axis=0) for k in runs[0]}
        core = edges[:-1] >= 0.5 * d_max
        k_core = float(np.mean(mean["kzz"][core])) if np.any(core) else float("nan")
        layer = 1.0 - (1.0 - 2.0 * d_max / diameter) ** 2
        print(f"D = {dmm:g} mm, H/D = {a.aspect_ratio:g}, seeds {a.seeds}: "
              f"{100 * layer:.0f} % of the cross section lies within d_max = "
              f"{d_max * 1e3:g} mm of the mantle")
        print("   s [mm]   solid    agg  bonds  k_zz/core")
        for k in range(len(edges) - 1):
            print(f"  {edges[k] * 1e3:4.1f}-{edges[k + 1] * 1e3:4.1f}  {mean['solid'][k]:6.3f} "
                  f"{mean['agg'][k]:6.3f} {mean['bonds'][k]:6.2f}  {mean['kzz'][k] / k_core:8.3f}")
        area = np.pi * ((diameter / 2.0 - edges[:-1]) ** 2 - (diameter / 2.0 - edges[1:]) ** 2)
        print(f"  end faces: solid fraction {mean['end'][0]:.3f} within "
              f"{a.shell_mm:g} mm of an end, {mean['end'][1]:.3f} beyond d_max of both")
        print(f"  cross-section mean of k_zz / core: "
              f"{float(np.sum(mean['kzz'] * area) / np.sum(area)) / k_core:.3f}")


if __name__ == "__main__":
    main()
