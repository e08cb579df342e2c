"""The report: group table, figures, report.md, VTK export, on a small results
folder with done, failed and missing runs."""

import json
import math
import shutil

import h5py
import meshio
import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from matplotlib.collections import PathCollection

from dem_size.store.summary import _row_from_file, write_summary
from dem_size.batch.execute import RunTask, execute_run
from dem_size.cli import main
from dem_size.config import load_material
from dem_size.config.study import RunSpec
from dem_size.report import build_report, export_vtk
from dem_size.report import figures
from dem_size.report.page import load_runs
from dem_size.report.table import group_summary, merged_rows, results_rows, single_run_row
from dem_size.store.runfile import read_run, write_run

# a small grading, and bonds whose moments count in full: a brittle material whose
# runs stop soon after the peak (the default, ductile one goes on for 4 times longer)
SMALL = {"grading.aggregate_diameters_mm": [3, 5], "grading.mortar_diameters_mm": [1.6, 2.4],
         "bonds.mm.moment_factor": 1.0, "bonds.itz.moment_factor": 1.0}
# four packings; runs that differ only in their end friction share one
DONE = [RunSpec(12, 2.0, 0.0, 0, 5.0), RunSpec(12, 2.0, "fixed", 0, 5.0),
        RunSpec(16, 1.0, 0.0, 0, 5.0), RunSpec(16, 1.0, "fixed", 0, 5.0),
        RunSpec(16, 1.0, 0.0, 1, 5.0), RunSpec(16, 2.0, 0.0, 0, 5.0)]
FAILED = RunSpec(12, 1.0, 0.0, 0, 5.0)
MISSING = RunSpec(16, 2.0, "fixed", 0, 5.0)


def plan_entry(spec, material):
    return {"run_id": spec.run_id(material), "diameter_mm": spec.diameter_mm,
            "aspect_ratio": spec.aspect_ratio, "height_mm": spec.height_mm,
            "end_friction": spec.end_friction, "seed": spec.seed,
            "transits_to_peak": spec.transits_to_peak}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """results/<name>/ with six done runs, one failed and one missing."""
    material = load_material(None, SMALL)
    root = tmp_path_factory.mktemp("report")
    results = root / "results" / "tiny"
    (results / "runs").mkdir(parents=True)
    specs = DONE[:5] + [FAILED] + DONE[5:] + [MISSING]
    (results / "plan.json").write_text(json.dumps(
        {"study": "tiny", "study_file": "tiny.yaml",
         "runs": [plan_entry(s, material) for s in specs]}))
    for spec in DONE:
        rid = spec.run_id(material)
        outcome = execute_run(RunTask(rid, spec, material, threads=1,
                                      cache_dir=str(root / "cache")))
        assert outcome.ok, outcome.error
        write_run(results / "runs" / f"{rid}.h5", outcome.result, outcome.config_yaml, spec.seed)
    fid = FAILED.run_id(material)
    (results / "runs" / f"{fid}.failed.json").write_text(json.dumps(
        {"run_id": fid, "error": "unstable: made up for the test", "spec": plan_entry(FAILED,
                                                                                    material)}))
    write_summary(results)
    return {"results": results, "material": material,
            "ids": {s: s.run_id(material) for s in specs}}


@pytest.fixture(scope="module")
def report(study):
    return build_report(study["results"])


