"""One compression test: curve extraction, the run file, and `dem-size simulate`."""

import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import Grading, load_material
from dem_size.experiment.compression import (Loading, peak_and_modulus, post_peak_slope,
                                             run_compression)
from dem_size.specimen.generate import pack_cylinder
from dem_size.specimen.packing import write_packing_csv
from dem_size.store.runfile import read_run

SMALL = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))


def test_peak_and_chord_modulus_of_a_synthetic_curve():
    e = np.linspace(0, 0.004, 4001)
    e_c, f_c, e0 = 0.002, 40.0, 30e3  # Popovics-like: linear to 40 %, then a smooth peak
    s = np.where(e <= 0.6e-3, e0 * e, 0)
    s = np.maximum(s, f_c * (1 - ((e - e_c) / e_c) ** 2) * (e > 0.6e-3))
    peak, peak_strain, mod = peak_and_modulus(e, s)
    assert peak == pytest.approx(f_c, rel=1e-6)
    assert peak_strain == pytest.approx(e_c, abs=1e-6)
    # ASTM C469 chord from 50e-6 to 0.4 f_c on the linear part: exactly e0
    assert 0.4 * f_c / e0 < 0.6e-3
    assert mod == pytest.approx(e0, rel=1e-6)


def test_post_peak_slope_is_the_secant_from_the_peak_to_half_of_it():
    # up linearly to 40 MPa at 0.002, then down linearly to 10 MPa at 0.004:
    # 50 % (20 MPa) is reached at 0.002 + 0.002 * 20 / 30, so the secant is
    # -20 / (0.004 / 3) = -15 000 MPa, whatever the sampling
    for n in (41, 57, 1001):
        e = np.linspace(0.0, 0.004, n)
        s = np.where(e <= 0.002, 20e3 * e, 40.0 - 15e3 * (e - 0.002))
        s[np.argmin(np.abs(e - 0.002))] = 40.0  # the peak sampled on every grid
        assert post_peak_slope(e, s) == pytest.approx(-15e3, rel=1e-9), n
    # a later fall does not count: the first crossing of 50 % does
    e = np.array([0.0, 1e-3, 2e-3, 3e-3, 4e-3, 5e-3])
    s = np.array([0.0, 30.0, 10.0, 25.0, 5.0, 0.0])
    # 15 MPa between 1e-3 (30) and 2e-3 (10): at 1.75e-3; slope -15 / 0.75e-3
    assert post_peak_slope(e, s) == pytest.approx(-20e3, rel=1e-12)
    # a curve that never falls to half of its peak has no slope (NaN, not 0)
    assert math.isnan(post_peak_slope(e[:2], s[:2]))
    assert math.isnan(post_peak_slope(np.array([0.0, 1e-3, 2e-3]), np.array([0.0, 30.0, 20.0])))
    assert post_peak_slope(e, s, fraction=0.9) == pytest.approx(-3.0 / 0.15e-3, rel=1e-12)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    pk, _ = pack_cylinder(0.024, 0.024, SMALL, seed=5, threads=1)
    path = tmp_path_factory.mktemp("sim") / "p.csv"
    write_packing_csv(pk, path)
    return path


def run_cli(*args):
    return CliRunner().invoke(main, ["simulate", *args])


def test_simulate_writes_a_complete_run_file(small_run, tmp_path):
    out = tmp_path / "run.h5"
    # bonds whose moments count in full: a brittle material that fails within the
    # strain limit on these 24 mm, small-grading cylinders (the ductile default
    # hardens up to it there)
    res = run_cli("--packing", str(small_run), "--end-friction", "0.2", "--out", str(out),
                  "--quiet", "--threads", "1", "--transits", "20",
                  "--set", "bonds.mm.moment_factor=1", "--set", "bonds.itz.moment_factor=1")
    assert res.exit_code == 0, res.output
    assert "peak" in res.output
    run = read_run(out)
    a = run["attrs"]
    for key in ("peak_stress_mpa", "peak_strain", "modulus_gpa", "n_particles", "n_bonds",
                "steps", "wall_s", "dt_s", "config", "seed", "version"):
        assert key in a
    for key in ("strain", "stress_mpa", "top_force_n", "bottom_force_n", "broken_bonds",
                "kinetic_energy_j"):
        assert run[key].shape[0] == run["strain"].shape[0] > 10
    # the summary is what the curve says, computed here from its definitions
    # (MODEL.md sections 5 and 7), not by the functions that made it
    strain, stress = run["strain"], run["stress_mpa"]
    area = math.pi * (a["diameter_mm"] * 1e-3) ** 2 / 4
    np.testing.assert_allclose(stress, 0.5 * (run["top_force_n"] + run["bottom_force_n"])
                               / area / 1e6, rtol=1e-12)
    k = int(np.argmax(stress))
    assert a["peak_stress_mpa"] == stress[k] > 1.0
    assert a["peak_strain"] == strain[k]
    # a peak and a softening branch down to the stop fraction
    assert stress[-1] < 0.5 * a["peak_stress_mpa"]
    # post-peak slope: the secant from the peak to the first sample at or below
    # half of it, the crossing interpolated linearly between the two samples
    j = k + next(m for m in range(stress.shape[0] - k) if stress[k + m] <= 0.5 * stress[k])
    half = 0.5 * stress[k]
    e_half = strain[j - 1] + (strain[j] - strain[j - 1]) * (stress[j - 1] - half) / (
        stress[j - 1] - stress[j])
    slope_gpa = (half - stress[k]) / (e_half - strain[k]) / 1e3
    assert a["post_peak_slope_gpa"] == pytest.approx(slope_gpa, rel=1e-9) and slope_gpa < 0
    # chord modulus (ASTM C469): from strain 50e-6 to 40 % of the peak, on the
    # rise; on the gauge strain (modulus_gpa) and on the platen strain
    # (platen_modulus_gpa); Poisson's ratio: the lateral strain's chord over the
    # same two points
    s2 = 0.4 * stress[k]
    m2 = int(np.flatnonzero(stress[:k + 1] >= s2)[0])
    w2 = (s2 - stress[m2 - 1]) / (stress[m2] - stress[m2 - 1])
    for axial, key in ((strain, "platen_modulus_gpa"), (run["gauge_strain"], "modulus_gpa")):
        e1 = 50e-6
        m1 = int(np.flatnonzero(axial[:k + 1] >= e1)[0])
        w1 = (e1 - axial[m1 - 1]) / (axial[m1] - axial[m1 - 1])
        s1 = stress[m1 - 1] + (stress[m1] - stress[m1 - 1]) * w1
        e2 = axial[m2 - 1] + (axial[m2] - axial[m2 - 1]) * w2
        assert a[key] == pytest.approx((s2 - s1) / (e2 - e1) / 1e3, rel=1e-9)
    lat = run["lateral_strain"]
    l1 = lat[m1 - 1] + (lat[m1] - lat[m1 - 1]) * w1
    l2 = lat[m2 - 1] + (lat[m2] - lat[m2 - 1]) * w2
    assert a["poisson_ratio"] == pytest.approx(-(l2 - l1) / (e2 - e1), rel=1e-9)
    assert 0 < a["poisson_ratio"] < 0.5
    np.testing.assert_allclose(run["volumetric_strain"], run["gauge_strain"] + 2 * lat)
    assert run["broken_bonds"][-1].sum() == run["breaks"]["step"].shape[0] > 0
    assert yaml.safe_load(a["config"])["loading"]["end_friction"] == 0.2
    assert not list(tmp_path.glob(".*tmp*"))


