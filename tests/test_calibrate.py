"""Calibration: a few runs fit the modulus and the peak stress, the file written
reproduces the last run exactly, and bad targets are refused."""

from __future__ import annotations

import pytest

from dem_size.config import load_material
from dem_size.experiment.calibrate import (FIRST_DUCTILITY_SLOPE, MODULUS_KEYS, STRENGTH_KEYS,
                                           Targets, _next_beta, calibrate, scaled_material,
                                           write_calibrated)
from dem_size.experiment.compression import Loading, run_compression
from dem_size.specimen.cache import cached_packing

# a small grading, and bonds whose moments count in full (a brittle material):
# on 584 particles the default, ductile one hardens up to the strain limit
# Without the surface compensation: on this 20 x 20 mm cylinder the mantle's
# layer is about half the section, and compensated, its chord modulus depends on
# the bond strengths too (at 20 transits, the moduli raised by 15-16 % and the
# strengths lowered by 10 % gave +4 % modulus, lowered by 15 % gave +14 %; measured
# 2026-12-21), so the calibration's steps do not converge in 6 runs; the algorithm
# is tested where modulus and strength answer their own keys.
SMALL = {"grading.aggregate_diameters_mm": [3, 5], "grading.mortar_diameters_mm": [1.6, 2.4],
         "bonds.mm.moment_factor": 1.0, "bonds.itz.moment_factor": 1.0,
         "bonds.surface_compensation": 0}
D = 0.02


@pytest.fixture(scope="module")
def specimen(tmp_path_factory):
    base = load_material(None, SMALL)
    packing, _ = cached_packing(D, D, base.grading(), 0, tmp_path_factory.mktemp("cache"),
                                threads=1)
    first = run_compression(packing, base.model_parameters(), Loading(transits_to_peak=20),
                            threads=1, diameter=D).attrs
    return base, packing, first


def test_scaled_material_scales_the_named_keys_only():
    base = load_material(None)
    m = scaled_material(base, 2.0, 0.5, None)
    for k in MODULUS_KEYS:
        group, *rest = k.split(".")
        node_b, node_m = base.data[group], m.data[group]
        for part in rest:
            node_b, node_m = node_b[part], node_m[part]
        assert node_m == float(f"{2.0 * node_b:.4g}")  # each value to 4 figures
    assert m.data["bonds"]["mm"]["tensile_strength_mpa"] == float(
        f"{0.5 * base.data['bonds']['mm']['tensile_strength_mpa']:.4g}")
    assert m.data["bonds"]["mm"]["softening_ratio"] == base.data["bonds"]["mm"]["softening_ratio"]
    assert m.data["bonds"]["mm"]["friction_angle_deg"] == base.data["bonds"]["mm"][
        "friction_angle_deg"]
    assert len(STRENGTH_KEYS) == 4
    assert m.data["bonds"]["mm"]["moment_factor"] == base.data["bonds"]["mm"]["moment_factor"]
    m = scaled_material(base, 1.0, 1.0, 0.25)
    assert m.data["bonds"]["mm"]["moment_factor"] == m.data["bonds"]["itz"]["moment_factor"] == 0.25


def test_moment_factor_steps_by_the_secant_and_stays_in_range():
    notes, history = [], []
    # first step: the prior slope; r = 1.4 at beta 0.5, target 1.6: beta 0.5 + 0.2 / -0.5
    beta = _next_beta(history, 0.5, 1.4, 1.6, notes, 1)
    assert FIRST_DUCTILITY_SLOPE == -0.5 and beta == pytest.approx(0.1)
    # second: the secant through (0.5, 1.4) and (0.1, 1.5) has slope -0.25
    beta = _next_beta(history, beta, 1.5, 1.6, notes, 2)
    assert beta == 0.0  # 0.1 + 0.1 / -0.25 = -0.3, kept at 0
    assert not notes
    # at beta 0 and still not ductile enough: out of reach, said once
    for run in (3, 4):
        assert _next_beta(history, 0.0, 1.55, 1.6, notes, run) == 0.0
    assert len(notes) == 1 and "out of the moment factor's reach" in notes[0]
    # a secant of the wrong sign (scatter) falls back to the prior slope
    h = [(0.2, 1.5)]
    assert _next_beta(h, 0.4, 1.6, 1.5, [], 1) == pytest.approx(0.4 + 0.1 / 0.5)


