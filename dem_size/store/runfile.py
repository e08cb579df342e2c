"""One run's HDF5 file: the curve, the break records and the summary attributes.

Written to a temporary name in the same folder and renamed into place
(`store.folder.atomic_path`), so a run killed while writing leaves no
half-written result under the final name.
"""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np

from .. import MODEL_VERSION, __version__
from ..experiment.observers import BROKEN_COLUMNS
from ..experiment.protocol import TestResult
from .folder import atomic_path


class ResultError(RuntimeError):
    """A result that must not be written (non-finite numbers)."""


def write_run(path: str | Path, result: TestResult, config_yaml: str, seed: int) -> Path:
    path = Path(path)
    for name, arr in result.curve.items():
        if not np.all(np.isfinite(arr)):
            raise ResultError(f"{path}: dataset '{name}' has non-finite values; nothing written")
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for name, arr in result.curve.items():
            f.create_dataset(name, data=arr)
        f["broken_bonds"].attrs["columns"] = ",".join(BROKEN_COLUMNS)
        g = f.create_group("breaks")
        for name, arr in result.breaks.items():
            g.create_dataset(name, data=arr)
        g.attrs["mode_codes"] = "1 = tension, 2 = shear"
        g.attrs["family_codes"] = "0 = mm, 1 = itz"
        if result.particles:
            g = f.create_group("particles")
            for name, arr in result.particles.items():
                g.create_dataset(name, data=arr)
        unmeasured = []
        for k, v in result.attrs.items():
            if isinstance(v, (float, np.floating)) and not math.isfinite(v):
                unmeasured.append(k)  # e.g. no modulus: left out, never NaN or inf
                continue
            f.attrs[k] = v
        f.attrs["unmeasured"] = ",".join(unmeasured)
        f.attrs["config"] = config_yaml
        f.attrs["seed"] = int(seed)
        f.attrs["version"] = __version__
        f.attrs["model_version"] = MODEL_VERSION
    return path


def read_run(path: str | Path) -> dict:
    """The datasets and attributes of a run file, as plain numpy arrays and values;
    ``particles`` is empty for a file written before the particles were recorded."""
    with h5py.File(path, "r") as f:
        out = _curve(f)
        out["breaks"] = {k: f["breaks"][k][()] for k in f["breaks"]}
        out["particles"] = {k: f["particles"][k][()] for k in f.get("particles", {})}
        out["attrs"] = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
    return out


def read_curve(path: str | Path) -> dict[str, np.ndarray]:
    """The curve datasets of a run file alone (strain, stress_mpa, ...)."""
    with h5py.File(path, "r") as f:
        return _curve(f)


def _curve(f: h5py.File) -> dict[str, np.ndarray]:
    return {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}


def read_attrs(path: str | Path) -> dict:
    """The summary attributes of a run file alone (no datasets read)."""
    with h5py.File(path, "r") as f:
        return {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}


def summary_line(attrs: dict) -> str:
    mod = attrs.get("modulus_gpa", math.nan)
    mod_s = f"{mod:.1f} GPa" if math.isfinite(mod) else "n/a"
    test = "tension, " if attrs.get("test") == "tension" else ""
    return (f"D {attrs['diameter_mm']:.1f} mm x H {attrs['height_mm']:.1f} mm: {test}peak "
            f"{attrs['peak_stress_mpa']:.2f} MPa at strain {attrs['peak_strain']:.5f}, "
            f"modulus {mod_s}, {attrs['n_particles']} particles, {attrs['n_bonds']} bonds, "
            f"{attrs['steps']} steps in {attrs['wall_s']:.1f} s (top/bottom mismatch "
            f"{100 * attrs.get('reaction_mismatch_before_peak', math.nan):.1f} %)")
