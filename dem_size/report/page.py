"""The report of a results folder (or of one run file): the group table as CSV,
the figures as PNG and `report.md`, which shows them all.

A results folder ``R`` gets ``R/report/summary_by_group.csv``, ``R/report/*.png``
and ``R/report.md``; a run file ``X.h5`` gets the same in ``X_report/`` beside
it (report.md included). Several sources (results folders, summary CSVs, run
files) make one report in the folder ``--out`` names. Failed and missing runs
are listed, never fatal.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..store.folder import ResultsError, read_plan, write_atomic
from ..store.runfile import read_run
from . import analyses, cracks, figures
from .table import (REFERENCE_ASPECT_RATIO, friction_order, group_summary, markdown_table,
                    has_file, merged_rows, results_rows, single_run_row, with_defaults)


CAST = "cast"  # specimen.generate.CAST, without importing the kernels


@dataclass
class Report:
    """What `build_report` wrote: the page, the table (and its CSV), the figures
    (path -> caption), and the notes on what is missing."""

    page: Path
    table_csv: Path
    groups: pd.DataFrame
    rows: pd.DataFrame
    figures: dict[Path, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    crack_run: str | None = None
    corrections: pd.DataFrame | None = None  # analyses.correction_table (studies only)
    corrections_csv: Path | None = None
    size_fits: list = field(default_factory=list)  # analyses.SizeLawFit per friction
    size_fit_notes: list[str] = field(default_factory=list)
    size_fits_csv: Path | None = None
    failure_modes: dict[Path, tuple] = field(default_factory=dict)  # path -> (H/D, friction, run)
    failure_diameter: float | None = None
    failure_preparation: str | None = None  # the preparation of the failure modes' runs
    # (H/D, friction) -> the failure zone of the failure mode's run
    failure_zones: dict[tuple, cracks.FailureZone] = field(default_factory=dict)
    all_groups: pd.DataFrame | None = None  # every group, the confined ones too (the table)
    richart: list = field(default_factory=list)  # analyses.RichartFit per confined group
    richart_csv: Path | None = None


def build_report(source, run_id: str | None = None, out: str | Path | None = None,
                 title: str | None = None) -> Report:
    """Write the report of a results folder, or of a single run file. ``run_id``
    picks the run whose crack pattern is drawn (default: the first done run
    with a run file).

    ``source`` may also be a list of sources (results folders, summary CSVs, run
    files: `table.merged_rows`), reported as one study into ``out``
    (``out``/report.md and ``out``/report/), which is then required; with one
    folder or run file, ``out`` moves its report there (a run file's stays the
    report of one run). A run given only by a
    summary row (its run file elsewhere or deleted) counts in the tables and the
    analyses and has no curve. Raises ResultsError for a source that is none of
    these, for an unknown run id, or for several sources without ``out``.
    ``title`` replaces the page's title (default: "Study <name>" from the plan
    the folders share, else the name of ``out``; "Run <file>" for a run file)."""
    sources = [Path(s) for s in (source if isinstance(source, (list, tuple)) else [source])]
    if not sources:
        raise ResultsError("no source to report: give a results folder, a summary CSV or "
                           "a run file")
    merged_notes: list[str] = []
    if out is None and len(sources) == 1 and (sources[0].is_dir()
                                              or sources[0].suffix.lower() != ".csv"):
        source = sources[0]
        if source.is_file():
            rows = single_run_row(source)
            out_dir = source.with_name(f"{source.stem}_report")
            page, figure_dir, default_title = out_dir / "report.md", out_dir, f"Run {source.name}"
            many = False
        elif source.is_dir():
            rows = results_rows(source)
            plan = read_plan(source) or {}
            out_dir, figure_dir = source, source / "report"
            page, default_title = source / "report.md", f"Study {plan.get('study', source.name)}"
            many = True
        else:
            raise ResultsError(f"{source}: no such results folder or run file")
    else:
        for s in sources:
            if not s.exists():
                raise ResultsError(f"{s}: no such results folder, summary CSV or run file")
        if out is None:
            what = "a summary CSV needs" if len(sources) == 1 else f"{len(sources)} sources need"
            raise ResultsError(f"{what} --out DIR, the folder to write the report into "
                               f"({', '.join(str(s) for s in sources)})")
        out_dir = Path(out)
        if out_dir.exists() and not out_dir.is_dir():
            raise ResultsError(f"{out_dir}: not a folder (the report goes into a folder)")
        rows, merged_notes = merged_rows(sources)
        figure_dir, page = out_dir / "report", out_dir / "report.md"
        one_file = len(sources) == 1 and sources[0].is_file() and sources[0].suffix.lower() != ".csv"
        # the study's name where every folder's plan gives the same, else the folder's
        names = {(read_plan(s) or {}).get("study") for s in sources if s.is_dir()}
        name = names.pop() if len(names) == 1 and None not in names else out_dir.resolve().name
        default_title = f"Run {sources[0].name}" if one_file else f"Study {name}"
        many = not one_file
    if title is not None:
        title = " ".join(str(title).split())
        if not title:
            raise ResultsError("--title is empty: give the page a title, or leave it out")
    else:
        title = default_title
    done = rows[rows["status"] == "done"]
    if run_id is not None and run_id not in set(done["run_id"]):
        raise ResultsError(f"{', '.join(str(s) for s in sources)}: no done run '{run_id}' "
                           f"(done: {', '.join(done['run_id']) or 'none'})")
    with_file = done[has_file(done)]
    if run_id is not None and run_id not in set(with_file["run_id"]):
        raise ResultsError(f"run {run_id} is known only by a summary row: no run file to draw "
                           f"its crack pattern from (runs with files: "
                           f"{', '.join(with_file['run_id']) or 'none'})")
    figure_dir.mkdir(parents=True, exist_ok=True)
    rows = with_defaults(rows)
    groups = group_summary(rows)
    confined = rows["confinement_mpa"] > 0
    # the figures and analyses of compression are of the unconfined runs; the
    # confined ones have their own (`_draw_confined`)
    report = Report(page, figure_dir / "summary_by_group.csv",
                    groups[groups["confinement_mpa"] == 0].reset_index(drop=True),
                    rows[~confined], all_groups=groups)
    write_atomic(report.table_csv, groups.to_csv(index=False))
    report.notes += merged_notes + missing_notes(rows)
    volumetric, heights = {}, {}
    crack_id = run_id or (with_file["run_id"].iat[0] if len(with_file) else None)
    curves, crack = load_runs(done, crack_id, report.notes, volumetric, heights)
    if confined.any():
        _draw_confined(report, figure_dir, rows, curves)
    if many:
        _analyse(report, figure_dir)
    _draw_all(report, figure_dir, curves, crack, many=many)
    _draw_volumetric(report, figure_dir, volumetric)
    if many:
        _draw_post_peak(report, figure_dir, curves, heights)
        _draw_failure_modes(report, figure_dir)
    for stale in set(figure_dir.glob("*.png")) - set(report.figures) - set(report.failure_modes):
        stale.unlink()  # figures of an earlier report that this one does not show
    write_atomic(page, page_text(title, report, out_dir))
    return report


def load_runs(done: pd.DataFrame, crack_id: str | None,
              notes: list[str] | None = None,
              volumetric: dict | None = None,
              heights: dict | None = None) -> tuple[dict, dict | None]:
    """The curves (run_id -> (strain, stress_mpa)) of the done runs, and the
    whole record of the run whose crack pattern is drawn; a run file that cannot
    be read is left out, with a line in ``notes``. ``volumetric``, where given,
    gets run_id -> (volumetric_strain, stress_mpa) of the runs that have one
    (files from before the gauges have none); ``heights`` run_id -> the
    specimen height [m] the strain is over."""
    curves, crack = {}, None
    no_file = list(done["run_id"][~has_file(done)])
    if no_file and notes is not None:
        notes.append(f"{len(no_file)} done run{'' if len(no_file) == 1 else 's'} "
                     f"{'has' if len(no_file) == 1 else 'have'} no run file among the "
                     "sources (a summary row only): in the tables and the analyses, without "
                     f"a curve ({', '.join(no_file[:8])}{', ...' if len(no_file) > 8 else ''})")
    for rid, path in zip(done["run_id"][has_file(done)], done["path"][has_file(done)]):
        try:
            run = read_run(path)
        except (OSError, KeyError) as exc:
            if notes is not None:
                notes.append(f"run {rid}: {path} cannot be read ({exc}); its curve is left out")
            continue
        curves[rid] = (np.asarray(run["strain"], float), np.asarray(run["stress_mpa"], float))
        if volumetric is not None and "volumetric_strain" in run:
            volumetric[rid] = (np.asarray(run["volumetric_strain"], float), curves[rid][1])
        if heights is not None:
            heights[rid] = 1e-3 * float(run["attrs"]["height_mm"])
        if rid == crack_id:
            crack = run
            crack["run_id"] = rid
    return curves, crack


def _draw_all(report: Report, folder: Path, curves: dict, crack: dict | None,
              many: bool) -> None:
    groups, rows, notes = report.groups, report.rows, report.notes
    styles = figures.Styles(groups)

    def put(name: str, fig, caption: str) -> None:
        report.figures[figures.save(fig, folder / name)] = caption

    have = groups[groups["n_done"] > 0]
    # the curves' diameters: a run known only by its summary row has none
    drawn = rows[(rows["status"] == "done") & rows["run_id"].isin(list(curves))]
    for d in sorted(drawn["diameter_mm"].dropna().unique()):
        put(f"stress_strain_d{d:g}mm.png",
            figures.stress_strain_figure(rows, curves, d, styles),
            f"Stress-strain curves of the D = {d:g} mm cylinders (colour: H/D, line style: "
            "end friction; thin: replicates, bold: their mean).")
    if many and len(have):
        put("peak_stress_vs_aspect_ratio.png", figures.peak_vs_aspect_figure(groups, styles),
            "Peak stress against aspect ratio, per end friction (colour) and diameter "
            "(marker); bars: one standard deviation over replicates.")
        drawn_fits = [f for f in report.size_fits if f.meaningful]
        put("peak_stress_vs_diameter.png",
            figures.peak_vs_diameter_figure(groups, styles, drawn_fits),
            "Size effect: peak stress against diameter, per aspect ratio (colour) and end "
            "friction (line style, marker); bars: one standard deviation"
            + ("; thin black lines: Bažant's size-effect law fitted at H/D 2 (see the size-effect "
               "law section)." if drawn_fits else "."))
        put("peak_strain.png", figures.peak_strain_figure(groups, styles),
            "Strain at the peak against aspect ratio (left) and diameter (right); bars: one "
            "standard deviation.")
        if np.isfinite(groups["post_peak_slope_gpa_mean"]).any():
            put("post_peak_slope.png", figures.post_peak_figure(groups, styles),
                "Post-peak slope (secant from the peak to 50 % of it) against aspect ratio "
                "(left) and diameter (right); bars: one standard deviation.")
        if np.isfinite(groups["strength_ratio_to_ar2"]).any():
            put("strength_ratio_to_ar2.png", figures.normalised_strength_figure(groups, styles),
                "Peak stress relative to the H/D = 2 cylinder of the same diameter and end "
                "friction: the aspect-ratio correction factors.")
        else:
            notes.append(f"no group with aspect ratio {REFERENCE_ASPECT_RATIO:g} has a done "
                         "run: the normalised strength figure is left out")
        lacking = have[~np.isfinite(have["strength_ratio_to_ar2"])]
        if np.isfinite(groups["strength_ratio_to_ar2"]).any() and len(lacking):
            pairs = sorted({f"D {d:g} mm / {figures.friction_text(f)}"
                            for d, f in zip(lacking["diameter_mm"], lacking["end_friction"])})
            notes.append(f"no done H/D = {REFERENCE_ASPECT_RATIO:g} reference for "
                         f"{'; '.join(pairs)}: no strength ratio there")
    if crack is not None:
        report.crack_run = crack["run_id"]
        title = f"Broken bonds of run {crack['run_id']}"
        put(f"crack_pattern_{crack['run_id']}.png", figures.crack_pattern_figure(crack, title),
            f"Crack pattern of run {crack['run_id']}: broken bonds in side view, coloured by "
            "mode (tension / shear), inside the specimen outline.")
        _draw_crack_plane(put, crack, notes)
    elif not len(rows[rows["status"] == "done"]):
        notes.append("no done run: no curves and no crack pattern")
    elif not curves and not has_file(rows[rows["status"] == "done"]).any():
        notes.append("no done run has a run file among the sources: no curves and no crack "
                     "pattern")
    else:
        notes.append("the run of the crack pattern cannot be read: no crack pattern")


def _draw_crack_plane(put, crack: dict, notes: list[str]) -> None:
    """The slice and the damage map of the crack run (report/cracks.py), or a
    note saying why one is left out."""
    rid = crack["run_id"]
    fig = figures.crack_slice_figure(crack, f"Broken bonds near y = 0\nrun {rid}")
    if fig is None:
        notes.append(f"run {rid}: its largest particle radius is not recorded: no crack slice")
    else:
        put(f"crack_slice_{rid}.png", fig,
            f"Crack slice of run {rid}: the bonds broken within one r_max (the largest particle "
            "radius) of the diametral x-z plane through the axis (y = 0), at their contact "
            "points when they broke, coloured by when they broke: grey before the peak "
            "stress, orange from the peak to the first sample after it at 80 % of the peak, "
            "purple after that (to the end of the run).")
    fig = figures.damage_map_figure(crack, f"Damage near y = 0\nrun {rid}")
    if fig is None:
        notes.append(f"run {rid}: the run file has no bond positions (written before they "
                     "were recorded): no damage map")
    else:
        put(f"damage_map_{rid}.png", fig,
            f"Damage map of run {rid}: the fraction of the bonds broken at the end of the run "
            "in each cell (about r_max square, tiling the specimen's side view) of the x-z "
            "plane, counting the bonds within one r_max of the plane y = 0 at their contact "
            "points at bond creation; colour from light (the least damaged cell) to dark (the "
            "most damaged), the values on the colour bar; blank: no bonds.")


def _draw_volumetric(report: Report, folder: Path, volumetric: dict) -> None:
    """Stress against volumetric strain, one figure per diameter with a run
    that has it; a note where done runs have none (older run files)."""
    rows, groups = report.rows, report.groups
    styles = figures.Styles(groups)
    done = rows[rows["status"] == "done"]
    for d in sorted(done["diameter_mm"].dropna().unique()):
        ids = done[np.isclose(done["diameter_mm"], d)]["run_id"]
        if not any(r in volumetric for r in ids):
            continue
        name = folder / f"volumetric_strain_d{d:g}mm.png"
        fig = figures.volumetric_figure(rows, volumetric, d, styles)
        report.figures[figures.save(fig, name)] = (
            f"Axial stress against volumetric strain eps_v = eps_axial + 2 eps_lateral of the "
            f"D = {d:g} mm cylinders (compression positive: a shrinking volume is positive; "
            "colour: H/D, line style: end friction, one line per run). The dot marks the "
            "onset of dilation, where eps_v is largest: from there on the volume grows. The "
            "strain axis spans the curves up to their peaks; the softening branches run off "
            "to the left.")
    # of the runs whose files were read (a summary row has no file: load_runs says so)
    read = done[has_file(done)]
    lacking = [r for r in read["run_id"] if r not in volumetric]
    if len(read) and lacking:
        report.notes.append(f"{len(lacking)} done run{'' if len(lacking) == 1 else 's'} "
                            "recorded no volumetric strain (run files from before the strain "
                            "gauges): left out of the volumetric strain figures")


def _analyse(report: Report, folder: Path) -> None:
    """The correction factors (and their CSV) and the size-effect law fits of a
    study (`analyses`)."""
    report.corrections = analyses.correction_table(report.groups)
    report.corrections_csv = folder / "aspect_ratio_corrections.csv"
    write_atomic(report.corrections_csv, report.corrections.to_csv(index=False))
    report.size_fits, report.size_fit_notes = analyses.size_law_fits(report.rows)
    report.size_fits_csv = folder / "size_effect_law.csv"
    write_atomic(report.size_fits_csv,
                 analyses.size_law_table(report.size_fits).to_csv(index=False))


def _draw_confined(report: Report, folder: Path, rows: pd.DataFrame, curves: dict) -> None:
    """The triaxial runs: Richart's fit per group (and its CSV), the confined
    stress-strain curves and f_cc against P."""
    report.richart = analyses.richart_fits(rows)
    report.richart_csv = folder / "richart_fit.csv"
    write_atomic(report.richart_csv, analyses.richart_table(report.richart).to_csv(index=False))
    done = rows[(rows["status"] == "done") & rows["run_id"].isin(list(curves))]
    keys = sorted({(d, a, p, f) for d, a, p, f, c in zip(
        done["diameter_mm"], done["aspect_ratio"], done["preparation"], done["end_friction"],
        done["confinement_mpa"]) if c > 0})
    for d, a, p, f in keys:
        name = f"confined_stress_strain_d{d:g}mm_hd{a:g}_{p}_mu{f}.png"
        fig = figures.confined_stress_strain_figure(rows, curves, (d, a, p, f))
        report.figures[figures.save(fig, folder / name)] = (
            f"Axial stress sigma_1 against the axial (platen) strain from the confined state, "
            f"D = {d:g} mm, H/D {a:g}, {p}, {figures.friction_text(f)}: colour by the "
            "confining pressure P (0: uniaxial compression); thin: replicates, bold: their "
            "mean.")
    if report.richart:
        fig = figures.richart_figure(rows, report.richart)
        report.figures[figures.save(fig, folder / "richart_fit.png")] = (
            "Peak axial stress f_cc against the confining pressure P: every replicate (dots) "
            "and Richart's line f_cc = f_c + k P fitted to them per group.")


def richart_lines(report: Report, base: Path) -> list[str]:
    """The section of the confined strength (nothing without confined runs)."""
    if report.richart_csv is None:
        return []
    csv = _rel(report.richart_csv, base)
    lines = ["## Confined strength (Richart)", "",
             "Richart's f_cc = f_c + k P fitted by least squares to the peak axial stresses of "
             "every done replicate of a group against its confining pressure P (0: the "
             "uniaxial test); ± one standard deviation from the covariance s² (XᵀX)⁻¹. The "
             "Mohr-Coulomb friction angle is that of k = (1 + sin φ) / (1 - sin φ). Normal-"
             "strength concrete gives k about 4 (Richart et al. 1928: 4.1) for P up to about "
             f"0.2 f_c. As CSV: [{csv}]({csv}).", ""]
    if not report.richart:
        return lines + ["No group has done runs at two confinements or more: no fit.", ""]
    lines += ["| D [mm] | H/D | preparation | friction | f_c [MPa] | k | φ [deg] | "
              "largest P / f_c | points | P [MPa] |", "|---:|---:|---|---|---:|---:|---:|---:|"
              "---:|---|"]
    for f in report.richart:
        lines.append(f"| {f.diameter_mm:g} | {f.aspect_ratio:g} | {f.preparation} | "
                     f"{figures.friction_text(f.end_friction)} | "
                     f"{_pm(f.f_c_mpa, f.f_c_std_mpa)} | {_pm(f.k, f.k_std)} | "
                     f"{_pm(f.friction_angle_deg, f.friction_angle_std_deg)} | "
                     f"{f.max_confinement_over_f_c:.2f} | {f.n_points} | "
                     f"{', '.join(f'{p:g}' for p in f.confinements_mpa)} |")
    return lines + [""]


def _draw_post_peak(report: Report, folder: Path, curves: dict, heights: dict) -> None:
    """Stress against post-peak displacement, one figure per diameter with done runs."""
    rows, styles = report.rows, figures.Styles(report.groups)
    done = rows[(rows["status"] == "done") & rows["run_id"].isin(list(curves))]
    for d in sorted(done["diameter_mm"].dropna().unique()):
        fig = figures.post_peak_displacement_figure(rows, curves, heights, d, styles)
        report.figures[figures.save(fig, folder / f"post_peak_displacement_d{d:g}mm.png")] = (
            f"Post-peak stress against the platen displacement beyond the peak, u = (strain - "
            f"strain at the peak) x specimen height, of the D = {d:g} mm cylinders: one panel "
            "per end friction, colour by H/D; thin: replicates, bold: their mean on a common "
            "displacement grid (to the shortest replicate). Where the softening localises "
            "(low-friction ends, van Mier et al. 1997) the curves of different heights "
            "nearly coincide.")


def _draw_failure_modes(report: Report, folder: Path) -> None:
    """The crack slice (`cracks.crack_slice`) of one run per (H/D, friction)
    at the largest diameter with done runs: the run of the lowest seed whose
    file can be read; and that run's failure zone (`cracks.failure_zone`)."""
    rows = report.rows
    done = rows[(rows["status"] == "done") & has_file(rows)]
    if not len(done) or not done["diameter_mm"].notna().any():
        return
    d = float(done["diameter_mm"].max())  # the largest with run files
    report.failure_diameter = d
    largest = done[np.isclose(done["diameter_mm"], d)]
    # one preparation: cast where there is a cast run (the mould's cylinder is
    # the standard test), else the first there is; a cored run never stands in
    # for a cast one
    preparations = list(dict.fromkeys(largest["preparation"].fillna(CAST)))
    report.failure_preparation = CAST if CAST in preparations else preparations[0]
    largest = largest[largest["preparation"].fillna(CAST) == report.failure_preparation]
    for (a, mu), g in largest.groupby(["aspect_ratio", "end_friction"], sort=True):
        g = g.sort_values("seed")
        for rid, path in zip(g["run_id"], g["path"]):
            try:
                run = read_run(path)
            except (OSError, KeyError):
                continue  # load_runs has named it
            run["run_id"] = rid
            fig = figures.crack_slice_figure(
                run, f"D {d:g} mm, H/D {a:g}, {figures.friction_text(mu)}\nrun {rid}")
            if fig is None:
                report.notes.append(f"run {rid}: its largest particle radius is not recorded: "
                                    "no crack slice for the failure modes")
                break
            name = folder / f"failure_mode_d{d:g}mm_hd{a:g}_mu{mu}.png"
            report.failure_modes[figures.save(fig, name)] = (a, mu, rid)
            zone = cracks.failure_zone(run)
            if zone is not None:
                report.failure_zones[(a, mu)] = zone
            break