def test_every_promised_file_exists_and_is_not_empty(study, report):
    res = study["results"]
    cracks = [f"{kind}_{study['ids'][DONE[0]]}.png"
              for kind in ("crack_pattern", "crack_slice", "damage_map")]
    names = ["summary_by_group.csv", "stress_strain_d12mm.png", "stress_strain_d16mm.png",
             "peak_stress_vs_aspect_ratio.png", "peak_stress_vs_diameter.png",
             "peak_strain.png", "post_peak_slope.png", "strength_ratio_to_ar2.png",
             "volumetric_strain_d12mm.png", "volumetric_strain_d16mm.png",
             "post_peak_displacement_d12mm.png", "post_peak_displacement_d16mm.png", *cracks]
    # one crack slice per (H/D, friction) done at the largest diameter, D 16
    modes = ["failure_mode_d16mm_hd1_mu0.png", "failure_mode_d16mm_hd1_mufixed.png",
             "failure_mode_d16mm_hd2_mu0.png"]
    for name in names + modes + ["aspect_ratio_corrections.csv", "size_effect_law.csv"]:
        assert (res / "report" / name).stat().st_size > 0, name
    assert sorted(p.name for p in report.figures) == sorted(names[1:])
    assert sorted(p.name for p in report.failure_modes) == modes
    # and where each of those runs failed along its height (cracks.failure_zone)
    assert sorted(report.failure_zones) == [(1.0, "0"), (1.0, "fixed"), (2.0, "0")]
    for zone in report.failure_zones.values():
        counted = zone.counts > 0
        np.testing.assert_allclose(zone.shares[counted].sum(axis=1), 1.0)
        assert 0.0 <= zone.end_share <= 1.0 and zone.end_slip_m >= 0.0
    page = (res / "report.md").read_text()
    assert "Where they failed (`cracks.failure_zone`)" in page
    for path in report.figures:  # every figure shown, with its caption
        assert f"](report/{path.name})" in page
        assert f"*{report.figures[path]}*" in page
    assert "| D [mm] |" in page
    assert not list(res.rglob(".*tmp*"))


def test_a_run_file_without_the_post_peak_slope_gets_it_from_its_curve(study, tmp_path):
    # files written before runs recorded the slope: the summary computes the
    # same number from the stored curve
    files = [p for p in sorted((study["results"] / "runs").glob("*.h5"))
             if "post_peak_slope_gpa" in h5py.File(p, "r").attrs]
    assert files
    old = tmp_path / "old.h5"
    shutil.copy(files[0], old)
    with h5py.File(old, "a") as f:
        slope = float(f.attrs["post_peak_slope_gpa"])
        del f.attrs["post_peak_slope_gpa"]
    assert slope < 0
    assert _row_from_file(old)["post_peak_slope_gpa"] == slope
    assert _row_from_file(files[0])["post_peak_slope_gpa"] == slope
    assert single_run_row(old)["post_peak_slope_gpa"].iat[0] == slope


def test_report_page_has_the_analyses(study, report):
    res, ids = study["results"], study["ids"]
    page = (res / "report.md").read_text()
    corrections = pd.read_csv(res / "report" / "aspect_ratio_corrections.csv",
                              dtype={"end_friction": str})
    # the groups with a done H/D 2 reference: D 12 (0, fixed) at 2; D 16 mu 0 at 1 and 2
    assert sorted(zip(corrections.diameter_mm, corrections.aspect_ratio,
                      corrections.end_friction)) == [(12, 2, "0"), (12, 2, "fixed"),
                                                     (16, 1, "0"), (16, 2, "0")]
    row = corrections[(corrections.diameter_mm == 16) & (corrections.aspect_ratio == 1)].iloc[0]
    groups = report.groups
    assert row.strength_ratio == pytest.approx(groups[
        (groups.diameter_mm == 16) & (groups.aspect_ratio == 1)
        & (groups.end_friction == "0")].strength_ratio_to_ar2.iloc[0], rel=1e-12)
    assert row.astm_c39_ratio == pytest.approx(1 / 0.87) and row.bs1881_ratio == 1.25
    assert "## Aspect-ratio correction factors" in page
    assert "](report/aspect_ratio_corrections.csv)" in page
    # two diameters: no size-effect law, and the page says why
    assert not report.size_fits and len(report.size_fit_notes) == 2
    assert pd.read_csv(res / "report" / "size_effect_law.csv").empty
    assert "μ = 0: 2 diameters" in page and "no size-effect law fitted" in page
    # the failure modes' table: a row per friction, a column per H/D at D 16
    assert "## Failure modes at D = 16 mm" in page
    assert f"run {ids[DONE[3]]}](report/failure_mode_d16mm_hd1_mufixed.png)" in page
    fixed_row = [line for line in page.splitlines() if line.startswith("| fixed ends |")]
    # (and the failure zones' table below it has the same cells)
    assert len(fixed_row) == 2 and all(r.endswith("| no done run |") for r in fixed_row)


