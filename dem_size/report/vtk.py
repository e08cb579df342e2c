"""A run's particles and broken bonds as VTK files for ParaView, through meshio.

``particles.vtu``: one vertex cell per particle at its position at the end of the
test [m], point data ``radius`` [m], ``phase`` (0 mortar, 1 aggregate),
``displacement`` (N, 3) [m] since bond creation and ``damage`` (mean damage of
its bonds, 0-1). In ParaView: Glyph filter, sphere, scale by ``radius`` (scale
factor 2, since the glyph's size is its diameter).

``broken_bonds.vtu``: one line cell per broken bond, between the current
positions of its two particles, cell data ``mode`` (1 tension, 2 shear),
``family`` (0 mm, 1 itz) and ``step`` (the step it broke).
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from ..store.runfile import read_run


class ExportError(RuntimeError):
    """A run file that holds nothing to export."""


def export_vtk(run_path: str | Path, out_dir: str | Path) -> list[Path]:
    """Write particles.vtu and broken_bonds.vtu of a run file into out_dir;
    returns their paths."""
    run_path, out_dir = Path(run_path), Path(out_dir)
    run = read_run(run_path)
    p = run["particles"]
    if not len(p.get("x_m", ())):
        raise ExportError(f"{run_path}: the run file holds no particle records (written "
                          "before they were recorded); run it again to export it")
    x = np.ascontiguousarray(p["x_m"], dtype=float)
    n = len(x)
    particles = meshio.Mesh(
        x, [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
        point_data={"radius": p["radius_m"].astype(float),
                    "phase": p["phase"].astype(np.int32),
                    "displacement": (x - p["x0_m"]).astype(float),
                    "damage": p["damage"].astype(float)})
    ends = np.asarray(p.get("broken_bond_ends", ()), dtype=np.int64).reshape(-1, 2)
    b = run["breaks"]
    if len(ends) != len(b["mode"]):
        raise ExportError(f"{run_path}: {len(ends)} broken bond ends for {len(b['mode'])} "
                          "break records; the file is inconsistent")
    # only the particles that end a broken bond are points of the second file
    used, local = np.unique(ends, return_inverse=True)
    bonds = meshio.Mesh(
        x[used].reshape(-1, 3), [("line", local.reshape(-1, 2).astype(np.int64))],
        cell_data={"mode": [b["mode"].astype(np.int32)],
                   "family": [b["family"].astype(np.int32)],
                   "step": [b["step"].astype(np.int64)]})
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "particles.vtu", out_dir / "broken_bonds.vtu"]
    meshio.write(paths[0], particles)
    meshio.write(paths[1], bonds)
    return paths