def test_calibration_reaches_modulus_and_strength_and_the_file_reproduces_it(specimen, tmp_path):
    base, packing, first = specimen
    targets = Targets(peak_stress_mpa=0.85 * first["peak_stress_mpa"],
                      modulus_gpa=1.15 * first["modulus_gpa"])
    result = calibrate(base, targets, packing, D, 0.2, transits_to_peak=20, max_runs=6,
                       threads=1)
    assert result.converged and 2 <= len(result.runs) <= 6
    best = result.runs[result.best]
    assert best.peak_stress_mpa == pytest.approx(targets.peak_stress_mpa, rel=0.02)
    assert best.modulus_gpa == pytest.approx(targets.modulus_gpa, rel=0.05)
    assert result.runs[0].peak_stress_mpa == first["peak_stress_mpa"]  # run 1 is the start

    path = write_calibrated(tmp_path / "cal.yaml", base, result, targets, "a test cylinder")
    text = path.read_text()
    assert text.startswith("# Calibrated by `dem-size calibrate`")
    assert "# placed first up to their share" in text  # the start's comments are kept
    again = load_material(path)
    out = run_compression(packing, again.model_parameters(), Loading(transits_to_peak=20),
                          threads=1, diameter=D).attrs
    assert out["peak_stress_mpa"] == best.peak_stress_mpa  # bit for bit
    assert out["modulus_gpa"] == best.modulus_gpa


def test_an_impossible_peak_strain_target_is_refused(specimen):
    base, packing, _ = specimen
    with pytest.raises(ValueError, match="peak strain must exceed"):
        calibrate(base, Targets(40.0, 30.0, peak_strain=0.001), packing, D, 0.2)


def test_cli_refuses_bad_targets(tmp_path):
    from click.testing import CliRunner

    from dem_size.cli import main

    result = CliRunner().invoke(main, ["calibrate", "--target-peak-stress-mpa", "-40",
                                       "--target-modulus-gpa", "30", "--out",
                                       str(tmp_path / "c.yaml")])
    assert result.exit_code == 2 and "--target-peak-stress-mpa must be > 0" in result.output
    assert not (tmp_path / "c.yaml").exists()


def test_the_peak_strain_is_read_on_the_gauge_unless_the_platens_are_asked(specimen):
    base, packing, first = specimen
    # the two readings differ on this specimen, so the test can tell them apart
    assert first["peak_gauge_strain"] != first["peak_strain"]
    for on, key in (("gauge", "peak_gauge_strain"), ("platens", "peak_strain")):
        targets = Targets(first["peak_stress_mpa"], first["modulus_gpa"],
                          peak_strain=1.5 * first[key], peak_strain_on=on)
        result = calibrate(base, targets, packing, D, 0.2, transits_to_peak=20, max_runs=1,
                           threads=1)
        assert result.runs[0].peak_strain == first[key]
        assert not result.converged  # 1.5 times the strain is 50 % off
    assert Targets(40.0, 30.0).peak_strain_on == "gauge"
    with pytest.raises(ValueError, match="peak_strain_on must be one of gauge, platens"):
        Targets(40.0, 30.0, peak_strain_on="middle")


def test_cli_offers_the_strain_sources_calibrate_knows():
    import click

    from dem_size.cli import calibrate as command
    from dem_size.experiment.calibrate import STRAIN_SOURCES

    option = next(p for p in command.params if p.name == "peak_strain_on")
    assert isinstance(option.type, click.Choice)
    assert list(option.type.choices) == list(STRAIN_SOURCES) and option.default == "gauge"