def test_partial_results_say_what_is_missing(study, report):
    page = (study["results"] / "report.md").read_text()
    fid, mid = study["ids"][FAILED], study["ids"][MISSING]
    assert any(fid in t and "made up for the test" in t for t in report.notes)
    assert any(mid in t and "missing" in t for t in report.notes)
    assert fid in page and mid in page
    # D 16, fixed: its H/D = 2 reference is the missing run
    assert any("D 16 mm / fixed ends" in t for t in report.notes)


def test_table_equals_the_numbers_of_the_run_files(study, report):
    res, ids = study["results"], study["ids"]
    table = pd.read_csv(res / "report" / "summary_by_group.csv", dtype={"end_friction": str})
    assert len(table) == 7  # 5 groups with done runs, one only failed, one only missing
    attrs = {s: read_run(res / "runs" / f"{ids[s]}.h5")["attrs"] for s in DONE}
    for (d, a, f), specs in [((16, 1, "0"), [DONE[2], DONE[4]]), ((12, 2, "0"), [DONE[0]]),
                             ((12, 2, "fixed"), [DONE[1]]), ((16, 1, "fixed"), [DONE[3]]),
                             ((16, 2, "0"), [DONE[5]])]:
        row = table[(table.diameter_mm == d) & (table.aspect_ratio == a)
                    & (table.end_friction == f)].iloc[0]
        for m in ("peak_stress_mpa", "peak_strain", "modulus_gpa", "platen_modulus_gpa",
                  "poisson_ratio"):
            # an unmeasured figure is left out (at 5 transits the gauge in the
            # middle lags the ends: no gauge chord on these quick runs)
            values = np.array([attrs[s][m] for s in specs
                               if m not in attrs[s]["unmeasured"].split(",")])
            if not len(values):
                assert math.isnan(row[f"{m}_mean"]) and math.isnan(row[f"{m}_std"])
                continue
            assert row[f"{m}_mean"] == pytest.approx(values.mean(), rel=1e-12)
            if len(values) > 1:
                assert row[f"{m}_std"] == pytest.approx(values.std(ddof=1), rel=1e-12)
            else:
                assert math.isnan(row[f"{m}_std"])
        assert row.n_done == len(specs) and row.n_failed == 0
    fixed16 = table[(table.diameter_mm == 16) & (table.end_friction == "fixed")]
    assert list(fixed16.n_missing) == [0, 1] and list(fixed16.n_runs) == [1, 1]
    failed = table[(table.diameter_mm == 12) & (table.aspect_ratio == 1)].iloc[0]
    assert (failed.n_runs, failed.n_failed, failed.n_done) == (1, 1, 0)
    assert math.isnan(failed.peak_stress_mpa_mean)
    # correction factor: D 16, mu 0: mean of the two H/D 1 replicates over H/D 2
    ratio = table[(table.diameter_mm == 16) & (table.aspect_ratio == 1)
                  & (table.end_friction == "0")].strength_ratio_to_ar2.iloc[0]
    expected = np.mean([attrs[DONE[2]]["peak_stress_mpa"], attrs[DONE[4]]["peak_stress_mpa"]])
    assert ratio == pytest.approx(expected / attrs[DONE[5]]["peak_stress_mpa"], rel=1e-12)
    assert math.isnan(fixed16.strength_ratio_to_ar2.iloc[0])


@pytest.fixture(scope="module")
def drawn(study):
    rows = results_rows(study["results"])
    groups = group_summary(rows)
    curves, crack = load_runs(rows[rows.status == "done"], study["ids"][DONE[0]])
    return rows, groups, curves, crack, figures.Styles(groups)


def points(container):
    return len(container.lines[0].get_xdata())