def missing_notes(rows: pd.DataFrame) -> list[str]:
    """One line per run that is not done: failed (with its error) or missing."""
    notes = []
    for _, r in rows[rows["status"] != "done"].iterrows():
        what = (f"D {r['diameter_mm']:g} mm, H/D {r['aspect_ratio']:g}, "
                f"{figures.friction_text(r['end_friction'])}, seed {r['seed']}")
        if r["status"] == "failed":
            notes.append(f"run {r['run_id']} ({what}) failed: {r['error']}")
        else:
            notes.append(f"run {r['run_id']} ({what}) is missing (not run yet)")
    return notes


def page_text(title: str, report: Report, base: Path) -> str:
    rows = report.rows
    n = {s: int((rows["status"] == s).sum()) for s in ("done", "failed", "missing")}
    lines = [f"# {title}", "",
             f"{len(rows)} run{'' if len(rows) == 1 else 's'}: {n['done']} done, "
             f"{n['failed']} failed, {n['missing']} missing.", "", "## Summary by group", "",
             "Mean ± standard deviation over the done replicates; f / f(H/D=2) is the mean "
             "peak stress over that of the H/D = 2 group of the same diameter and end "
             "friction. The peak strain is read on the platens (their approach over the "
             "height) and on the gauge over the middle of the specimen; the modulus and "
             "Poisson's ratio are ASTM C469 chords on the strain gauges, the platen modulus "
             "the chord on the platen strain (run files from before model version 4 have "
             "the platen one as their modulus, and no gauge peak strain, platen modulus or "
             "Poisson's ratio). "
             f"As CSV: [{_rel(report.table_csv, base)}]"
             f"({_rel(report.table_csv, base)}).", "",
             markdown_table(report.groups if report.all_groups is None else report.all_groups),
             ""]
    if report.notes:
        lines += ["## Missing and failed", ""] + [f"- {t}" for t in report.notes] + [""]
    lines += analysis_lines(report, base)
    lines += richart_lines(report, base)
    lines += ["## Figures", ""]
    for path, caption in report.figures.items():
        lines += [f"![{caption}]({_rel(path, base)})", "", f"*{caption}*", ""]
    return "\n".join(lines)


