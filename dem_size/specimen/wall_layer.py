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

`depth_profile` gives the solid fraction and the aggregate share against the
depth below the mantle and the end planes, bin by bin, from the spheres'
volumes in each bin: how deep a mould's wall effect reaches, and so how wide a
cored specimen's mould must be (`scripts/mould_profile.py`).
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



# `depth_profile` integrates each sphere's cross sections over its height with
# this many Gauss-Legendre nodes: the volume of a sphere within a circle about
# the axis to within 1e-3 of the sphere's volume where the circle passes near
# its centre on the axis (it cuts the sections with a kink: 8.8e-4 at worst),
# and to about 6e-5 off the axis, as at a mould's wall (tests/test_cored.py
# checks both against an independent integral)
PROFILE_NODES = 32


def _lens_area(a: np.ndarray, d: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """The area of a disk of radius ``a`` whose centre lies ``d`` from the
    axis that falls within the circle of radius ``rho`` about it (the
    intersection of two circles; broadcast)."""
    a, d, rho = np.broadcast_arrays(a, d, np.maximum(rho, 0.0))  # no circle below radius 0
    out = np.zeros(a.shape)
    inside = d + a <= rho  # the disk wholly inside the circle
    out[inside] = math.pi * a[inside] ** 2
    around = (d + rho <= a) & ~inside  # the circle wholly inside the disk
    out[around] = math.pi * rho[around] ** 2
    cut = ~inside & ~around & (d < a + rho) & (a > 0)
    a, d, rho = a[cut], d[cut], rho[cut]
    c1 = np.clip((d * d + a * a - rho * rho) / (2.0 * d * a), -1.0, 1.0)
    c2 = np.clip((d * d + rho * rho - a * a) / (2.0 * d * rho), -1.0, 1.0)
    k = (-d + a + rho) * (d + a - rho) * (d - a + rho) * (d + a + rho)
    out[cut] = a * a * np.arccos(c1) + rho * rho * np.arccos(c2) - 0.5 * np.sqrt(np.maximum(k, 0.0))
    return out


def volume_within_circles(d: np.ndarray, r: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """The volume of each sphere (radius r, centre d from the axis) that lies
    within each cylinder of radius rho about the axis: (spheres, radii), its
    cross sections' areas (`_lens_area`) integrated over its height with
    `PROFILE_NODES` Gauss-Legendre nodes."""
    nodes, weights = np.polynomial.legendre.leggauss(PROFILE_NODES)
    # the cross section at height r xi is a disk of radius r sqrt(1 - xi^2); dz = r dxi
    a = r[:, None] * np.sqrt(1.0 - nodes[None, :] ** 2)
    areas = _lens_area(a[:, :, None], d[:, None, None], np.atleast_1d(rho)[None, None, :])
    return np.einsum("snj,n->sj", areas, weights) * r[:, None]


def _slab_volumes(c: np.ndarray, r: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The volume of each sphere (centre height c, radius r) below each plane z:
    (spheres, planes), in closed form."""
    u = np.clip(z[None, :] - c[:, None], -r[:, None], r[:, None])
    rr = r[:, None]
    return math.pi * (rr * rr * (u + rr) - (u ** 3 + rr ** 3) / 3.0)


def depth_profile(packing: Packing, diameter: float, height: float, edges: np.ndarray,
                  chunk: int = 2048) -> dict[str, np.ndarray | float]:
    """Solid fraction and aggregate share of the solid against the depth below
    the mantle and below the nearer end plane of a cylinder of ``diameter``
    and ``height`` [m] (axis z, ends at z = 0 and z = H), in the depth bins
    ``edges`` [m] (increasing, from 0): how deep the wall effect of a mould
    reaches (`scripts/mould_profile.py`).

    The volume of each sphere in a bin is exact below the end planes (slabs)
    and integrated over its height below the mantle (the cross sections'
    areas within each circle about the axis, `PROFILE_NODES` nodes). Let
    ``deep`` be edges[-1]: the radial profile counts the spheres whose
    centres lie more than ``deep`` from both ends, over the annuli of that
    height; the end profile (both ends together) the spheres whose centres lie
    more than ``deep`` below the mantle, over the discs of that radius; the
    bulk the spheres whose centres lie more than ``deep`` from all three, over
    its cylinder. Returns ``radial_solid``, ``radial_aggregate``,
    ``end_solid``, ``end_aggregate`` (one per bin; the share NaN where a bin
    holds no solid), ``bulk_solid`` and ``bulk_aggregate``."""
    edges = np.asarray(edges, dtype=float)
    if edges.ndim != 1 or edges.shape[0] < 2 or edges[0] != 0.0 or np.any(np.diff(edges) <= 0):
        raise ValueError("edges must increase from 0")
    deep = float(edges[-1])
    radius = 0.5 * diameter
    if not (radius > deep and height > 2.0 * deep):
        raise ValueError(f"the profile's depth {deep * 1e3:g} mm leaves no bulk in a "
                         f"D {diameter * 1e3:g} x H {height * 1e3:g} mm cylinder")
    x, r = packing.x, packing.radius
    is_agg = packing.phase == AGGREGATE
    volume = 4.0 / 3.0 * math.pi * power(r, 3.0)
    d = np.hypot(x[:, 0], x[:, 1])
    s = radius - d  # the centre's depth below the mantle
    t = np.minimum(x[:, 2], height - x[:, 2])  # and below the nearer end
    nb = edges.shape[0] - 1
    # the radial bins: the volume within each circle radius - edge, differenced
    rho = radius - edges
    mid = np.flatnonzero(t > deep)
    radial = np.zeros((2, nb))
    for lo in range(0, mid.shape[0], chunk):
        k = mid[lo:lo + chunk]
        within = volume_within_circles(d[k], r[k], rho)
        in_bin = within[:, :-1] - within[:, 1:]  # circle at edge i less the one at edge i + 1
        radial[0] += in_bin.sum(axis=0)
        radial[1] += in_bin[is_agg[k]].sum(axis=0)
    # the end bins: slabs from the nearer end, each sphere seen from its nearer end
    far = np.flatnonzero(s > deep)
    c = np.where(x[far, 2] <= 0.5 * height, x[far, 2], height - x[far, 2])
    below = _slab_volumes(c, r[far], edges)
    in_bin = below[:, 1:] - below[:, :-1]
    end = np.array([in_bin.sum(axis=0), in_bin[is_agg[far]].sum(axis=0)])
    bulk = (s > deep) & (t > deep)
    a_, b_ = edges[:-1], edges[1:]
    core_h, core_r = height - 2.0 * deep, radius - deep
    radial_v = math.pi * ((radius - a_) ** 2 - (radius - b_) ** 2) * core_h
    end_v = 2.0 * math.pi * core_r ** 2 * (b_ - a_)
    with np.errstate(invalid="ignore", divide="ignore"):
        radial_share = np.where(radial[0] > 0, radial[1] / radial[0], np.nan)
        end_share = np.where(end[0] > 0, end[1] / end[0], np.nan)
    bulk_solid = float(volume[bulk].sum())
    return {"radial_solid": radial[0] / radial_v, "radial_aggregate": radial_share,
            "end_solid": end[0] / end_v, "end_aggregate": end_share,
            "bulk_solid": bulk_solid / (math.pi * core_r ** 2 * core_h),
            "bulk_aggregate": (float(volume[bulk & is_agg].sum()) / bulk_solid
                               if bulk_solid > 0 else math.nan)}