def test_stress_strain_figures_show_replicates_thin_and_means_bold(drawn):
    rows, groups, curves, _, styles = drawn
    ax = figures.stress_strain_figure(rows, curves, 16.0, styles).axes[0]
    widths = sorted(line.get_linewidth() for line in ax.lines)
    # H/D 1 mu 0: two replicates and their mean; H/D 1 fixed and H/D 2 mu 0: one each
    assert len(ax.lines) == 5 and widths.count(max(widths)) == 3
    assert {line.get_linestyle() for line in ax.lines} == {"-", "--"}
    assert len({line.get_color() for line in ax.lines}) == 2
    assert "[‰]" in ax.get_xlabel() and "[MPa]" in ax.get_ylabel()
    assert ax.get_legend() is not None
    ax12 = figures.stress_strain_figure(rows, curves, 12.0, styles).axes[0]
    assert len(ax12.lines) == 2
    # a single run's bold line is its own curve
    run = rows[(rows.diameter_mm == 12) & (rows.end_friction == "fixed")].run_id.iloc[0]
    e, s = curves[run]
    line = [l for l in ax12.lines if l.get_linestyle() == "--"][0]
    assert np.interp(1e3 * e[-1] / 2, line.get_xdata(), line.get_ydata()) == pytest.approx(
        np.interp(e[-1] / 2, e, s), rel=1e-6)


def test_summary_figures_have_one_point_per_group(drawn):
    _, groups, _, _, styles = drawn
    ax = figures.peak_vs_aspect_figure(groups, styles).axes[0]
    # (friction, diameter): (0, 12), (fixed, 12), (0, 16) with two ratios, (fixed, 16)
    assert sorted(points(c) for c in ax.containers) == [1, 1, 1, 2]
    ax = figures.peak_vs_diameter_figure(groups, styles).axes[0]
    # (ratio, friction): (2, 0) over D 12 and 16; (2, fixed), (1, 0), (1, fixed)
    assert sorted(points(c) for c in ax.containers) == [1, 1, 1, 2]
    fig = figures.peak_strain_figure(groups, styles)
    assert [sum(points(c) for c in a.containers) for a in fig.axes] == [5, 5]
    ax = figures.normalised_strength_figure(groups, styles).axes[0]
    data = [line for line in ax.lines if line.get_marker() not in ("None", None, "")]
    assert sorted(len(line.get_xdata()) for line in data) == [1, 1, 2]
    at_two = [y for line in data for x, y in zip(line.get_xdata(), line.get_ydata()) if x == 2]
    assert at_two == pytest.approx([1.0, 1.0, 1.0])
    for fig in (figures.peak_vs_aspect_figure(groups, styles),
                figures.peak_vs_diameter_figure(groups, styles),
                figures.normalised_strength_figure(groups, styles),
                figures.peak_strain_figure(groups, styles)):
        for a in fig.axes:
            assert "[" in a.get_xlabel() and "[" in a.get_ylabel()
            assert a.get_legend() is not None


def test_crack_pattern_shows_every_broken_bond_by_mode(drawn):
    *_, crack, _ = drawn
    ax = figures.crack_pattern_figure(crack).axes[0]
    sets = [c for c in ax.collections if isinstance(c, PathCollection)]
    modes = crack["breaks"]["mode"]
    assert len(modes) > 0
    assert sorted(len(c.get_offsets()) for c in sets) == sorted(
        int((modes == m).sum()) for m in (1, 2) if (modes == m).any())
    assert "[mm]" in ax.get_xlabel() and "[mm]" in ax.get_ylabel()
    outline = ax.patches[0]
    assert outline.get_width() == pytest.approx(12.0, rel=0.02)  # the 12 mm cylinder
    assert outline.get_height() == pytest.approx(24.0, rel=0.05)


def test_report_command_prints_the_table_and_paths(study):
    res = study["results"]
    fixed = study["ids"][DONE[1]]
    out = CliRunner().invoke(main, ["report", str(res), "--run", fixed])
    assert out.exit_code == 0, out.output
    assert "peak stress [MPa]" in out.output and "report.md" in out.output
    for kind in ("crack_pattern", "crack_slice", "damage_map"):
        assert (res / "report" / f"{kind}_{fixed}.png").stat().st_size > 0
    bad = CliRunner().invoke(main, ["report", str(res), "--run", study["ids"][MISSING]])
    assert bad.exit_code == 2 and study["ids"][MISSING] in bad.output
    none = CliRunner().invoke(main, ["report", str(res / "nothing")])
    assert none.exit_code == 2 and "nothing" in none.output


