"""scripts/platen_pressure.py: the platen contacts' normal forces summed in
bands of depth below the mantle, on particles placed by hand, so that every
band's force and the deficit depth are hand numbers."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import platen_pressure as pp  # noqa: E402
from dem_size.report import cracks  # noqa: E402


def test_band_edges_run_from_the_axis_to_the_mantle():
    # mantle 25 mm: depths 0, 2.5, 5, 10, 20 mm are radii 25, 22.5, 20, 15, 5 mm
    np.testing.assert_allclose(pp.band_edges(0.025), [0.0, 0.005, 0.015, 0.020, 0.0225, 0.025])
    # a mantle of 8 mm keeps the depths above it only
    np.testing.assert_allclose(pp.band_edges(0.008), [0.0, 0.003, 0.0055, 0.008])


def test_mantle_is_the_outermost_sphere_surface():
    x0 = np.array([[0.0, 0.0, 0.0], [0.003, 0.004, 0.01], [-0.001, 0.0, 0.0]])
    assert cracks.specimen_mantle(x0, np.array([0.001, 0.002, 0.003])) == pytest.approx(0.007)


def test_band_forces_are_pi_r_e_times_the_overlap_of_each_platen():
    edges = np.array([0.0, 0.01, 0.02])
    r = np.full(4, 1e-3)
    e = np.array([2e10, 5e10, 2e10, 2e10])
    # bottom platen at z = 0: particles 0 (rho 5 mm) and 1 (rho 15 mm) overlap it by
    # 1 um and 2 um, particle 2 (rho 15 mm) just touches nothing (its surface 1 um
    # above), particle 3 sits at the top platen (z = 0.05), overlapping it by 3 um
    x = np.array([[0.005, 0.0, 1e-3 - 1e-6], [0.0, 0.015, 1e-3 - 2e-6],
                  [0.015, 0.0, 1e-3 + 1e-6], [0.0, -0.005, 0.05 - 1e-3 + 3e-6]])
    bottom = pp.platen_band_forces(x, r, e, 1, 0.0, edges)
    k = math.pi * 1e-3
    np.testing.assert_allclose(bottom, [k * 2e10 * 1e-6, k * 5e10 * 2e-6], rtol=1e-9)
    top = pp.platen_band_forces(x, r, e, -1, 0.05, edges)
    np.testing.assert_allclose(top, [k * 2e10 * 3e-6, 0.0], rtol=1e-6, atol=1e-9)


def test_deficit_depth_of_an_outer_band_that_carries_half_its_share():
    # mantle 30 mm, bands 0-15 (core, 15 mm deep and more) and 15-30 mm
    edges = np.array([0.0, 0.015, 0.030])
    area = np.pi * np.diff(edges ** 2)
    force = np.array([1.0 * area[0], 0.5 * area[1]])  # pressures 1 and 0.5
    # missing: 0.5 of the outer annulus, pi (30^2 - 15^2) / 2 mm^2, over 2 pi 30 mm
    want = 0.5 * np.pi * (0.030 ** 2 - 0.015 ** 2) / (2 * np.pi * 0.030)
    assert pp.deficit_depth(force, edges, core_depth_mm=15.0) == pytest.approx(want)
    # a uniform pressure misses nothing
    assert pp.deficit_depth(area * 3.0, edges, core_depth_mm=15.0) == pytest.approx(0.0, abs=1e-15)


def test_a_rerun_finds_the_study_run_by_its_id_and_names_the_runs_for_an_unknown_one():
    import study_rerun

    root = Path(__file__).resolve().parents[1]
    path = str(root / "studies" / "quick.yaml")
    study, specs = study_rerun.study_runs(path, [])
    ids = [spec.run_id(study.material) for spec in study.runs]
    _, (spec,) = study_rerun.study_runs(path, [ids[3]])
    assert spec.run_id(study.material) == ids[3] and spec.seed == study.runs[3].seed
    with pytest.raises(SystemExit, match=f"no run 0000000000000000 .*{ids[0]}"):
        study_rerun.study_runs(path, ["0000000000000000"])
    assert study_rerun.known_peak(None, ids[0]) == ""


def test_outer_ratio_is_the_outer_bands_pressure_over_the_rest():
    edges = np.array([0.0, 0.01, 0.02, 0.03])
    area = np.pi * np.diff(edges ** 2)
    # pressures 2, 1 inside (mean (2 A0 + A1) / (A0 + A1)), 0.6 outside
    force = np.array([2.0, 1.0, 0.6]) * area
    inner = (2.0 * area[0] + area[1]) / (area[0] + area[1])
    assert pp.outer_ratio(force, edges) == pytest.approx(0.6 / inner)
