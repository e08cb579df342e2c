"""The direct tension test: held end particles (grips), the reaction of a
bonded chain against the hand-derived series stiffness, and a concrete
cylinder pulled to failure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem_size.config import load_material
from dem_size.core import MORTAR
from dem_size.experiment.compression import Loading, run_compression
from dem_size.experiment.tension import run_tension, tension_loading
from dem_size.specimen.cache import cached_packing
from dem_size.specimen.packing import Packing
from helpers import family, params

SMALL = {"grading.aggregate_diameters_mm": [3, 5], "grading.mortar_diameters_mm": [1.6, 2.4]}


def test_a_held_chain_pulls_back_with_the_series_stiffness_of_its_bonds():
    """Three touching spheres on the z axis, two bonds; the end spheres are the
    grips. Quasi-static, each bond opens by half the elongation u, so the
    reaction is F = k_n u / 2 with k_n = E_b pi r^2 / (2 r)."""
    r, e_b = 1e-3, 30e9
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2 * r], [0.0, 0.0, 4 * r]])
    prm = params(local_damping=0.7, families=(
        family(modulus=e_b, tensile_strength=1e9, cohesion=1e9), family()))
    packing = Packing(x, np.full(3, r), np.full(3, MORTAR, dtype=np.int8))
    d = 2 * r
    result = run_tension(packing, prm, tension_loading(transits_to_peak=50,
                                                       expected_peak_strain=1e-4,
                                                       strain_limit=1e-4),
                         threads=1, diameter=d, grip_depth=0.5 * r)
    assert result.attrs["n_held"] == 2 and result.attrs["n_bonds"] == 2
    c = result.curve
    kn = e_b * math.pi * r ** 2 / (2 * r)
    height = 6 * r
    late = c["strain"] > 0.3e-4  # after the smooth start
    force = c["stress_mpa"][late] * 1e6 * math.pi * d ** 2 / 4
    expected = kn * c["strain"][late] * height / 2
    assert np.max(np.abs(force / expected - 1)) < 0.01
    assert np.allclose(c["top_force_n"], c["bottom_force_n"], rtol=0.02, atol=1e-3 * kn * 1e-4)


@pytest.fixture(scope="module")
def cylinder(tmp_path_factory):
    material = load_material(None, SMALL)
    packing, _ = cached_packing(0.02, 0.04, material.grading(), 0,
                                tmp_path_factory.mktemp("cache"), threads=1)
    return material, packing


def test_a_concrete_cylinder_fails_in_tension_well_below_its_compressive_strength(cylinder):
    material, packing = cylinder
    prm = material.model_parameters()
    # 40 P-wave transits to the peak: at 20 the largest difference of the grips'
    # reactions before the peak is the phase of an oscillation (0.04 without the
    # surface compensation, 0.08 with it), at 40 it is 0.03 / 0.01 of the peak
    t = run_tension(packing, prm, tension_loading(transits_to_peak=40), threads=1,
                    diameter=0.02).attrs
    c = run_compression(packing, prm, Loading(transits_to_peak=20), threads=1,
                        diameter=0.02).attrs
    assert t["stop_reason"] == "post-peak" and t["test"] == "tension"
    assert 0 < t["peak_stress_mpa"] < c["peak_stress_mpa"] / 4
    assert t["peak_strain"] < c["peak_strain"] / 4
    assert t["reaction_mismatch_before_peak"] < 0.05
    assert t["energy_balance_error"] < 0.02
    assert abs(t["tare_stress_mpa"]) < 0.5 * t["peak_stress_mpa"]
    # a tension run that stopped past its peak records its softening slope too
    assert t["post_peak_slope_gpa"] < 0
    # the gauges (issue 16): the modulus on the gauge strain, the grips' one kept;
    # Poisson's ratio and the dilation onset are compression figures
    assert t["modulus_gpa"] > 0 and t["platen_modulus_gpa"] > 0 and t["peak_gauge_strain"] > 0
    assert math.isnan(t["poisson_ratio"]) and math.isnan(t["dilation_onset_stress_mpa"])


def test_grips_that_leave_nothing_between_them_are_refused(cylinder):
    material, packing = cylinder
    with pytest.raises(ValueError, match="too short"):
        run_tension(packing, material.model_parameters(), grip_depth=0.03)