def test_report_of_a_single_run_file(study):
    path = study["results"] / "runs" / f"{study['ids'][DONE[2]]}.h5"
    out = CliRunner().invoke(main, ["report", str(path)])
    assert out.exit_code == 0, out.output
    folder = path.with_name(f"{path.stem}_report")
    names = sorted(p.name for p in folder.iterdir())
    assert names == sorted(["report.md", "summary_by_group.csv", "stress_strain_d16mm.png",
                            "volumetric_strain_d16mm.png", f"crack_pattern_{path.stem}.png",
                            f"crack_slice_{path.stem}.png", f"damage_map_{path.stem}.png"])
    table = pd.read_csv(folder / "summary_by_group.csv")
    assert table.peak_stress_mpa_mean.iloc[0] == read_run(path)["attrs"]["peak_stress_mpa"]


def test_report_of_a_folder_with_nothing_run_yet(study, tmp_path):
    (tmp_path / "plan.json").write_text((study["results"] / "plan.json").read_text())
    rep = build_report(tmp_path)
    assert rep.page.stat().st_size > 0 and not rep.figures
    assert sum("missing" in t for t in rep.notes) == 8
    assert "no done run" in rep.page.read_text()


def test_export_vtk_writes_particles_and_broken_bonds(study, tmp_path):
    path = study["results"] / "runs" / f"{study['ids'][DONE[0]]}.h5"
    run = read_run(path)
    out = CliRunner().invoke(main, ["export-vtk", str(path), "--out", str(tmp_path / "vtk")])
    assert out.exit_code == 0, out.output
    p = meshio.read(tmp_path / "vtk" / "particles.vtu")
    n = run["attrs"]["n_particles"]
    assert p.points.shape == (n, 3) and p.cells_dict["vertex"].shape == (n, 1)
    np.testing.assert_allclose(p.points, run["particles"]["x_m"])
    np.testing.assert_allclose(p.point_data["displacement"],
                               run["particles"]["x_m"] - run["particles"]["x0_m"])
    assert set(p.point_data) == {"radius", "phase", "displacement", "damage"}
    b = meshio.read(tmp_path / "vtk" / "broken_bonds.vtu")
    k = len(run["breaks"]["mode"])
    lines = b.cells_dict["line"]
    assert lines.shape == (k, 2)
    ends = run["particles"]["broken_bond_ends"]
    np.testing.assert_allclose(b.points[lines], run["particles"]["x_m"][ends])
    np.testing.assert_array_equal(b.cell_data["mode"][0], run["breaks"]["mode"])
    np.testing.assert_array_equal(b.cell_data["step"][0], run["breaks"]["step"])
    missing = CliRunner().invoke(main, ["export-vtk", str(tmp_path / "no.h5"), "--out",
                                        str(tmp_path / "x")])
    assert missing.exit_code == 2 and "no.h5" in missing.output


def test_export_vtk_with_no_broken_bonds(study, tmp_path, monkeypatch):
    path = study["results"] / "runs" / f"{study['ids'][DONE[0]]}.h5"
    run = read_run(path)
    run["breaks"] = {k: v[:0] for k, v in run["breaks"].items()}
    run["particles"]["broken_bond_ends"] = run["particles"]["broken_bond_ends"][:0]
    monkeypatch.setattr("dem_size.report.vtk.read_run", lambda _: run)
    particles, bonds = export_vtk(path, tmp_path / "vtk")
    assert meshio.read(particles).points.shape == (run["attrs"]["n_particles"], 3)
    # meshio cannot read an empty grid back; the header says what is there
    assert 'NumberOfPoints="0" NumberOfCells="0"' in bonds.read_text()