def test_same_inputs_give_the_same_curve(small_run, tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"r{k}.h5"
        assert run_cli("--packing", str(small_run), "--out", str(out), "--quiet",
                       "--threads", str(k + 1), "--transits", "10").exit_code == 0
        outs.append(read_run(out))
    np.testing.assert_array_equal(outs[0]["stress_mpa"], outs[1]["stress_mpa"])
    np.testing.assert_array_equal(outs[0]["breaks"]["position_m"], outs[1]["breaks"]["position_m"])


@pytest.mark.parametrize("args, words", [
    (["--diameter-mm", "-50", "--aspect-ratio", "2"], "--diameter-mm must be > 0"),
    (["--diameter-mm", "50", "--aspect-ratio", "2", "--end-friction", "-1"], "--end-friction"),
    (["--diameter-mm", "50", "--aspect-ratio", "2", "--set", "bonds.gama=1"], "bonds.gamma"),
    (["--packing", "/nonexistent/p.csv"], "no such packing file"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, words):
    out = tmp_path / "run.h5"
    res = run_cli(*args, "--out", str(out), "--quiet")
    assert res.exit_code == 2 and words in res.output
    assert not out.exists()


def test_unstable_time_step_is_an_error_not_a_result(small_run, tmp_path):
    out = tmp_path / "run.h5"
    # (dt_crit is conservative: the largest stable dt_safety is about 2, BENCHMARKS.md)
    res = run_cli("--packing", str(small_run), "--set", "numerics.dt_safety=10", "--out",
                  str(out), "--quiet", "--threads", "1")
    assert res.exit_code == 2 and "dt_safety" in res.output
    assert not out.exists()


def test_loading_rate_is_set_in_transits():
    prm = load_material().model_parameters()
    pk, _ = pack_cylinder(0.024, 0.024, SMALL, seed=5, threads=1)
    fast = Loading(transits_to_peak=5.0, strain_limit=1e-4)
    res = run_compression(pk, prm, fast, threads=1)
    a = res.attrs
    h = a["height_mm"] * 1e-3
    # 2 v t_peak = eps_peak H with t_peak = transits H / c_p
    assert 2 * a["platen_speed_m_s"] * 5.0 * h / a["p_wave_speed_m_s"] == pytest.approx(
        fast.expected_peak_strain * h, rel=1e-9)
    assert a["stop_reason"] == "strain limit"
    assert math.isfinite(a["p_wave_speed_m_s"]) and a["p_wave_speed_m_s"] > 1000


def test_simulate_makes_and_caches_its_packing(tmp_path):
    sets = ["--set", "grading.aggregate_diameters_mm=[3, 5]",
            "--set", "grading.mortar_diameters_mm=[1.6, 2.4]"]
    common = ["--diameter-mm", "24", "--aspect-ratio", "1", "--seed", "2", *sets,
              "--cache-dir", str(tmp_path / "cache"), "--quiet", "--threads", "1",
              "--transits", "10"]
    assert run_cli(*common, "--out", str(tmp_path / "a.h5")).exit_code == 0
    assert run_cli(*common, "--end-friction", "fixed", "--out", str(tmp_path / "b.h5")
                   ).exit_code == 0
    assert len(list((tmp_path / "cache").glob("*.csv"))) == 1  # one packing, two runs
    a = read_run(tmp_path / "a.h5")["attrs"]
    b = read_run(tmp_path / "b.h5")["attrs"]
    assert a["n_particles"] == b["n_particles"] == a["packing_n_particles"]
    assert a["packing_solid_fraction"] >= 0.6 and a["packing_mean_overlap_ratio"] < 0.005
    assert yaml.safe_load(b["config"])["loading"]["end_friction"] == "fixed"
    assert a["diameter_mm"] == 24.0