def analysis_lines(report: Report, base: Path) -> list[str]:
    """The sections of a study's analyses: correction factors, the size-effect
    law, the failure modes (nothing for a single run file)."""
    lines = []
    if report.corrections is not None:
        lines += ["## Aspect-ratio correction factors", ""]
        if len(report.corrections):
            csv = _rel(report.corrections_csv, base)
            lines += [
                "f(H/D) / f(2): the mean peak stress of a group over that of the H/D = 2 group "
                "of the same diameter and end friction, ± its standard deviation propagated to "
                "first order from the two groups' sample standard deviations over replicates, "
                "R sqrt((s_a/m_a)² + (s_2/m_2)²) (none shown where a group has one replicate). "
                "The standards give factors that multiply a strength to the H/D = 2 one, "
                "f(2) / f(H/D); their columns here are 1 / factor, to read beside the study's: "
                "ASTM C39 (1.75: 0.98, 1.50: 0.96, 1.25: 0.93, 1.00: 0.87, interpolated "
                "linearly between; no correction above H/D 1.75, none given below 1) and "
                "BS 1881-120 (core factor 2.5 / (1.5 + 1/λ), so f(λ) / f(2) = (1.5 + 1/λ) / 2). "
                "Both are for specimens loaded between ordinary (dry steel) platens, so they "
                "compare with the study's high-friction columns (BS 1881-120's is for drilled "
                "cores, ASTM C39's for cylinders and, through C42, cores). "
                f"As CSV: [{csv}]({csv}).", "", analyses.correction_markdown(report.corrections),
                ""]
        else:
            lines += ["No group has a done H/D = 2 reference of its diameter and end friction: "
                      "no correction factors.", ""]
    if report.corrections is not None:
        lines += size_law_lines(report, base)
    if report.failure_modes:
        lines += failure_mode_lines(report, base)
    return lines