def test_an_unreadable_run_file_is_named_not_fatal(study, tmp_path):
    import shutil
    res = tmp_path / "copy"
    shutil.copytree(study["results"], res, ignore=shutil.ignore_patterns("report*"))
    bad = study["ids"][DONE[5]]
    (res / "runs" / f"{bad}.h5").write_bytes(b"not hdf5")
    rep = build_report(res)
    assert any(bad in t for t in rep.notes)
    assert rep.page.stat().st_size > 0 and rep.crack_run == study["ids"][DONE[0]]


def test_crack_outline_of_a_file_without_particles():
    run = {"attrs": {"diameter_mm": 50.0, "height_mm": 100.0}, "particles": {},
           "breaks": {"position_m": np.array([[0.0, 0.0, 0.05]]), "mode": np.array([2])}}
    assert figures.specimen_outline(run) == (-0.025, 0.025, 0.0, 0.1)
    ax = figures.crack_pattern_figure(run).axes[0]
    assert [len(c.get_offsets()) for c in ax.collections] == [1]


def test_export_vtk_of_a_file_without_particles_is_refused(study, tmp_path, monkeypatch):
    path = study["results"] / "runs" / f"{study['ids'][DONE[0]]}.h5"
    run = dict(read_run(path), particles={})
    monkeypatch.setattr("dem_size.report.vtk.read_run", lambda _: run)
    out = CliRunner().invoke(main, ["export-vtk", str(path), "--out", str(tmp_path / "v")])
    assert out.exit_code == 2 and path.name in out.output and "particle" in out.output
    assert not (tmp_path / "v").exists()


def test_run_files_hold_the_bond_points_of_the_damage_map(study):
    run = read_run(study["results"] / "runs" / f"{study['ids'][DONE[0]]}.h5")
    p, b = run["particles"], run["breaks"]
    points = p["bond_x0_m"]
    assert points.shape == (run["attrs"]["n_bonds"], 3) and points.dtype == np.float32
    bond = b["bond"]
    assert len(bond) == len(b["mode"]) > 0 and len(np.unique(bond)) == len(bond)
    # a broken bond's point at creation: r_i / (r_i + r_j) along its particles' x0
    i, j = p["broken_bond_ends"].T
    rho = (p["radius_m"][i] / (p["radius_m"][i] + p["radius_m"][j]))[:, None]
    np.testing.assert_allclose(points[bond], p["x0_m"][i] + rho * (p["x0_m"][j] - p["x0_m"][i]),
                               atol=1e-7)
    # and where it broke, moved by no more than the particles have moved
    moved = np.abs(p["x_m"] - p["x0_m"]).max()
    assert np.abs(points[bond] - b["position_m"]).max() <= moved + 1e-7


def _split_study(study, root):
    """The study's folder as three sources: a folder with the D 12 runs (its own
    plan), a folder with the D 16, H/D 1 ones, and a summary CSV of the rest
    kept apart from its run files (as a results folder's summary.csv copied
    elsewhere): the same runs as the one folder."""
    res, ids = study["results"], study["ids"]
    plan = json.loads((res / "plan.json").read_text())
    table = pd.read_csv(res / "summary.csv", dtype={"run_id": str})
    parts = {"a": lambda e: e["diameter_mm"] == 12,
             "b": lambda e: e["diameter_mm"] == 16 and e["aspect_ratio"] == 1}
    for name, keep in parts.items():
        folder = root / name
        (folder / "runs").mkdir(parents=True)
        entries = [e for e in plan["runs"] if keep(e)]
        (folder / "plan.json").write_text(json.dumps({**plan, "runs": entries}))
        for e in entries:
            for f in (res / "runs").glob(f"{e['run_id']}.*"):
                shutil.copy(f, folder / "runs" / f.name)
    rest = {e["run_id"] for e in plan["runs"] if not any(k(e) for k in parts.values())}
    csv = root / "kept" / "summary.csv"
    csv.parent.mkdir()
    table[table.run_id.isin(rest)].to_csv(csv, index=False)
    assert {ids[DONE[5]], ids[MISSING]} == rest
    return [root / "a", root / "b", csv]


