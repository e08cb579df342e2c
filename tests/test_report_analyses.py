"""The analyses of the report (report/analyses.py) on synthetic numbers worked
out by hand: the correction factors beside ASTM C39 and BS 1881-120, the
size-effect law fit, the post-peak displacement, and their figures."""

import math

import numpy as np
import pandas as pd
import pytest

from dem_size.report import analyses, figures
from dem_size.report.table import group_summary


def rows_of(points):
    """Done rows of (diameter_mm, aspect_ratio, end_friction, peak_stress_mpa)."""
    out = []
    for i, (d, a, mu, f) in enumerate(points):
        out.append({"run_id": f"r{i}", "diameter_mm": float(d), "aspect_ratio": float(a),
                    "height_mm": float(a * d), "end_friction": mu, "seed": i,
                    "status": "done", "peak_stress_mpa": float(f), "peak_strain": 0.002,
                    "modulus_gpa": 30.0, "platen_modulus_gpa": 25.0, "poisson_ratio": 0.2,
                    "post_peak_slope_gpa": -10.0})
    return pd.DataFrame(out)


def test_standards_ratios_by_hand():
    # ASTM C39: 1 / factor; 1.1 lies 0.4 of the way from 1.00 (0.87) to 1.25 (0.93)
    assert analyses.astm_c39_ratio(1.0) == pytest.approx(1 / 0.87)
    assert analyses.astm_c39_ratio(1.5) == pytest.approx(1.0416667, rel=1e-6)
    assert analyses.astm_c39_ratio(1.75) == pytest.approx(1 / 0.98)
    assert analyses.astm_c39_ratio(1.1) == pytest.approx(1 / 0.894)
    assert analyses.astm_c39_ratio(2.0) == 1.0 and analyses.astm_c39_ratio(2.5) == 1.0
    assert math.isnan(analyses.astm_c39_ratio(0.5))
    # BS 1881-120: (1.5 + 1/lambda) / 2
    assert analyses.bs1881_ratio(1.0) == pytest.approx(1.25)
    assert analyses.bs1881_ratio(1.5) == pytest.approx(1.0833333, rel=1e-6)
    assert analyses.bs1881_ratio(2.0) == pytest.approx(1.0)
    assert analyses.bs1881_ratio(2.5) == pytest.approx(0.95)


def test_correction_table_of_a_synthetic_study():
    rows = rows_of([(50, 2, "0.2", 40), (50, 2, "0.2", 42), (50, 2, "0.2", 44),
                    (50, 1, "0.2", 48), (50, 1, "0.2", 51), (50, 1, "0.2", 54),
                    (50, 2.5, "0.2", 38),                 # one replicate: no spread
                    (50, 1, "0.02", 30), (50, 1, "0.02", 31)])  # no H/D 2 reference
    table = analyses.correction_table(group_summary(rows))
    assert list(table.columns) == list(analyses.CORRECTION_COLUMNS)
    assert list(table.aspect_ratio) == [1.0, 2.0, 2.5]  # the 0.02 group has no reference
    one = table.iloc[0]
    # 51 / 42, spread 51/42 sqrt((3/51)^2 + (2/42)^2)
    assert one.strength_ratio == pytest.approx(1.2142857, rel=1e-6)
    assert one.strength_ratio_std == pytest.approx(0.0918997, rel=1e-5)
    assert (one.n_done, one.n_done_ar2) == (3, 3)
    assert one.astm_c39_ratio == pytest.approx(1.1494253, rel=1e-6)
    assert one.bs1881_ratio == pytest.approx(1.25)
    assert table.iloc[1].strength_ratio == 1.0 and table.iloc[1].strength_ratio_std == 0.0
    assert table.iloc[2].strength_ratio == pytest.approx(38 / 42)
    assert math.isnan(table.iloc[2].strength_ratio_std)
    text = analyses.correction_markdown(table)
    assert "| 1 | 1.214 ± 0.092 | 1.149 | 1.250 |" in text
    assert "| 2.5 | 0.905 | 1.000 | 0.950 |" in text
    assert "μ = 0.2, D 50 mm" in text.splitlines()[0]


