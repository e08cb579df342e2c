"""The wall layer of a specimen: solid fraction, bonds per particle and
aggregate share next to its mantle, against its core.

A packing grown against a rigid mould is ordered and looser next to the wall
(the 'wall effect'); one cored from a larger packing is cut through the bulk.
`wall_layer` measures the difference, for every run (`WALL_ATTRS` in its run
file), over the specimen's height less one layer at each end:

  outer layer  the particles whose centres lie within ``layer`` of the mantle
               (default WALL_LAYER_PER_D_MAX largest aggregate diameters,
               2.5 mm for the default grading's 10 mm)
  core         the particles whose centres lie at least d_max / 2 from it

  solid fraction       sphere volume with its centre in the region / its volume
  bonds per particle   the bonds (Eq. 1, both ends counted) a particle there has
  aggregate fraction   aggregate share of that sphere volume

The end faces get the solid fraction of the layer next to them
(``end_solid_fraction``): the particles within ``layer`` of either end plane.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.bonds import bonds_per_particle, create_bonds
from ..core.libm import power
from ..core.params import AGGREGATE
from .packing import Packing

WALL_LAYER_PER_D_MAX = 0.25
#: the run-file attributes `wall_layer` gives (all optional in a run file)
WALL_ATTRS = ("wall_layer_mm", "wall_solid_fraction", "core_solid_fraction",
              "wall_bonds_per_particle", "core_bonds_per_particle",
              "wall_aggregate_fraction", "core_aggregate_fraction", "end_solid_fraction")


def wall_layer(packing: Packing, diameter: float, d_max: float, gamma: float,
               z_ends: tuple[float, float] | None = None, layer: float | None = None,
               bonds=None) -> dict[str, float]:
    """The wall-layer figures (`WALL_ATTRS`) of a packing, a cylinder of
    ``diameter`` [m] about the z axis with its end planes at ``z_ends`` (default
    the packing's own extent), bonded with distance factor ``gamma`` (or the
    given ``bonds``). NaN for a region that holds no particle."""
    layer = WALL_LAYER_PER_D_MAX * d_max if layer is None else layer
    x, r = packing.x, packing.radius
    zb, zt = packing.bounds_z() if z_ends is None else z_ends
    radius = 0.5 * diameter
    s = radius - np.hypot(x[:, 0], x[:, 1])  # depth below the mantle
    t = np.minimum(x[:, 2] - zb, zt - x[:, 2])  # depth below the nearer end face
    if bonds is None:
        bonds = create_bonds(x, r, packing.phase, gamma)
    per_particle = bonds_per_particle(len(r), bonds).astype(float)
    volume = 4.0 / 3.0 * math.pi * power(r, 3.0)
    aggregate = packing.phase == AGGREGATE
    h = (zt - zb) - 2.0 * layer  # the height both regions are taken over
    middle = t >= layer
    regions = {"wall": (middle & (s < layer), math.pi * (radius ** 2 - (radius - layer) ** 2) * h),
               "core": (middle & (s >= 0.5 * d_max), math.pi * (radius - 0.5 * d_max) ** 2 * h)}
    out = {"wall_layer_mm": layer * 1e3}
    for name, (inside, region_volume) in regions.items():
        solid = float(np.sum(volume[inside]))
        n = int(np.count_nonzero(inside))
        out[f"{name}_solid_fraction"] = solid / region_volume if region_volume > 0 else math.nan
        out[f"{name}_bonds_per_particle"] = float(np.mean(per_particle[inside])) if n else math.nan
        out[f"{name}_aggregate_fraction"] = (float(np.sum(volume[inside & aggregate])) / solid
                                             if solid > 0 else math.nan)
    ends = t < layer
    out["end_solid_fraction"] = float(np.sum(volume[ends])) / (2.0 * layer * math.pi
                                                               * radius ** 2)
    return out


def wall_layer_of(packing: Packing, diameter: float, material,
                  z_ends: tuple[float, float] | None = None) -> dict[str, float]:
    """`wall_layer` of a packing of a `Material` (its grading's d_max, its gamma)."""
    return wall_layer(packing, diameter, material.grading().aggregate_diameters[1],
                      material.model_parameters().gamma, z_ends)