def size_law_lines(report: Report, base: Path) -> list[str]:
    csv = _rel(report.size_fits_csv, base)
    lines = ["## Size-effect law at H/D 2", "",
             "Bažant's type-1 size-effect law f = f_inf (1 + D_b / D)^(1/2), fitted per end "
             "friction by least squares to every done replicate at H/D 2 (Gauss-Newton from the "
             "linear fit of f² against 1/D); ± one standard deviation from the covariance "
             "s² (JᵀJ)⁻¹, s² the residual sum of squares over (points - 2). The law lets "
             "the strength only fall with the diameter (D_b >= 0); where the data rise, the "
             f"fit is reported, not drawn. As CSV: [{csv}]({csv}).", ""]
    if report.size_fits:
        lines += ["| friction | f_inf [MPa] | D_b [mm] | rms residual [MPa] | points | "
                  "diameters [mm] | reading |", "|---|---:|---:|---:|---:|---|---|"]
        for fit in report.size_fits:
            reading = ("fitted, drawn on peak_stress_vs_diameter.png" if fit.meaningful
                       else fit.message)
            several = len({x.preparation for x in report.size_fits}) > 1
            lines.append(f"| {figures.friction_text(fit.end_friction)}"
                         f"{f', {fit.preparation}' if several else ''} | "
                         f"{_pm(fit.f_inf_mpa, fit.f_inf_std_mpa)} | "
                         f"{_pm(fit.d_b_mm, fit.d_b_std_mm)} | {fit.rms_mpa:.3g} | "
                         f"{fit.n_points} | {', '.join(f'{d:g}' for d in fit.diameters_mm)} | "
                         f"{reading} |")
        lines.append("")
    lines += [f"- {t}" for t in report.size_fit_notes]
    if report.size_fit_notes:
        lines.append("")
    if not report.size_fits and not report.size_fit_notes:
        lines += ["No done run at H/D 2: no size-effect law fitted.", ""]
    return lines