def test_size_law_recovers_exact_parameters():
    d = np.repeat([50.0, 75.0, 100.0, 150.0], 2)
    f = 30.0 * np.sqrt(1.0 + 40.0 / d)
    assert f[0] == pytest.approx(40.2492, rel=1e-5)  # 30 sqrt(1.8)
    fit = analyses.fit_size_law(d, f, "0.2")
    assert fit.meaningful and not fit.message
    assert fit.f_inf_mpa == pytest.approx(30.0, rel=1e-9)
    assert fit.d_b_mm == pytest.approx(40.0, rel=1e-9)
    assert fit.f_inf_std_mpa < 1e-6 and fit.d_b_std_mm < 1e-6 and fit.rms_mpa < 1e-9
    assert fit.n_points == 8 and fit.diameters_mm == (50.0, 75.0, 100.0, 150.0)
    assert fit.stress_mpa(100.0) == pytest.approx(30.0 * math.sqrt(1.4))


def test_size_law_uncertainty_matches_the_scatter_of_refits():
    # the covariance's standard deviations against those of many noisy refits
    rng = np.random.default_rng(7)
    d = np.repeat([50.0, 75.0, 100.0, 150.0], 3)
    exact = 30.0 * np.sqrt(1.0 + 40.0 / d)
    fits = [analyses.fit_size_law(d, exact + rng.normal(0, 0.3, d.size)) for _ in range(300)]
    f_inf = np.array([x.f_inf_mpa for x in fits])
    d_b = np.array([x.d_b_mm for x in fits])
    assert f_inf.mean() == pytest.approx(30.0, abs=0.2)
    assert np.mean([x.f_inf_std_mpa for x in fits]) == pytest.approx(f_inf.std(), rel=0.25)
    assert np.mean([x.d_b_std_mm for x in fits]) == pytest.approx(d_b.std(), rel=0.25)


def test_size_law_refuses_a_strength_rising_with_the_diameter():
    d = np.array([30.0, 45.0, 60.0])
    fit = analyses.fit_size_law(d, 40.0 * np.sqrt(1.0 - 10.0 / d), "0.02")
    assert not fit.meaningful and fit.d_b_mm == pytest.approx(-10.0, rel=1e-6)
    assert "rises with the diameter" in fit.message


def test_size_law_refuses_a_strength_falling_faster_than_it_allows():
    # f^2 = -100 + 1e5 / D: f_inf^2 would be -100
    d = np.array([50.0, 75.0, 100.0])
    fit = analyses.fit_size_law(d, np.sqrt(-100.0 + 1e5 / d), "0.2")
    assert not fit.meaningful and math.isnan(fit.f_inf_mpa) and "faster" in fit.message


def test_size_law_table():
    d = np.array([50.0, 75.0, 100.0])
    fits = [analyses.fit_size_law(d, 30.0 * np.sqrt(1.0 + 40.0 / d), "0.2"),
            analyses.fit_size_law(d, 40.0 * np.sqrt(1.0 - 10.0 / d), "0.02")]
    table = analyses.size_law_table(fits)
    assert list(table.columns) == list(analyses.SIZE_LAW_COLUMNS)
    assert list(table.end_friction) == ["0.2", "0.02"] and list(table.meaningful) == [True, False]
    assert table.d_b_mm.iat[0] == pytest.approx(40.0) and table.diameters_mm.iat[0] == "50;75;100"
    assert analyses.size_law_table([]).empty


