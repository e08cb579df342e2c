"""Strain gauges on the specimen, as a laboratory fixes them (ASTM C469: a
compressometer over the middle of the height, a lateral gauge at mid-height).

The gauge points are particles, chosen once at the start of loading from their
positions then (the reference):

- **axial gauge**: two thin slices across the specimen at the gauge ends,
  z_mid -/+ L / 2 with L = ``gauge_length_ratio`` H: the particles whose centres
  lie within t / 2 of the plane, t = ``slice_thickness`` (default the largest
  particle radius, r_max), the slice moved inwards where it would reach past an
  end face. A plane that no centre is that near (a regular lattice whose layers
  are further apart than t) takes the layer nearest to it. The axial extension
  is the change of the distance of the two slices' mean heights over their
  reference distance (the gauge length as the slices set it, within a fraction
  of t of L): exact for any homogeneous strain.
- **lateral gauge**: the outer particles of the mid-height slice (thickness t
  again): those whose centres lie within r_max of the outermost centre there
  (a surface layer one largest radius deep), rho the distance of a centre from
  the axis. The lateral
  extension is the mean radial displacement of these particles over their mean
  reference rho (again exact for a homogeneous strain).

Both readings are extensions (lengthening positive); the test turns them into
its own sense (`LoadingTest.strain_sign`: compression positive in compression).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the default gauge length over the height: the middle half
GAUGE_LENGTH_RATIO = 0.5


def slice_of(z: np.ndarray, plane: float, half: float) -> np.ndarray:
    """Indices of the centres within ``half`` of the height ``plane``; the
    nearest centres (a layer, within a relative 1e-9) where none is that near."""
    dz = np.abs(z - plane)
    near = max(half, float(dz.min()) * (1.0 + 1e-9))
    return np.flatnonzero(dz <= near)


@dataclass(frozen=True)
class Gauges:
    """The gauge points of a specimen and their reference positions.

    bottom, top: (Kb,), (Kt,) int64 indices of the particles of the two axial
        gauge slices; z_bottom0, z_top0 their mean reference heights [m].
    lateral: (Kl,) int64 indices of the outer particles of the mid-height slice;
        xy0 (Kl, 2) their reference positions across the axis [m], unit (Kl, 2)
        their reference radial directions, radius0 their mean reference distance
        from the axis [m].
    """

    bottom: np.ndarray
    top: np.ndarray
    z_bottom0: float
    z_top0: float
    lateral: np.ndarray
    xy0: np.ndarray
    unit: np.ndarray
    radius0: float

    @property
    def length(self) -> float:
        """The gauge length [m]: the reference distance of the two slices."""
        return self.z_top0 - self.z_bottom0

    @classmethod
    def place(cls, x: np.ndarray, radius: np.ndarray, z_bottom: float, z_top: float,
              gauge_length_ratio: float = GAUGE_LENGTH_RATIO,
              slice_thickness: float | None = None) -> Gauges:
        """The gauges of the specimen between the end planes z_bottom and z_top
        [m] whose particles are at ``x`` (N, 3) with radii ``radius`` (N,) now
        (the reference); the axis is the z axis (x = y = 0)."""
        if not 0 < gauge_length_ratio <= 1:
            raise ValueError(f"gauge_length_ratio must be in (0, 1], got {gauge_length_ratio!r}")
        x = np.asarray(x, float)
        r_max = float(np.max(radius))
        t = r_max if slice_thickness is None else float(slice_thickness)
        z = x[:, 2]
        mid, half_gauge = 0.5 * (z_bottom + z_top), 0.5 * gauge_length_ratio * (z_top - z_bottom)
        # a slice reaching past an end face is moved inwards to lie inside it
        lo = min(max(mid - half_gauge, z_bottom + 0.5 * t), mid)
        hi = max(min(mid + half_gauge, z_top - 0.5 * t), mid)
        bottom, top = slice_of(z, lo, 0.5 * t), slice_of(z, hi, 0.5 * t)
        if np.array_equal(bottom, top):
            raise ValueError("the two axial gauge slices hold the same particles: the gauge "
                             "length is shorter than the particles (raise gauge_length_ratio)")
        middle = slice_of(z, mid, 0.5 * t)
        rho = np.hypot(x[middle, 0], x[middle, 1])
        # (none where the slice is one particle on the axis: a chain, no specimen)
        outer = (rho >= float(rho.max()) - r_max) & (rho > 0)
        lateral = middle[outer]
        xy0 = x[lateral, :2].copy()
        unit = xy0 / rho[outer, None]
        radius0 = float(rho[outer].mean()) if outer.any() else math.nan
        return cls(bottom.astype(np.int64), top.astype(np.int64), float(z[bottom].mean()),
                   float(z[top].mean()), lateral.astype(np.int64), xy0, unit, radius0)

    def axial_extension(self, x: np.ndarray) -> float:
        """The axial strain on the gauge length, lengthening positive [-]."""
        now = float(x[self.top, 2].mean()) - float(x[self.bottom, 2].mean())
        return (now - self.length) / self.length

    def lateral_extension(self, x: np.ndarray) -> float:
        """The radial strain at mid-height, expansion positive [-]: the mean
        radial displacement of the lateral gauge particles over radius0."""
        if not len(self.lateral):
            return math.nan
        u = x[self.lateral, :2] - self.xy0
        return float(np.mean(np.sum(u * self.unit, axis=1))) / self.radius0
