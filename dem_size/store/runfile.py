"""One run's HDF5 file: the curve, the break records and the summary attributes.

Written to a temporary name in the same folder and renamed into place
(`store.folder.atomic_path`), so a run killed while writing leaves no
half-written result under the final name.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from .. import MODEL_VERSION, __version__
from ..experiment.observers import BROKEN_COLUMNS, Curve
from ..experiment.protocol import TestResult
from .folder import atomic_path


class ResultError(RuntimeError):
    """A result that must not be written (non-finite numbers)."""


class RunFileError(ValueError):
    """A file that is not a complete run file (see `run_file_problem`)."""


# The format every run file has had (files from before the energy budget, the
# post-peak slope or the particles were recorded lack only those):
CURVE_DATASETS = ("step", "strain", "stress_mpa", "top_force_n", "bottom_force_n",
                  "broken_bonds", "kinetic_energy_j")
# the gauges' curves (issue 16): checked where present, a file from before
# them is complete without them
GAUGE_DATASETS = ("gauge_strain", "lateral_strain", "volumetric_strain")
# the triaxial test's curve (`experiment.triaxial`): checked where present
TRIAXIAL_DATASETS = ("lateral_stress_mpa",)
# the adaptive loading rate's record (`experiment.protocol.AdaptiveRate`): checked
# where present
ADAPTIVE_DATASETS = ("unbalanced_force_ratio", "rate_factor")
BREAK_DATASETS = ("step", "position_m", "family", "mode")
REQUIRED_ATTRS = ("peak_stress_mpa", "peak_strain", "n_particles", "n_bonds", "steps",
                  "wall_s", "diameter_mm", "height_mm", "config", "seed", "version",
                  "model_version")
# measured, or listed in the `unmeasured` attribute when the run could not measure it
MEASURED_ATTRS = ("modulus_gpa",)
assert set(CURVE_DATASETS + GAUGE_DATASETS) <= set(vars(Curve()))


def run_file_problem(path: str | Path) -> str | None:
    """What keeps ``path`` from being a complete run file -- not HDF5, a dataset
    or attribute of the format missing, a non-finite number, curves of unequal
    lengths -- or None for a complete one. The one test of "done" that `run`,
    `collect` and `report` all use."""
    try:
        with h5py.File(path, "r") as f:
            for name in CURVE_DATASETS:
                if not isinstance(f.get(name), h5py.Dataset):
                    return f"no dataset '{name}'"
            breaks = f.get("breaks")
            if not isinstance(breaks, h5py.Group):
                return "no group 'breaks'"
            for name in BREAK_DATASETS:
                if not isinstance(breaks.get(name), h5py.Dataset):
                    return f"no dataset 'breaks/{name}'"
            unmeasured = str(_value(f.attrs.get("unmeasured", ""))).split(",")
            for name in REQUIRED_ATTRS + MEASURED_ATTRS:
                if name not in f.attrs and not (name in MEASURED_ATTRS and name in unmeasured):
                    return f"no attribute '{name}'"
            for name, value in f.attrs.items():
                value = _value(value)
                if isinstance(value, (float, int, np.number)) and not math.isfinite(value):
                    return f"attribute '{name}' is {value}"
            curves = CURVE_DATASETS + tuple(
                n for n in GAUGE_DATASETS + TRIAXIAL_DATASETS + ADAPTIVE_DATASETS if n in f)
            for name in curves:
                if not isinstance(f[name], h5py.Dataset):
                    return f"'{name}' is not a dataset"
            rows = {f[name].shape[0] if f[name].shape else -1 for name in curves}
            if len(rows) != 1 or rows.pop() < 1:
                return "the curve datasets are empty or of unequal lengths"
            for name in curves:
                data = f[name][()]
                if not np.issubdtype(data.dtype, np.number) or not np.all(np.isfinite(data)):
                    return f"dataset '{name}' is not all finite numbers"
    except (OSError, ValueError, TypeError) as exc:
        return f"not a readable HDF5 file ({exc})"
    return None


def is_complete(path: str | Path) -> bool:
    """Whether ``path`` is a complete run file (`run_file_problem`)."""
    return run_file_problem(path) is None


def check_run_file(path: str | Path) -> None:
    """Raise RunFileError, naming the file and the problem, unless complete."""
    problem = run_file_problem(path)
    if problem:
        raise RunFileError(f"{path}: not a complete dem-size run file: {problem}")


def _value(v):
    return v.item() if hasattr(v, "item") and getattr(v, "size", 1) == 1 else v


def write_run(path: str | Path, result: TestResult, config_yaml: str, seed: int) -> Path:
    path = Path(path)
    for name, arr in result.curve.items():
        if not np.all(np.isfinite(arr)):
            raise ResultError(f"{path}: dataset '{name}' has non-finite values; nothing written")
    t0 = time.perf_counter()
    with atomic_path(path) as tmp:
        _write(tmp, result, config_yaml, seed)
        # the seconds the writing took, added once the file is whole
        with h5py.File(tmp, "r+") as f:
            f.attrs["time_writing_s"] = time.perf_counter() - t0
    return path


def _write(tmp: Path, result: TestResult, config_yaml: str, seed: int) -> None:
    with h5py.File(tmp, "w") as f:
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
    platen, nu = attrs.get("platen_modulus_gpa", math.nan), attrs.get("poisson_ratio", math.nan)
    if math.isfinite(platen):
        mod_s += f" (platens {platen:.1f} GPa)"
    if math.isfinite(nu):
        mod_s += f", Poisson's ratio {nu:.3f}"
    test = "tension, " if attrs.get("test") == "tension" else ""
    return (f"D {attrs['diameter_mm']:.1f} mm x H {attrs['height_mm']:.1f} mm: {test}peak "
            f"{attrs['peak_stress_mpa']:.2f} MPa at strain {attrs['peak_strain']:.5f}, "
            f"modulus {mod_s}, {attrs['n_particles']} particles, {attrs['n_bonds']} bonds, "
            f"{attrs['steps']} steps in {attrs['wall_s']:.1f} s (top/bottom mismatch "
            f"{100 * attrs.get('reaction_mismatch_before_peak', math.nan):.1f} %)")


def folder_problem(folder: str | Path) -> str | None:
    """Why no file can be written into ``folder`` (missing, not a folder, not
    writable -- tried with a real file, as permissions alone do not tell for
    root or a read-only mount), or None. Called before a run starts, so that its
    result is not lost at the end."""
    folder = Path(folder)
    if not folder.exists():
        return f"the folder {folder} does not exist (create it first)"
    if not folder.is_dir():
        return f"{folder} is not a folder"
    try:
        fd, probe = tempfile.mkstemp(prefix=".dem-size-probe-", dir=folder)
    except OSError as exc:
        return f"the folder {folder} is not writable ({exc.strerror})"
    os.close(fd)
    os.unlink(probe)
    return None
