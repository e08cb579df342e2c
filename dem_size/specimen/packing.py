"""Packings: CSV import/export (columns x,y,z,radius,phase in metres) and
spatial ordering."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..config.strict_yaml import quote
from ..core import kernels
from ..core.params import PHASE_NAMES

COLUMNS = ("x", "y", "z", "radius", "phase")


class PackingError(ValueError):
    """A packing file that cannot be used; the message names the file and the problem."""


@dataclass
class Packing:
    """Spheres of a specimen: x (N, 3) [m], radius (N,) [m], phase (N,) int8
    (core.params.MORTAR or AGGREGATE)."""

    x: np.ndarray
    radius: np.ndarray
    phase: np.ndarray

    def __len__(self) -> int:
        return int(self.radius.shape[0])

    def sorted_spatially(self) -> "Packing":
        """The same spheres ordered cell by cell (z, then y, then x), so that
        neighbours sit close in memory; the kernels run markedly faster on it."""
        cell = 2.0 * float(np.mean(self.radius))
        c = np.floor((self.x - self.x.min(axis=0)) / cell).astype(np.int64)
        order = np.lexsort((c[:, 0], c[:, 1], c[:, 2]))
        return Packing(np.ascontiguousarray(self.x[order]), self.radius[order].copy(),
                       self.phase[order].copy())

    def bounds_z(self) -> tuple[float, float]:
        return float(np.min(self.x[:, 2] - self.radius)), float(np.max(self.x[:, 2] + self.radius))


def read_packing_csv(path: str | Path) -> Packing:
    """Read a packing CSV; reject missing columns, non-numeric or non-finite
    values, non-positive radii and unknown phases with a message naming the file,
    the column and the first offending row."""
    path = Path(path)
    try:
        df = pd.read_csv(path, dtype={"phase": str})
    except FileNotFoundError:
        raise PackingError(f"{path}: no such packing file") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise PackingError(f"{path}: not a readable CSV packing ({exc})") from None
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise PackingError(f"{path}: missing column(s) {', '.join(missing)}; a packing needs "
                           f"the columns {','.join(COLUMNS)} (metres)")
    if len(df) == 0:
        raise PackingError(f"{path}: the packing has no particles")
    values = {}
    for col in COLUMNS[:4]:
        num = pd.to_numeric(df[col], errors="coerce").to_numpy(dtype=np.float64)
        bad = ~np.isfinite(num)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise PackingError(f"{path}: column '{col}' has a missing, non-numeric or "
                               f"non-finite value at data row {row + 1} "
                               f"({quote(df[col].iloc[row])})")
        values[col] = num
    radius = values["radius"]
    if (radius <= 0).any():
        row = int(np.flatnonzero(radius <= 0)[0])
        raise PackingError(f"{path}: column 'radius' must be > 0, got {radius[row]} at data "
                           f"row {row + 1}")
    names = df["phase"].astype(str).str.strip().str.lower()
    phase = np.full(len(df), -1, dtype=np.int8)
    for code, name in enumerate(PHASE_NAMES):
        phase[(names == name).to_numpy()] = code
    if (phase < 0).any():
        row = int(np.flatnonzero(phase < 0)[0])
        raise PackingError(f"{path}: column 'phase' has unknown phase "
                           f"{quote(df['phase'].iloc[row])} at data row {row + 1}; use one of "
                           f"{', '.join(PHASE_NAMES)}")
    x = np.ascontiguousarray(np.column_stack([values["x"], values["y"], values["z"]]))
    return Packing(x, radius, phase)


def write_packing_csv(packing: Packing, path: str | Path) -> None:
    """Write a packing CSV (x,y,z,radius,phase, metres), atomically."""
    path = Path(path)
    df = pd.DataFrame({"x": packing.x[:, 0], "y": packing.x[:, 1], "z": packing.x[:, 2],
                       "radius": packing.radius,
                       "phase": np.asarray(PHASE_NAMES)[packing.phase]})
    tmp = path.with_name(path.name + ".tmp")
    df.to_csv(tmp, index=False, float_format="%.9g")
    tmp.replace(path)


# What a packing must be to be a specimen (`check_specimen`): enough particles
# for a stress to mean something, sizes of concrete (in metres), and overlaps no
# deeper than a packing at rest has (the generator relaxes to 0.5 % of the
# smaller radius; 10 times that is refused).
MIN_PARTICLES = 50
RADIUS_BOUNDS_M = (1e-6, 0.1)
MAX_COORDINATE_M = 10.0
MAX_OVERLAP_RATIO = 0.05


def check_specimen(packing: Packing, source: str) -> None:
    """Refuse (PackingError, naming ``source``) a packing that cannot be a
    specimen: fewer than MIN_PARTICLES particles, a radius or coordinate outside
    plausible bounds (the usual cause: a file in millimetres), or two particles
    overlapping by more than MAX_OVERLAP_RATIO of the smaller radius (the same
    particle twice, for one)."""
    n = len(packing)
    if n < MIN_PARTICLES:
        raise PackingError(f"{source}: {n} particles cannot be a specimen; a packing needs "
                           f"at least {MIN_PARTICLES}")
    units = "; coordinates and radii are in metres (is the file in millimetres?)"
    lo, hi = RADIUS_BOUNDS_M
    r = packing.radius
    bad = np.flatnonzero((r < lo) | (r > hi))
    if bad.size:
        raise PackingError(f"{source}: radius {r[bad[0]]:g} m at data row {bad[0] + 1} is "
                           f"outside [{lo:g}, {hi:g}] m{units}")
    far = np.flatnonzero(np.abs(packing.x).max(axis=1) > MAX_COORDINATE_M)
    if far.size:
        raise PackingError(f"{source}: particle at data row {far[0] + 1} lies "
                           f"{np.abs(packing.x[far[0]]).max():g} m from the origin, more "
                           f"than {MAX_COORDINATE_M:g} m{units}")
    i, j, ratio = overlaps(packing)
    if ratio.size and ratio.max() > MAX_OVERLAP_RATIO:
        k = int(np.argmax(ratio))
        raise PackingError(
            f"{source}: particles at data rows {i[k] + 1} and {j[k] + 1} overlap by "
            f"{100 * ratio[k]:.3g} % of the smaller radius, more than the "
            f"{100 * MAX_OVERLAP_RATIO:g} % a packing at rest can have (a particle listed "
            "twice?)")


def overlaps(packing: Packing) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The touching pairs (i, j) of a packing and their overlap / smaller radius."""
    x = np.ascontiguousarray(packing.x, dtype=np.float64)
    r = np.ascontiguousarray(packing.radius, dtype=np.float64)
    start, j = kernels.neighbour_pairs(x, r, 1.0, 0.0, np.zeros(len(r) + 1, dtype=np.int64),
                                       np.zeros(0, dtype=np.int64))
    i = np.repeat(np.arange(len(r), dtype=np.int64), np.diff(start))
    delta = r[i] + r[j] - np.linalg.norm(x[j] - x[i], axis=1)
    return i, j, np.maximum(delta, 0.0) / np.minimum(r[i], r[j])
