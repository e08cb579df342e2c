"""Packings: CSV import/export (columns x,y,z,radius,phase in metres) and
spatial ordering."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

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
                               f"non-finite value at data row {row + 1} ({df[col].iloc[row]!r})")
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
        raise PackingError(f"{path}: column 'phase' has unknown phase {df['phase'].iloc[row]!r} "
                           f"at data row {row + 1}; use one of {', '.join(PHASE_NAMES)}")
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