def _pm(value: float, std: float) -> str:
    if not np.isfinite(value):
        return "-"
    return f"{value:.3g}" + (f" ± {std:.2g}" if np.isfinite(std) else "")


def failure_mode_lines(report: Report, base: Path) -> list[str]:
    """The crack slices of the failure modes as a table, a row per end
    friction and a column per H/D, and their runs' failure zones as another."""
    cells = {(a, mu): (path, rid) for path, (a, mu, rid) in report.failure_modes.items()}
    ratios = sorted({a for a, _ in cells})
    frictions = sorted({mu for _, mu in cells}, key=friction_order)
    lines = [f"## Failure modes at D = {report.failure_diameter:g} mm"
             + (f" ({report.failure_preparation})"
                if report.failure_preparation not in (None, CAST) else ""), "",
             "The crack slice of one run per H/D and end friction (the lowest seed"
             + ("; of the cast runs where the study has others too"
                if len(set(report.rows["preparation"].dropna())) > 1 else "")
             + "): the bonds "
             "broken within one r_max of the diametral plane y = 0, coloured by when they "
             "broke (grey before the peak, orange to 80 % post-peak, purple after).", ""]

    def image(a, mu) -> str:
        if (a, mu) not in cells:
            return "no done run"
        path, rid = cells[(a, mu)]
        return f"![H/D {a:g}, {figures.friction_text(mu)}, run {rid}]({_rel(path, base)})"

    lines += _friction_table(ratios, frictions, image, ":---:")
    if report.failure_zones:
        lines += ["", "Where they failed (`cracks.failure_zone`): the share of the breaks from "
                  f"the peak to 80 % post-peak in the lower or the upper {cracks.END_ZONE:g} H, "
                  f"whichever is larger ({cracks.END_ZONE:.2f} when spread evenly over the "
                  "height, 1 when all at one end), and the lateral slip of the specimen's "
                  f"upper {cracks.END_LAYER:g} H against its lower {cracks.END_LAYER:g} H at "
                  "the end of the run (each layer's translation at the axis, its lateral "
                  "expansion fitted out).", ""]
        lines += _friction_table(ratios, frictions, lambda a, mu: _zone_cell(
            report.failure_zones.get((a, mu)), (a, mu) in cells), "---:")
    return lines + [""]


