"""The rows a report is made of, and the summary table per group.

A *group* is one (diameter, aspect ratio, preparation, end friction,
confinement) of a study; its runs are the replicates (packing seeds). The rows come from `store.summary.collect` for a
results folder, or from the file itself for a single run file.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from ..config.loading import end_friction_label
from ..store.folder import ResultsError
from ..store.runfile import check_run_file, is_complete, read_attrs
from ..store.summary import COLUMNS, RESULT_COLUMNS, collect, result_values

GROUP_KEYS = ("diameter_mm", "aspect_ratio", "preparation", "end_friction", "confinement_mpa")
MEASURES = ("peak_stress_mpa", "peak_strain", "peak_gauge_strain", "modulus_gpa",
            "platen_modulus_gpa",
            "poisson_ratio", "post_peak_slope_gpa")
REFERENCE_ASPECT_RATIO = 2.0  # the usual reference specimen, H = 2 D
GROUP_COLUMNS = (*GROUP_KEYS, "n_runs", "n_done", "n_failed", "n_missing",
                 *(f"{m}_{s}" for m in MEASURES for s in ("mean", "std")),
                 "strength_ratio_to_ar2")


def friction_order(label: str) -> tuple:
    """Sort key of a friction label: numbers in order, then 'fixed', then the rest."""
    try:
        return (0, float(label))
    except ValueError:
        return (1 if label == "fixed" else 2, 0.0)


def results_rows(results: str | Path) -> pd.DataFrame:
    """One row per planned run of a results folder (`store.summary.collect`),
    with the friction as a label and `path`, the absolute run file of a done run."""
    results = Path(results)
    rows = collect(results)
    rows["end_friction"] = rows["end_friction"].map(end_friction_label)
    rows["path"] = [str(results / f) if s == "done" else ""
                    for s, f in zip(rows["status"], rows["file"])]
    return rows


def has_file(rows: pd.DataFrame) -> pd.Series:
    """Whether each row names a run file (`path`): a row known only from a
    summary CSV has none."""
    if "path" not in rows:
        return pd.Series(True, index=rows.index)
    return rows["path"].map(lambda p: isinstance(p, str) and p != "").astype(bool)


# the columns a summary CSV must have to be a report's source
SUMMARY_REQUIRED = ("run_id", "status", "diameter_mm", "aspect_ratio", "end_friction", "seed",
                    "peak_stress_mpa")
NUMERIC_COLUMNS = ("diameter_mm", "aspect_ratio", "height_mm", "confinement_mpa", "seed",
                   *(c for c in RESULT_COLUMNS))
STATUSES = ("done", "failed", "missing")


def summary_rows(path: str | Path) -> pd.DataFrame:
    """The rows of a summary CSV (a results folder's summary.csv, or one kept
    apart from its run files) as a report source. A done row's `path` is its run
    file where the CSV's `file` column names one that exists beside the CSV (as
    in a results folder), else empty: such a run counts in the tables and
    analyses, and has no curve. Raises ResultsError naming the file for a CSV
    that cannot be read or lacks a column of SUMMARY_REQUIRED."""
    path = Path(path)
    try:
        rows = pd.read_csv(path, dtype={"run_id": str, "status": str, "file": str,
                                        "preparation": str, "error": str})
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ResultsError(f"{path}: not a readable summary CSV ({first})") from None
    lacking = [c for c in SUMMARY_REQUIRED if c not in rows.columns]
    if lacking:
        raise ResultsError(f"{path}: not a study summary: no column "
                           f"{', '.join(repr(c) for c in lacking)} (dem-size writes "
                           "summary.csv with them)")
    if rows.empty:
        raise ResultsError(f"{path}: no runs (a header only)")
    blank = rows.index[rows["run_id"].isna() | (rows["run_id"].astype(str).str.strip() == "")]
    if len(blank):
        raise ResultsError(f"{path}: line {int(blank[0]) + 2}: no run_id")
    bad = sorted(set(rows["status"].dropna()) - set(STATUSES)) + (
        ["(empty)"] if rows["status"].isna().any() else [])
    if bad:
        raise ResultsError(f"{path}: column 'status' holds {', '.join(map(str, bad))}; "
                           f"expected {', '.join(STATUSES)}")
    for k in NUMERIC_COLUMNS:
        if k in rows:
            rows[k] = pd.to_numeric(rows[k], errors="coerce")
    rows["end_friction"] = rows["end_friction"].map(
        lambda v: end_friction_label(None if pd.isna(v) else v))
    files = rows["file"] if "file" in rows else pd.Series("", index=rows.index)
    rows["path"] = [str(path.parent / f) if s == "done" and isinstance(f, str) and f
                    and (path.parent / f).is_file() and is_complete(path.parent / f) else ""
                    for s, f in zip(rows["status"], files.fillna(""))]
    return rows


def source_rows(source: Path) -> pd.DataFrame:
    """The rows of one report source: a results folder (`results_rows`), a
    summary CSV (`summary_rows`) or a run file (`single_run_row`)."""
    if source.is_dir():
        return results_rows(source)
    if source.is_file() and source.suffix.lower() == ".csv":
        return summary_rows(source)
    if source.is_file():
        return single_run_row(source)
    raise ResultsError(f"{source}: no such results folder, summary CSV or run file")


INTEGER_COLUMNS = ("seed", "n_particles", "n_bonds", "steps", "threads")


def _rank(status: str, path: str) -> int:
    """Which of two rows of one run a merged report keeps: a done run with its
    file, then one done without (a summary row), then failed, then missing."""
    if status == "done":
        return 3 if path else 2
    return 1 if status == "failed" else 0


def merged_rows(sources) -> tuple[pd.DataFrame, list[str]]:
    """The rows of several report sources as one study: one row per run id, in
    the order the sources first name them, the best of its rows (`_rank`; the
    first source's among equals); and a note for each run done in more than one
    source whose peak stresses differ (the same id on another machine can end
    in other last digits: the row kept is named)."""
    best: dict[str, tuple[int, int, dict]] = {}
    peaks: dict[str, list[tuple[float, Path]]] = {}
    order: list[str] = []
    for k, source in enumerate(sources):
        rows = source_rows(Path(source))
        for r in rows.to_dict("records"):
            rid = r["run_id"]
            rank = _rank(r["status"], r.get("path") or "")
            peak = pd.to_numeric(r.get("peak_stress_mpa"), errors="coerce")
            if r["status"] == "done" and pd.notna(peak) and math.isfinite(peak):
                peaks.setdefault(rid, []).append((float(peak), Path(source)))
            if rid not in best:
                order.append(rid)
                best[rid] = (rank, k, r)
            elif rank > best[rid][0]:
                best[rid] = (rank, k, r)
    notes = []
    for rid in order:
        done = peaks.get(rid, [])
        if len({round(f, 9) for f, _ in done}) > 1:
            kept = sources[best[rid][1]]
            notes.append(f"run {rid} is done in {len(done)} sources with peak stresses "
                         f"{' / '.join(f'{f:.4f}' for f, _ in done)} MPa "
                         f"({', '.join(str(s) for _, s in done)}); the row of {kept} is used")
    if not order:
        raise ResultsError(f"no runs in {', '.join(str(s) for s in sources)}")
    table = pd.DataFrame([best[rid][2] for rid in order])
    for k in INTEGER_COLUMNS:
        if k in table:
            table[k] = pd.to_numeric(table[k], errors="coerce").round().astype("Int64")
    return table, notes


def single_run_row(path: str | Path) -> pd.DataFrame:
    """The one row of a run file given on its own (a study run or `dem-size
    simulate`): geometry and loading from its attributes, else from its config."""
    path = Path(path)
    check_run_file(path)  # RunFileError for any other .h5
    a = read_attrs(path)
    config = yaml.safe_load(a.get("config", "") or "") or {}
    specimen, loading = config.get("specimen", {}) or {}, config.get("loading", {}) or {}
    diameter = a.get("nominal_diameter_mm", specimen.get("diameter_mm")) or a["diameter_mm"]
    height = a.get("nominal_height_mm") or a["height_mm"]
    ratio = a.get("aspect_ratio", specimen.get("aspect_ratio")) or height / diameter
    row = {k: None for k in COLUMNS}
    row.update({"run_id": a.get("run_id", path.stem), "diameter_mm": float(diameter),
                "aspect_ratio": float(ratio), "height_mm": float(height),
                "end_friction": end_friction_label(a.get("end_friction",
                                                     loading.get("end_friction"))),
                "preparation": a.get("preparation", "cast"),
                "confinement_mpa": float(a.get("confinement_mpa", 0.0)),
                "seed": a.get("seed"), "status": "done", "error": "", "file": path.name,
                **result_values(path, a)})
    row["path"] = str(path.resolve())
    return pd.DataFrame([row])


def with_defaults(rows: pd.DataFrame) -> pd.DataFrame:
    """The rows with a preparation ('cast' where none is given) and a
    confinement (0 where none is given) in every row, and every measure as a
    column (NaN where a table has none: a summary.csv written before
    `peak_gauge_strain` was one of its columns)."""
    # object dtype: a column read from a table without any preparation is all NaN,
    # float64, which pandas will refuse to fill with a string
    prep = (rows["preparation"] if "preparation" in rows
            else pd.Series(None, index=rows.index)).astype(object)
    conf = (rows["confinement_mpa"] if "confinement_mpa" in rows
            else pd.Series(None, index=rows.index, dtype=float))
    missing = {m: math.nan for m in MEASURES if m not in rows}
    return rows.assign(preparation=prep.fillna("cast"),
                       confinement_mpa=pd.to_numeric(conf, errors="coerce").fillna(0.0),
                       **missing)


def group_summary(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per group, in the order diameter, aspect ratio, friction: the runs
    planned, done, failed and missing, and the mean and standard deviation over
    the done replicates of each measure (sample std, ddof = 1: NaN for one
    replicate; NaN values, e.g. a modulus that could not be measured, are left
    out), and `strength_ratio_to_ar2`, the mean peak stress over that of the
    group with aspect ratio 2 of the same diameter and friction (NaN without one)."""
    out = []
    rows = with_defaults(rows)
    for key, g in rows.groupby(list(GROUP_KEYS), sort=False, dropna=False):
        done = g[g["status"] == "done"]
        rec = dict(zip(GROUP_KEYS, key))
        rec.update(n_runs=len(g), n_done=len(done), n_failed=int((g["status"] == "failed").sum()),
                   n_missing=int((g["status"] == "missing").sum()))
        for m in MEASURES:
            values = pd.to_numeric(done[m], errors="coerce").to_numpy(float)
            values = values[np.isfinite(values)]
            rec[f"{m}_mean"] = float(values.mean()) if len(values) else math.nan
            rec[f"{m}_std"] = float(values.std(ddof=1)) if len(values) > 1 else math.nan
        out.append(rec)
    table = pd.DataFrame(out, columns=list(GROUP_COLUMNS))
    table["strength_ratio_to_ar2"] = strength_ratios(table)
    def nan_last(v):
        return (1, 0.0) if not np.isfinite(v) else (0, float(v))

    order = sorted(range(len(table)), key=lambda i: (
        nan_last(table["diameter_mm"].iat[i]), nan_last(table["aspect_ratio"].iat[i]),
        str(table["preparation"].iat[i]), friction_order(table["end_friction"].iat[i]),
        nan_last(table["confinement_mpa"].iat[i])))
    return table.iloc[order].reset_index(drop=True)


def strength_ratios(table: pd.DataFrame) -> np.ndarray:
    """Mean peak stress of each group over that of the aspect-ratio-2 group with
    the same diameter, preparation, end friction and confinement (the
    correction factor to the reference cylinder); NaN where that group has no
    done run."""
    keys = list(zip(table["diameter_mm"], table["preparation"], table["end_friction"],
                    table["confinement_mpa"]))
    ref = {k: s for k, a, s in zip(keys, table["aspect_ratio"], table["peak_stress_mpa_mean"])
           if np.isclose(a, REFERENCE_ASPECT_RATIO) and np.isfinite(s)}
    return np.array([s / ref[k] if k in ref else math.nan
                     for k, s in zip(keys, table["peak_stress_mpa_mean"])], dtype=float)


def format_table(table: pd.DataFrame) -> str:
    """The group table as aligned text, for the terminal."""
    return _text_rows(table, markdown=False)


def markdown_table(table: pd.DataFrame) -> str:
    return _text_rows(table, markdown=True)


HEADERS = ("D [mm]", "H/D", "preparation", "friction", "confinement [MPa]", "runs", "done", "failed", "missing",
           "peak stress [MPa]", "peak strain, platens [1e-3]", "peak strain, gauge [1e-3]",
           "modulus [GPa]",
           "platen modulus [GPa]", "Poisson's ratio", "post-peak slope [GPa]", "f / f(H/D=2)")


def _pm(mean: float, std: float, scale: float = 1.0, digits: int = 2) -> str:
    if not math.isfinite(mean):
        return "-"
    text = f"{mean * scale:.{digits}f}"
    return text + (f" ± {std * scale:.{digits}f}" if math.isfinite(std) else "")


def _cells(r) -> list[str]:
    ratio = r["strength_ratio_to_ar2"]
    return [f"{r['diameter_mm']:g}", f"{r['aspect_ratio']:g}", str(r["preparation"]),
            str(r["end_friction"]), f"{r['confinement_mpa']:g}",
            str(r["n_runs"]), str(r["n_done"]), str(r["n_failed"]), str(r["n_missing"]),
            _pm(r["peak_stress_mpa_mean"], r["peak_stress_mpa_std"]),
            _pm(r["peak_strain_mean"], r["peak_strain_std"], 1e3, 3),
            _pm(r["peak_gauge_strain_mean"], r["peak_gauge_strain_std"], 1e3, 3),
            _pm(r["modulus_gpa_mean"], r["modulus_gpa_std"], digits=1),
            _pm(r["platen_modulus_gpa_mean"], r["platen_modulus_gpa_std"], digits=1),
            _pm(r["poisson_ratio_mean"], r["poisson_ratio_std"], digits=3),
            _pm(r["post_peak_slope_gpa_mean"], r["post_peak_slope_gpa_std"], digits=1),
            f"{ratio:.3f}" if math.isfinite(ratio) else "-"]


def _text_rows(table: pd.DataFrame, markdown: bool) -> str:
    body = [_cells(r) for _, r in table.iterrows()]
    if markdown:
        lines = ["| " + " | ".join(HEADERS) + " |",
                 "|" + "|".join("---:" for _ in HEADERS) + "|"]
        return "\n".join(lines + ["| " + " | ".join(c) + " |" for c in body])
    widths = [max(len(h), *(len(c[i]) for c in body)) if body else len(h)
              for i, h in enumerate(HEADERS)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(HEADERS, widths))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(cells, widths)) for cells in body]
    return "\n".join(lines)