def test_several_sources_make_one_report(study, report, tmp_path):
    sources = _split_study(study, tmp_path)
    out = tmp_path / "all"
    rep = build_report(sources, out=out)
    # the same table as the one folder's, every measure and count
    one = pd.read_csv(study["results"] / "report" / "summary_by_group.csv")
    merged = pd.read_csv(out / "report" / "summary_by_group.csv")
    pd.testing.assert_frame_equal(merged, one)
    for name in ("aspect_ratio_corrections.csv", "size_effect_law.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(out / "report" / name),
                                      pd.read_csv(study["results"] / "report" / name))
    # D 16, H/D 2 lubricated is a summary row only: counted, and named, without a curve
    kept = study["ids"][DONE[5]]
    assert any("1 done run has no run file" in t and kept in t for t in rep.notes)
    assert not any("volumetric" in t for t in rep.notes)
    assert any(study["ids"][MISSING] in t and "missing" in t for t in rep.notes)
    # curves are drawn for the runs with files: D 16 H/D 1 and D 12; no failure
    # mode for the H/D 2 lubricated group at D 16 (no file)
    assert sorted(p.name for p in rep.failure_modes) == [
        "failure_mode_d16mm_hd1_mu0.png", "failure_mode_d16mm_hd1_mufixed.png"]
    assert (out / "report" / "stress_strain_d16mm.png").stat().st_size > 0
    page = (out / "report.md").read_text()
    assert page.startswith("# Study tiny") and "8 runs: 6 done, 1 failed, 1 missing." in page
    for path in rep.figures:
        assert f"](report/{path.name})" in page
    # a summary CSV inside a results folder finds its run files: curves for all
    inside = build_report([study["results"] / "summary.csv"], out=tmp_path / "inside",
                          title="  The tiny\n study ")
    assert (tmp_path / "inside" / "report.md").read_text().startswith("# The tiny study\n")
    assert not any("no run file" in t for t in inside.notes)
    assert len(inside.failure_modes) == 3


def test_a_run_done_in_two_sources_keeps_the_row_with_its_file(study, tmp_path):
    res, rid = study["results"], study["ids"][DONE[0]]
    table = pd.read_csv(res / "summary.csv", dtype={"run_id": str})
    table.loc[table.run_id == rid, "peak_stress_mpa"] += 1.0  # another machine's digits
    csv = tmp_path / "other.csv"
    table.to_csv(csv, index=False)
    rows, notes = merged_rows([csv, res])
    note = [t for t in notes if rid in t and "sources" in t]
    assert len(notes) == 1 and len(note) == 1 and f"the row of {res} is used" in note[0]
    assert len(rows) == 8 and rows.run_id.is_unique
    row = rows[rows.run_id == rid].iloc[0]
    assert row.path == str(res / "runs" / f"{rid}.h5")
    assert row.peak_stress_mpa == read_run(row.path)["attrs"]["peak_stress_mpa"]
    # the other runs: the CSV's rows come first, and are kept (the same numbers)
    assert list(rows.run_id) == list(table.run_id)
    # the other order: the folder's row still wins, named the same way
    rows2, notes2 = merged_rows([res, csv])
    assert len(notes2) == 1 and f"the row of {res} is used" in notes2[0]
    assert rows2[rows2.run_id == rid].iloc[0].path == row.path
    # between two rows with files, the first source's; done beats failed beats missing
    copy = tmp_path / "copy"
    shutil.copytree(res, copy, ignore=shutil.ignore_patterns("report*"))
    first, _ = merged_rows([copy, res])
    assert first[first.run_id == rid].iloc[0].path == str(copy / "runs" / f"{rid}.h5")
    fid, mid = study["ids"][FAILED], study["ids"][MISSING]
    ranked = table.copy()
    ranked.loc[ranked.run_id == fid, "status"] = "missing"  # a missing row of the failed run
    ranked.loc[ranked.run_id == mid, "status"] = "failed"   # and a failed one of the missing
    ranked.loc[ranked.run_id == mid, "error"] = "made up: failed elsewhere"
    other = tmp_path / "ranked.csv"
    ranked.to_csv(other, index=False)
    rows3, _ = merged_rows([other, res])
    status = dict(zip(rows3.run_id, rows3.status))
    assert status[fid] == "failed" and status[mid] == "failed"
    assert rows3[rows3.run_id == mid].iloc[0].error == "made up: failed elsewhere"
    assert str(rows3.seed.dtype) == "Int64"