def _friction_table(ratios, frictions, cell, align: str) -> list[str]:
    """A markdown table with a row per end friction and a column per H/D, its
    cells ``cell(H/D, friction)``, aligned by ``align`` (':---:', '---:')."""
    lines = ["| friction | " + " | ".join(f"H/D {a:g}" for a in ratios) + " |",
             "|---|" + "|".join(align for _ in ratios) + "|"]
    for mu in frictions:
        row = [figures.friction_text(mu)] + [cell(a, mu) for a in ratios]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _zone_cell(zone: cracks.FailureZone | None, has_run: bool) -> str:
    if zone is None:
        return "not recorded" if has_run else "no done run"
    where = ("no breaks to 80 % post-peak" if math.isnan(zone.end_share) else
             f"{zone.end_share:.2f}" + (f" at the {zone.end}" if zone.end else " at each end"))
    slip = "-" if math.isnan(zone.end_slip_m) else f"{zone.end_slip_m * 1e6:.0f} µm"
    return f"{where}, slip {slip}"


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(path, base)).as_posix()


def describe(report: Report) -> str:
    """What `dem-size report` prints after the table."""
    lines = [f"notes: {t}" for t in report.notes]
    lines.append(f"wrote {report.page}")
    lines.append(f"wrote {report.table_csv}")
    for csv in (report.corrections_csv, report.size_fits_csv, report.richart_csv):
        if csv is not None:
            lines.append(f"wrote {csv}")
    lines += [f"wrote {p}" for p in report.figures]
    lines += [f"wrote {p}" for p in report.failure_modes]
    return "\n".join(lines)
