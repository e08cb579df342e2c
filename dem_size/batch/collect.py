"""The results folder of a study and its summary table.

A results folder holds::

    plan.json                 the study's runs, in study order (written by `run`)
    runs/<run_id>.h5          one file per completed run (`store.runfile`)
    runs/<run_id>.failed.json one file per failed run: its spec, error, traceback
    summary.csv               one row per planned run, rebuilt from the files above
    summary.parquet           the same, where pyarrow is installed
    run.log                   the log of every `dem-size run` on this folder
    .lock                     held by the `dem-size run` writing the folder

The summary is derived data: `collect` rebuilds it from the run files at any
time, so a lost or stale summary costs nothing.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pandas as pd

from ..store.runfile import read_attrs

COLUMNS = ("run_id", "diameter_mm", "aspect_ratio", "height_mm", "end_friction", "seed",
           "status", "peak_stress_mpa", "peak_strain", "modulus_gpa", "n_particles",
           "n_bonds", "steps", "wall_s", "error", "file")
SPEC_COLUMNS = ("diameter_mm", "aspect_ratio", "height_mm", "end_friction", "seed",
                "transits_to_peak")
RESULT_COLUMNS = ("peak_stress_mpa", "peak_strain", "modulus_gpa", "n_particles", "n_bonds",
                  "steps", "wall_s")


class ResultsError(RuntimeError):
    """A results folder that cannot be read (no runs, a broken plan)."""


def runs_dir(results: Path) -> Path:
    return Path(results) / "runs"


def run_path(results: Path, run_id: str) -> Path:
    return runs_dir(results) / f"{run_id}.h5"


def failed_path(results: Path, run_id: str) -> Path:
    return runs_dir(results) / f"{run_id}.failed.json"


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write a file under a temporary name and rename it into place: a reader
    (or a crash) never sees half a file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        if isinstance(text, bytes):
            tmp.write_bytes(text)
        else:
            tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_plan(results: Path, plan: dict) -> None:
    write_atomic(Path(results) / "plan.json", json.dumps(plan, indent=1) + "\n")


def read_plan(results: Path) -> dict | None:
    path = Path(results) / "plan.json"
    if not path.exists():
        return None
    try:
        plan = json.loads(path.read_text())
        plan["runs"] = [dict(r) for r in plan["runs"]]
    except (ValueError, KeyError, TypeError) as exc:
        raise ResultsError(f"{path}: not a study plan ({exc}); delete it and run the study "
                           "again to rebuild it") from None
    return plan


def _label(value) -> object:
    """An end friction as the table shows it: a number, or 'fixed'."""
    if isinstance(value, str):
        return value
    return "fixed" if value is not None and math.isinf(value) else value


def _row_from_file(path: Path) -> dict:
    attrs = read_attrs(path)
    row = {"run_id": attrs.get("run_id", path.stem),
           "diameter_mm": attrs.get("nominal_diameter_mm", attrs.get("diameter_mm")),
           "aspect_ratio": attrs.get("aspect_ratio"),
           "height_mm": attrs.get("nominal_height_mm", attrs.get("height_mm")),
           "end_friction": _label(attrs.get("end_friction")),
           "seed": attrs.get("seed"), "transits_to_peak": attrs.get("transits_to_peak")}
    row.update({k: attrs.get(k) for k in RESULT_COLUMNS})
    return row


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
                row.update({k: v for k, v in _row_from_file(done[run_id]).items()
                            if v is not None or k not in SPEC_COLUMNS})
                row.update(status="done", error="", file=str(done[run_id].relative_to(results)))
            except OSError as exc:  # unreadable: report it, never crash the summary
                row.update(status="failed", error=f"unreadable run file: {exc}",
                           file=str(done[run_id].relative_to(results)))
        elif run_id in failed:
            try:
                record = json.loads(failed[run_id].read_text())
            except ValueError:
                record = {"error": "unreadable failure record"}
            for k in SPEC_COLUMNS:
                if row.get(k) is None:
                    row[k] = record.get("spec", {}).get(k)
            row.update(status="failed", error=record.get("error", ""),
                       file=str(failed[run_id].relative_to(results)))
        else:
            row.update(status="missing", error="")
        row["end_friction"] = _label(row["end_friction"])
        rows.append(row)
    table = pd.DataFrame(rows, columns=list(COLUMNS) + ["transits_to_peak"])
    for k in ("diameter_mm", "aspect_ratio", "height_mm", "peak_stress_mpa", "peak_strain",
              "modulus_gpa", "wall_s", "transits_to_peak"):
        table[k] = pd.to_numeric(table[k], errors="coerce")
    for k in ("seed", "n_particles", "n_bonds", "steps"):
        table[k] = pd.to_numeric(table[k], errors="coerce").astype("Int64")
    table["end_friction"] = table["end_friction"].astype(str)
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
        tmp = results / f".summary.parquet.tmp-{os.getpid()}"
        try:
            table.to_parquet(tmp, index=False)
            os.replace(tmp, results / "summary.parquet")
        finally:
            if tmp.exists():
                tmp.unlink()
    return table


def counts(table: pd.DataFrame) -> dict[str, int]:
    return {s: int((table["status"] == s).sum()) for s in ("done", "failed", "missing")}
