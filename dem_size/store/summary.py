"""The summary table of a results folder: one row per planned run, from the
plan and the run files (`store.folder` for the layout).

The summary is derived data: `collect` rebuilds it from the run files at any
time, so a lost or stale summary costs nothing.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

from ..config.loading import end_friction_label, parse_end_friction
from ..experiment.measure import post_peak_slope
from .folder import ResultsError, atomic_path, read_plan, runs_dir, write_atomic
from .runfile import read_attrs, read_curve, run_file_problem

# the wall-layer figures of a run (`specimen.wall_layer`; empty for older files)
WALL_COLUMNS = ("wall_solid_fraction", "core_solid_fraction", "wall_bonds_per_particle",
                "core_bonds_per_particle", "wall_aggregate_fraction", "core_aggregate_fraction")
# where a run's time went (`experiment.protocol.PHASES`, the packing and the
# writing), its threads, and when it started and ended (seconds since the
# epoch); empty for older files
TIME_COLUMNS = ("time_packing_s", "time_bonding_s", "time_loading_s", "time_sampling_s",
                "time_writing_s", "threads", "time_start_unix_s", "time_end_unix_s")
COLUMNS = ("run_id", "diameter_mm", "aspect_ratio", "height_mm", "preparation", "generator",
           "end_friction",
           "end_friction_value", "confinement_mpa", "seed",
           "status", "peak_stress_mpa", "peak_strain", "peak_gauge_strain", "modulus_gpa",
           "platen_modulus_gpa",
           "poisson_ratio", "post_peak_slope_gpa", "n_particles", "n_bonds", "steps", "wall_s",
           *WALL_COLUMNS, *TIME_COLUMNS, "error", "file")
SPEC_COLUMNS = ("diameter_mm", "aspect_ratio", "height_mm", "preparation", "generator",
                "end_friction",
                "confinement_mpa", "seed", "transits_to_peak")
# peak_strain is the platens' strain (their approach over the height) at the peak,
# peak_gauge_strain the gauge's (the middle of the height, as a laboratory's
# extensometer reads it); modulus_gpa is the gauge strain's chord modulus from model
# version 4 on, the platen strain's before (whose files leave peak_gauge_strain,
# platen_modulus_gpa and poisson_ratio empty)
RESULT_COLUMNS = ("peak_stress_mpa", "peak_strain", "peak_gauge_strain", "modulus_gpa",
                  "platen_modulus_gpa",
                  "poisson_ratio", "post_peak_slope_gpa", "n_particles", "n_bonds", "steps",
                  "wall_s", *WALL_COLUMNS, *TIME_COLUMNS)
# the preparation of a run planned or made before there was a choice
OLD_PREPARATION = "cast"
# the packing generator of a run planned or made before there was a choice
OLD_GENERATOR = "1"


_ROWS: dict[tuple, dict] = {}  # run file (path, mtime, size) -> its row


def _cached_row(path: Path) -> dict:
    """A run file's row, read once per version of the file: a study rebuilds its
    summary after every run without reading every file again."""
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _ROWS:
        _ROWS[key] = _row_from_file(path)
    return dict(_ROWS[key])


def run_file_readable(path: Path) -> bool:
    """Whether a run file is complete (`store.runfile.run_file_problem`)."""
    try:
        return _cached_row(path)["_problem"] is None
    except OSError:
        return False


def _row_from_file(path: Path) -> dict:
    problem = run_file_problem(path)
    if problem:
        return {"_problem": problem, "_attrs": ()}
    attrs = read_attrs(path)
    row = {"run_id": attrs.get("run_id", path.stem),
           "diameter_mm": attrs.get("nominal_diameter_mm", attrs.get("diameter_mm")),
           "aspect_ratio": attrs.get("aspect_ratio"),
           "height_mm": attrs.get("nominal_height_mm", attrs.get("height_mm")),
           "preparation": attrs.get("preparation", OLD_PREPARATION),
           # (a file without it: the plan's, else OLD_GENERATOR, in `collect`)
           "generator": str(attrs["generator"]) if "generator" in attrs else None,
           "end_friction": attrs.get("end_friction"),
           "confinement_mpa": attrs.get("confinement_mpa", 0.0),
           "seed": attrs.get("seed"), "transits_to_peak": attrs.get("transits_to_peak")}
    row.update(result_values(path, attrs))
    row["_attrs"] = tuple(attrs)
    row["_problem"] = None
    return row


def result_values(path: Path, attrs: dict) -> dict:
    """The RESULT_COLUMNS of a run file (None where absent). A file written before
    runs recorded the post-peak slope gets it from its stored curve; one whose
    slope was unmeasured (listed in `unmeasured`) keeps None."""
    out = {k: attrs.get(k) for k in RESULT_COLUMNS}
    unmeasured = str(attrs.get("unmeasured", "")).split(",")
    if (out["post_peak_slope_gpa"] is None and "peak_stress_mpa" in attrs
            and "post_peak_slope_gpa" not in unmeasured):
        curve = read_curve(path)
        out["post_peak_slope_gpa"] = post_peak_slope(curve["strain"], curve["stress_mpa"]) / 1e3
    return out


def collect(results: str | Path) -> pd.DataFrame:
    """One row per planned run of the results folder, in the plan's order: status
    `done` with the run file's figures, `failed` with its error, or `missing`
    (not yet run). Run files the plan does not name (left by an earlier version
    of the study, e.g. before its material changed) are kept but not listed;
    `stray_runs` names them. Without a plan.json every run file is listed."""
    results = Path(results)
    if not results.is_dir():
        raise ResultsError(f"{results}: no such results folder")
    plan = read_plan(results)
    folder = runs_dir(results)
    done = {p.stem: p for p in folder.glob("*.h5")} if folder.is_dir() else {}
    failed = ({p.name[:-len(".failed.json")]: p for p in folder.glob("*.failed.json")}
              if folder.is_dir() else {})
    planned = [r["run_id"] for r in plan["runs"]] if plan else []
    specs = {r["run_id"]: r for r in plan["runs"]} if plan else {}
    ids = planned if plan else sorted(set(done) | set(failed))
    if not ids:
        raise ResultsError(f"{results}: no plan.json and no run files in {folder}")
    rows = []
    for run_id in ids:
        row = {k: None for k in COLUMNS}
        row.update({k: specs.get(run_id, {}).get(k) for k in SPEC_COLUMNS})
        row["run_id"] = run_id
        if run_id in done:
            try:
                found = _cached_row(done[run_id])
                found.pop("_attrs")
                problem = found.pop("_problem")
                if problem:  # not done: `run` moves it aside and runs it again
                    raise OSError(problem)
                row.update({k: v for k, v in found.items()
                            if v is not None or k not in SPEC_COLUMNS})
                row.update(status="done", error="", file=str(done[run_id].relative_to(results)))
            except OSError as exc:  # unreadable: report it, never crash the summary
                row.update(status="failed", error=f"unreadable run file: {exc}",
                           file=str(done[run_id].relative_to(results)))
        elif run_id in failed:
            try:
                record = json.loads(failed[run_id].read_text())
            except (OSError, ValueError):
                record = {"error": "unreadable failure record"}
            for k in SPEC_COLUMNS:
                if row.get(k) is None:
                    row[k] = record.get("spec", {}).get(k)
            row.update(status="failed", error=record.get("error", ""),
                       file=str(failed[run_id].relative_to(results)))
        else:
            row.update(status="missing", error="")
        row["end_friction"] = end_friction_label(row["end_friction"])
        row["preparation"] = row["preparation"] or OLD_PREPARATION
        row["generator"] = str(row["generator"] or OLD_GENERATOR)
        if row["confinement_mpa"] is None:  # planned before there was a triaxial test
            row["confinement_mpa"] = 0.0
        rows.append(row)
    table = pd.DataFrame(rows, columns=[c for c in COLUMNS if c != "end_friction_value"]
                         + ["transits_to_peak"])
    for k in ("diameter_mm", "aspect_ratio", "height_mm", "peak_stress_mpa", "peak_strain",
              "peak_gauge_strain", "modulus_gpa", "platen_modulus_gpa", "poisson_ratio",
              "post_peak_slope_gpa",
              "wall_s", "transits_to_peak", "confinement_mpa", *WALL_COLUMNS, *TIME_COLUMNS):
        table[k] = pd.to_numeric(table[k], errors="coerce")
    for k in ("seed", "n_particles", "n_bonds", "steps"):
        table[k] = pd.to_numeric(table[k], errors="coerce").astype("Int64")
    table["end_friction"] = table["end_friction"].astype(str)
    # the coefficient as a number (inf for 'fixed'), for sorting and plotting
    table.insert(table.columns.get_loc("end_friction") + 1, "end_friction_value",
                 table["end_friction"].map(
                     lambda label: parse_end_friction(label, math.nan)).astype(float))
    return table


def stray_runs(results: str | Path) -> list[str]:
    """Ids of the run files in the folder that its plan does not name."""
    plan = read_plan(Path(results))
    folder = runs_dir(Path(results))
    if plan is None or not folder.is_dir():
        return []
    planned = {r["run_id"] for r in plan["runs"]}
    return sorted(p.stem for p in folder.glob("*.h5") if p.stem not in planned)


def write_summary(results: str | Path) -> pd.DataFrame:
    """Rebuild summary.csv (and summary.parquet where pyarrow is installed) from
    the run files, atomically; returns the table."""
    results = Path(results)
    table = collect(results)
    write_atomic(results / "summary.csv", table.to_csv(index=False))
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        stale = results / "summary.parquet"
        if stale.exists():
            stale.unlink()  # never leave a parquet older than the csv
    else:
        with atomic_path(results / "summary.parquet") as tmp:
            table.to_parquet(tmp, index=False)
    return table


def counts(table: pd.DataFrame) -> dict[str, int]:
    return {s: int((table["status"] == s).sum()) for s in ("done", "failed", "missing")}