def test_size_law_is_skipped_with_two_diameters():
    with pytest.raises(ValueError, match="3 diameters"):
        analyses.fit_size_law([50, 50, 100], [40, 41, 38])
    rows = rows_of([(50, 2, "0.2", 40), (100, 2, "0.2", 38), (100, 1, "0.2", 44),
                    (50, 2, "0.02", 33), (75, 2, "0.02", 32), (100, 2, "0.02", 31.5),
                    (150, 1, "0.02", 30)])  # H/D 1 does not count
    fits, skipped = analyses.size_law_fits(rows)
    assert [x.end_friction for x in fits] == ["0.02"] and fits[0].n_points == 3
    assert len(skipped) == 1 and "μ = 0.2: 2 diameters" in skipped[0]


def test_post_peak_displacement_by_hand():
    strain = np.array([0.0, 0.001, 0.002, 0.003, 0.004])
    stress = np.array([0.0, 20.0, 30.0, 24.0, 12.0])
    u, s = analyses.post_peak_displacement(strain, stress, 0.1)
    np.testing.assert_allclose(u, [0.0, 1e-4, 2e-4])  # (0.003 - 0.002) x 0.1 m = 0.1 mm
    np.testing.assert_array_equal(s, [30.0, 24.0, 12.0])
    # a plateau: from the first largest sample
    u, s = analyses.post_peak_displacement([0, 1e-3, 2e-3, 3e-3], [0, 5, 5, 1], 0.05)
    np.testing.assert_allclose(u, [0.0, 5e-5, 1e-4])


def test_post_peak_figure_one_panel_per_friction_and_the_mean():
    rows = rows_of([(50, 1, "0.02", 30), (50, 1, "0.02", 30), (50, 2, "0.02", 30),
                    (50, 2, "0.2", 30), (75, 2, "0.2", 30)])
    strain = np.array([0.0, 0.002, 0.003, 0.004])
    curves = {"r0": (strain, np.array([0.0, 30.0, 20.0, 10.0])),
              "r1": (strain, np.array([0.0, 30.0, 26.0, 14.0])),
              "r2": (strain, np.array([0.0, 30.0, 15.0, 5.0])),
              "r3": (strain, np.array([0.0, 30.0, 15.0, 5.0])),
              "r4": (strain, np.array([0.0, 30.0, 15.0, 5.0]))}
    heights = {f"r{i}": 1e-3 * h for i, h in enumerate(rows.height_mm)}
    fig = figures.post_peak_displacement_figure(rows, curves, heights, 50.0,
                                                figures.Styles(group_summary(rows)))
    left, right = fig.axes
    assert "0.02" in left.get_title() and "0.2" in right.get_title()
    assert "[mm]" in left.get_xlabel() and "[MPa]" in left.get_ylabel()
    # H/D 1: two replicates and their mean; H/D 2: one run
    assert len(left.lines) == 4 and len(right.lines) == 1
    mean = max((l for l in left.lines if l.get_color() == left.lines[0].get_color()),
               key=lambda l: l.get_linewidth())
    # H = 50 mm: 1e-3 strain past the peak is 0.05 mm (stresses 20 and 26): at
    # 0.025 mm the mean is (25 + 28) / 2, at the end, 0.1 mm, (10 + 14) / 2
    assert np.interp(0.025, mean.get_xdata(), mean.get_ydata()) == pytest.approx(26.5)
    assert mean.get_xdata()[-1] == pytest.approx(0.1)
    assert mean.get_ydata()[-1] == pytest.approx(12.0)
    h2 = right.lines[0]
    np.testing.assert_allclose(h2.get_xdata(), [0.0, 0.1, 0.2])  # H = 100 mm