def test_bad_report_sources_are_named(study, tmp_path):
    res = study["results"]
    no_cols = tmp_path / "no_cols.csv"
    no_cols.write_text("run_id,status\nabc,done\n")
    bad_status = tmp_path / "bad_status.csv"
    table = pd.read_csv(res / "summary.csv", dtype={"run_id": str})
    table.to_csv(tmp_path / "clean.csv", index=False)
    table.loc[0, "status"] = "finished"
    table.to_csv(bad_status, index=False)
    garbage = tmp_path / "garbage.csv"
    garbage.write_bytes(b"\x00\x01\x02 \"unclosed\n")
    header = tmp_path / "header.csv"
    header.write_text((res / "summary.csv").read_text().splitlines()[0] + "\n")
    no_id = tmp_path / "no_id.csv"
    blank = table.copy()
    blank.loc[2, "run_id"] = None
    blank.to_csv(no_id, index=False)
    kept = tmp_path / "kept.csv"  # no run files beside it
    shutil.copy(res / "summary.csv", kept)
    cases = [([str(no_cols), "--out", str(tmp_path / "o")],
              ["no_cols.csv", "'diameter_mm'", "'peak_stress_mpa'"]),
             ([str(bad_status), "--out", str(tmp_path / "o")], ["bad_status.csv", "finished"]),
             ([str(garbage), "--out", str(tmp_path / "o")], ["garbage.csv"]),
             ([str(res), str(res / "summary.csv")], ["--out"]),
             ([str(res / "summary.csv")], ["--out", "summary CSV"]),
             ([str(res), str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")],
              ["nowhere", "no such results folder, summary CSV or run file"]),
             ([str(tmp_path / "typo.csv")], ["typo.csv", "no such"]),
             ([str(res), "--title", "  "], ["--title is empty"]),
             ([str(header), "--out", str(tmp_path / "o")], ["header.csv", "no runs"]),
             ([str(no_id), "--out", str(tmp_path / "o")], ["no_id.csv", "line 4", "run_id"]),
             ([str(kept), "--out", str(tmp_path / "o"), "--run", study["ids"][DONE[0]]],
              [study["ids"][DONE[0]], "only by a summary row"])]
    for args, words in cases:
        out = CliRunner().invoke(main, ["report", *args])
        assert out.exit_code == 2, (args, out.output)
        for w in words:
            assert w in out.output, (w, out.output)
        assert "Traceback" not in out.output
    assert not (tmp_path / "o" / "report.md").exists()


def test_a_summary_kept_apart_and_a_run_file_moved(study, tmp_path):
    res = study["results"]
    kept = tmp_path / "kept.csv"
    shutil.copy(res / "summary.csv", kept)
    rep = build_report(kept, out=tmp_path / "apart")
    assert any("no done run has a run file among the sources" in t for t in rep.notes)
    assert any("6 done runs have no run file" in t for t in rep.notes)
    assert not rep.failure_modes and not any("stress_strain" in p.name for p in rep.figures)
    assert (tmp_path / "apart" / "report" / "aspect_ratio_corrections.csv").stat().st_size > 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "apart" / "report" /
                                              "summary_by_group.csv"),
                                  pd.read_csv(res / "report" / "summary_by_group.csv"))
    one = res / "runs" / f"{study['ids'][DONE[2]]}.h5"
    moved = build_report(one, out=tmp_path / "one")
    assert (tmp_path / "one" / "report.md").read_text().startswith(f"# Run {one.name}")
    assert moved.corrections is None and not moved.failure_modes
