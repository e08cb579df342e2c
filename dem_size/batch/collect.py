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

from ..experiment.compression import post_peak_slope
from ..store.runfile import read_attrs, read_curve, run_file_problem

COLUMNS = ("run_id", "diameter_mm", "aspect_ratio", "height_mm", "end_friction",
           "end_friction_value", "seed",
           "status", "peak_stress_mpa", "peak_strain", "modulus_gpa", "post_peak_slope_gpa",
           "n_particles", "n_bonds", "steps", "wall_s", "error", "file")
SPEC_COLUMNS = ("diameter_mm", "aspect_ratio", "height_mm", "end_friction", "seed",
                "transits_to_peak")
RESULT_COLUMNS = ("peak_stress_mpa", "peak_strain", "modulus_gpa", "post_peak_slope_gpa",
                  "n_particles", "n_bonds", "steps", "wall_s")


class ResultsError(RuntimeError):
    """A results folder that cannot be read (no runs, a broken plan)."""


def runs_dir(results: Path) -> Path:
    return Path(results) / "runs"


def run_path(results: Path, run_id: str) -> Path:
    return runs_dir(results) / f"{run_id}.h5"


def failed_path(results: Path, run_id: str) -> Path:
    return runs_dir(results) / f"{run_id}.failed.json"


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write a file under a temporary name, flush it to the disk and rename it
    into place: a reader, a crash or a power cut never sees half a file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    data = text if isinstance(text, bytes) else text.encode()
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        sync_folder(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def sync_folder(folder: Path) -> None:
    """Flush a folder's entries (a rename) to the disk."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def stale_temporaries(folder: Path) -> list[Path]:
    """Temporary files (`.NAME.tmp-PID`) in a folder whose writer is dead."""
    out = []
    for p in Path(folder).glob(".*.tmp-*"):
        pid = p.name.rsplit(".tmp-", 1)[-1]
        if not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            out.append(p)
        except PermissionError:
            pass  # alive, someone else's
    return out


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


def friction_label(value) -> str:
    """An end friction as every table shows it: '0', '0.2', ..., or 'fixed'."""
    if value is None:
        return ""
    text = str(value).strip().lower()
    if text in ("fixed", "inf"):
        return "fixed"
    try:
        number = float(text)
    except ValueError:
        return text
    return "fixed" if math.isinf(number) else f"{number:g}"


def friction_number(label: str) -> float:
    """The coefficient of a friction label: inf for 'fixed', NaN if unknown."""
    if label == "fixed":
        return math.inf
    try:
        return float(label)
    except ValueError:
        return math.nan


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
           "end_friction": attrs.get("end_friction"),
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
        row["end_friction"] = friction_label(row["end_friction"])
        rows.append(row)
    table = pd.DataFrame(rows, columns=[c for c in COLUMNS if c != "end_friction_value"]
                         + ["transits_to_peak"])
    for k in ("diameter_mm", "aspect_ratio", "height_mm", "peak_stress_mpa", "peak_strain",
              "modulus_gpa", "post_peak_slope_gpa", "wall_s", "transits_to_peak"):
        table[k] = pd.to_numeric(table[k], errors="coerce")
    for k in ("seed", "n_particles", "n_bonds", "steps"):
        table[k] = pd.to_numeric(table[k], errors="coerce").astype("Int64")
    table["end_friction"] = table["end_friction"].astype(str)
    # the coefficient as a number (inf for 'fixed'), for sorting and plotting
    table.insert(table.columns.get_loc("end_friction") + 1, "end_friction_value",
                 table["end_friction"].map(friction_number).astype(float))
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