def test_the_size_law_is_drawn_on_the_diameter_figure():
    d = [50.0, 75.0, 100.0]
    rows = rows_of([(x, 2, "0.2", 30.0 * math.sqrt(1 + 40 / x)) for x in d]
                   + [(x, 2, "0.02", 40.0 * math.sqrt(1 - 10 / x)) for x in d])
    groups = group_summary(rows)
    fits, _ = analyses.size_law_fits(rows)
    styles = figures.Styles(groups)
    plain = figures.peak_vs_diameter_figure(groups, styles).axes[0]
    fitted = figures.peak_vs_diameter_figure(groups, styles, fits).axes[0]
    extra = fitted.lines[len(plain.lines):]
    assert len(extra) == 1  # the rising 0.02 data get no curve
    assert extra[0].get_linestyle() == styles.linestyle["0.2"]
    x, y = extra[0].get_xdata(), extra[0].get_ydata()
    assert (x[0], x[-1]) == (50.0, 100.0)
    assert y[-1] == pytest.approx(30.0 * math.sqrt(1.4))
    labels = [t.get_text() for t in fitted.get_legend().get_texts()]
    assert "Bažant fit, μ = 0.2" in labels


def synthetic_run(peak_mpa, diameter_mm, seed, n=41):
    """A run file's content (no DEM): a curve rising linearly to ``peak_mpa`` at
    strain 2e-3 and falling to half of it at 4e-3, H/D 2, end friction 0.2."""
    from dem_size.experiment.protocol import TestResult

    e = np.linspace(0.0, 4e-3, n)
    s = np.where(e <= 2e-3, peak_mpa * e / 2e-3, peak_mpa * (1.0 - 250.0 * (e - 2e-3)))
    curve = {"step": np.arange(n, dtype=np.int64) * 10, "strain": e, "stress_mpa": s,
             "top_force_n": s * 1e3, "bottom_force_n": s * 1e3,
             "broken_bonds": np.zeros((n, 4), dtype=np.int64), "kinetic_energy_j": 0 * e}
    breaks = {"step": np.zeros(0, np.int64), "position_m": np.zeros((0, 3)),
              "family": np.zeros(0, np.int8), "mode": np.zeros(0, np.int8)}
    d = float(diameter_mm)
    attrs = {"peak_stress_mpa": float(peak_mpa), "peak_strain": 2e-3, "modulus_gpa": 20.0,
             "n_particles": 100, "n_bonds": 500, "steps": 400, "wall_s": 1.0,
             "diameter_mm": d, "height_mm": 2 * d, "nominal_diameter_mm": d,
             "nominal_height_mm": 2 * d, "aspect_ratio": 2.0, "end_friction": 0.2,
             "run_id": f"d{d:g}s{seed}"}
    return TestResult(curve, breaks, attrs)


def test_report_of_three_diameters_fits_and_draws_the_law(tmp_path):
    import yaml

    from dem_size.report import build_report
    from dem_size.store.runfile import write_run

    results = tmp_path / "results"
    (results / "runs").mkdir(parents=True)
    config = yaml.safe_dump({"material": {"grading": {"aggregate_diameters_mm": [4, 8],
                                                      "mortar_diameters_mm": [1, 2]}}})
    for d in (30.0, 45.0, 60.0):
        for seed in (0, 1):
            write_run(results / "runs" / f"d{d:g}s{seed}.h5",
                      synthetic_run(30.0 * math.sqrt(1.0 + 40.0 / d), d, seed), config, seed)
    rep = build_report(results)
    assert [x.end_friction for x in rep.size_fits] == ["0.2"]
    fit = rep.size_fits[0]
    assert fit.meaningful and fit.n_points == 6
    assert (fit.f_inf_mpa, fit.d_b_mm) == (pytest.approx(30.0), pytest.approx(40.0))
    law = pd.read_csv(results / "report" / "size_effect_law.csv", dtype={"end_friction": str})
    assert law.d_b_mm.iat[0] == pytest.approx(40.0) and law.diameters_mm.iat[0] == "30;45;60"
    page = rep.page.read_text()
    assert "| μ = 0.2 | 30 ± " in page and "fitted, drawn on peak_stress_vs_diameter.png" in page
    # the failure modes: the run of the lowest seed at the largest diameter
    assert [v for v in rep.failure_modes.values()] == [(2.0, "0.2", "d60s0")]
    assert "## Failure modes at D = 60 mm" in page
    assert "](report/failure_mode_d60mm_hd2_mu0.2.png)" in page
    names = {p.name for p in rep.figures}
    assert {f"post_peak_displacement_d{d}mm.png" for d in (30, 45, 60)} <= names
    # every H/D 2 group is its own reference
    corrections = pd.read_csv(results / "report" / "aspect_ratio_corrections.csv")
    assert list(corrections.strength_ratio) == [1.0, 1.0, 1.0]


def test_a_table_without_the_gauge_peak_strain_groups_with_it_left_empty():
    # a summary.csv written before peak_gauge_strain was a column (rows_of has none)
    table = group_summary(rows_of([(50, 2.0, 0.2, 40.0), (50, 2.0, 0.2, 42.0)]))
    assert table["peak_stress_mpa_mean"].iat[0] == pytest.approx(41.0)
    assert table["peak_strain_mean"].iat[0] == pytest.approx(0.002)
    assert math.isnan(table["peak_gauge_strain_mean"].iat[0])


def test_failure_modes_of_a_study_with_cast_and_cored_runs_are_the_cast_ones(tmp_path):
    import yaml

    from dem_size.report import build_report
    from dem_size.store.runfile import write_run

    config = yaml.safe_dump({"material": {"grading": {"aggregate_diameters_mm": [4, 8],
                                                      "mortar_diameters_mm": [1, 2]}}})
    both, cored = tmp_path / "both", tmp_path / "cored"
    for folder in (both, cored):
        (folder / "runs").mkdir(parents=True)
    run = synthetic_run(40.0, 60.0, 0)
    run.attrs.update(run_id="k60s0", preparation="cored")  # the lowest seed, but cored
    write_run(both / "runs" / "k60s0.h5", run, config, 0)
    write_run(cored / "runs" / "k60s0.h5", run, config, 0)
    write_run(both / "runs" / "d60s1.h5", synthetic_run(41.0, 60.0, 1), config, 1)
    rep = build_report(both)
    assert [v for v in rep.failure_modes.values()] == [(2.0, "0.2", "d60s1")]
    assert rep.failure_preparation == "cast"
    page = rep.page.read_text()
    assert "## Failure modes at D = 60 mm\n" in page and "of the cast runs" in page
    alone = build_report(cored)
    assert [v for v in alone.failure_modes.values()] == [(2.0, "0.2", "k60s0")]
    assert "## Failure modes at D = 60 mm (cored)" in alone.page.read_text()


def test_cast_and_cored_groups_are_separate_lines_in_the_figures():
    rows = rows_of([(50, 2, "0.2", 41.0), (75, 2, "0.2", 41.5), (50, 2, "0.2", 40.0),
                    (75, 2, "0.2", 40.5)])
    rows["preparation"] = ["cast", "cast", "cored", "cored"]
    groups = group_summary(rows)
    fig = figures.peak_vs_diameter_figure(groups, figures.Styles(groups))
    ax = fig.axes[0]
    lines = [ln for ln in ax.get_lines()  # the data lines (error-bar caps have no line)
             if len(ln.get_xdata()) > 1 and ln.get_linestyle() not in ("None", "none", "")]
    # one line per preparation, each through its own two means (not a zigzag of four)
    assert sorted(tuple(ln.get_ydata()) for ln in lines) == [(40.0, 40.5), (41.0, 41.5)]
    hollow = [ln for ln in lines if ln.get_markerfacecolor() in ("white", (1.0, 1.0, 1.0, 1.0))]
    assert [tuple(ln.get_ydata()) for ln in hollow] == [(40.0, 40.5)]
    assert {t.get_text() for t in ax.get_legend().get_texts()} >= {"cast", "cored"}
    # one preparation: no preparation entries
    cast = group_summary(rows[rows.preparation == "cast"])
    ax1 = figures.peak_vs_diameter_figure(cast, figures.Styles(cast)).axes[0]
    assert not {"cast", "cored"} & {t.get_text() for t in ax1.get_legend().get_texts()}
