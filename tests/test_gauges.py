"""Strain gauges (issue 16, section 1): the axial gauge over the middle of the
specimen, the lateral gauge at mid-height, Poisson's ratio by ASTM C469, the
volumetric strain and the onset of dilation, and what a run file keeps."""

import math

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import ConfigError
from dem_size.config.loading import Loading
from dem_size.config.study import load_study
from dem_size.core import Platens, Simulation, create_bonds
from dem_size.experiment.gauges import Gauges
from dem_size.experiment.measure import (astm_chord, dilation_onset, first_crossing,
                                         peak_and_modulus)
from dem_size.experiment.protocol import TestResult
from dem_size.report import build_report
from dem_size.report.table import markdown_table
from dem_size.store.runfile import read_run, run_file_problem, write_run
from dem_size.store.summary import collect
from helpers import bond_stiffness, lattice, params
from test_study import BASE, write


def centred_block(n=(7, 7, 12), r=1e-3, jitter=0.02, seed=3):
    """A jittered lattice with its axis on z (x = y = 0) and its bottom at z = 0."""
    x, radius, phase = lattice(n, r, jitter=jitter, seed=seed)
    x[:, :2] -= x[:, :2].mean(axis=0)
    x[:, 2] -= (x[:, 2] - radius).min()
    return x, radius, phase


def random_cylinder(n=4000, r=1e-3, radius=8e-3, height=24e-3, seed=3):
    """``n`` sphere centres of radius r (overlaps do not matter to the gauges)
    uniform in a cylinder on the z axis, its ends at z = 0 and ``height``."""
    rng = np.random.default_rng(seed)
    rho = (radius - r) * np.sqrt(rng.random(n))
    phi = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(r, height - r, n)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1), np.full(n, r)


def affine(x, axial, lateral):
    """x deformed by the homogeneous strain diag(lateral, lateral, axial) about
    the origin (extensions positive)."""
    return x * np.array([1 + lateral, 1 + lateral, 1 + axial])


def place(x, radius, ratio=0.5):
    return Gauges.place(x, radius, float((x[:, 2] - radius).min()),
                        float((x[:, 2] + radius).max()), ratio)


def test_the_gauges_read_a_homogeneous_strain_and_sit_where_they_should():
    x, radius = random_cylinder()
    g = place(x, radius)
    height = float((x[:, 2] + radius).max())
    # the middle half, within the slice thickness (one r_max)
    assert g.length == pytest.approx(0.5 * height, abs=0.5 * radius.max())
    assert len(g.bottom) >= 100 and len(g.top) >= 100 and len(g.lateral) >= 30
    rho = np.hypot(x[g.lateral, 0], x[g.lateral, 1])
    # the outer particles only: centres within r_max of the outermost one
    assert rho.min() >= rho.max() - radius.max() - 1e-12 and rho.max() > 6.8e-3
    # shortening 1e-3 with a lateral expansion of 0.25e-3 (about any origin:
    # a rigid shift along the axis changes nothing)
    moved = affine(x, -1e-3, 0.25e-3) + np.array([0.0, 0.0, 3e-4])
    assert g.axial_extension(moved) == pytest.approx(-1e-3, rel=1e-9)
    assert g.lateral_extension(moved) == pytest.approx(0.25e-3, rel=1e-9)
    # a random, zero-mean non-affine part on top (vibrations): still within 1 %
    rng = np.random.default_rng(1)
    noisy = moved + rng.normal(0.0, 0.05e-3 * radius.max(), x.shape)
    assert g.axial_extension(noisy) == pytest.approx(-1e-3, rel=0.01)
    assert g.lateral_extension(noisy) == pytest.approx(0.25e-3, rel=0.01)


def test_a_full_gauge_length_moves_inside_the_specimen_and_short_ones_are_refused():
    x, radius = random_cylinder()
    g = place(x, radius, ratio=1.0)
    z = x[:, 2]
    assert z[g.bottom].max() <= z.min() + radius.max() * (1 + 1e-9)
    assert z[g.top].min() >= z.max() - radius.max() * (1 + 1e-9)
    assert g.axial_extension(affine(x, 2e-3, 0.0)) == pytest.approx(2e-3, rel=1e-9)
    with pytest.raises(ValueError, match="gauge_length_ratio"):
        place(x, radius, ratio=0.0)
    with pytest.raises(ValueError, match="gauge_length_ratio"):
        place(x, radius, ratio=1.01)


def test_poisson_ratio_of_an_affine_loading_history():
    """A hand-made history: the particles follow a homogeneous strain with
    lateral / axial = -0.2 up to an axial strain of 4e-4, then -0.5 (cracking);
    the stress is linear, 30 GPa, up to a peak at 1.2e-3. The ASTM chord (50e-6
    to 40 % of the peak, at 4.8e-4 where the ratio has changed) gives by hand
    nu = (0.2 (4e-4 - 50e-6) + 0.5 (4.8e-4 - 4e-4)) / (4.8e-4 - 50e-6)."""
    x, radius = random_cylinder(n=1500)
    g = place(x, radius)
    axial = np.linspace(0.0, 1.6e-3, 161)
    lateral = np.where(axial <= 4e-4, 0.2 * axial, 0.2 * 4e-4 + 0.5 * (axial - 4e-4))
    stress = np.where(axial <= 1.2e-3, 30e3 * axial, 36.0 - 60e3 * (axial - 1.2e-3))
    rng = np.random.default_rng(2)
    read_axial, read_lateral = [], []
    for ea, el in zip(axial, lateral):
        now = affine(x, -ea, el) + rng.normal(0.0, 1e-3 * ea * radius.max() + 1e-12, x.shape)
        read_axial.append(-g.axial_extension(now))  # compression positive
        read_lateral.append(-g.lateral_extension(now))  # expansion negative
    modulus, nu = astm_chord(np.array(read_axial), stress, np.array(read_lateral))
    expected = (0.2 * (4e-4 - 50e-6) + 0.5 * (4.8e-4 - 4e-4)) / (4.8e-4 - 50e-6)
    assert nu == pytest.approx(expected, rel=0.02)
    assert abs(nu - 0.2) > 0.05  # the chord is not the initial ratio
    assert modulus == pytest.approx(30e3, rel=0.02)


def test_astm_chord_on_a_hand_made_curve():
    """Hognestad's parabola s = f (2 u - u^2), u = e / e_p: 40 % of f at
    u2 = 1 - sqrt(0.6); the chord from e1 = 50e-6 is (0.4 f - s(e1)) / (e2 - e1).
    A lateral strain -0.2 e - 50 e^2 gives nu = 0.2 + 50 (e1 + e2)."""
    f, ep = 40.0, 2e-3
    e = np.linspace(0.0, 1.5 * ep, 3001)
    s = f * (2 * e / ep - (e / ep) ** 2)
    s = np.where(e <= ep, s, f - 20e3 * (e - ep))
    lat = -0.2 * e - 50 * e ** 2
    e1, e2 = 50e-6, ep * (1 - math.sqrt(0.6))
    s1 = f * (2 * e1 / ep - (e1 / ep) ** 2)
    modulus, nu = astm_chord(e, s, lat)
    assert modulus == pytest.approx((0.4 * f - s1) / (e2 - e1), rel=1e-4)
    assert nu == pytest.approx(0.2 + 50 * (e1 + e2), rel=1e-4)
    # on a monotone strain it is the platen chord of peak_and_modulus
    assert modulus == pytest.approx(peak_and_modulus(e, s)[2], rel=1e-12)
    # a gauge whose first samples wobble (np.interp would need them increasing)
    wobbly = e.copy()
    wobbly[1:4] = [2e-6, -1e-6, 3e-6]
    assert astm_chord(wobbly, s, lat)[0] == pytest.approx(modulus, rel=1e-4)
    assert first_crossing(np.array([0.0, 1.0, 0.5, 3.0]), 2.0) == pytest.approx(2.6)
    # nothing to measure: no positive peak, or 40 % reached before 50e-6
    assert all(math.isnan(v) for v in astm_chord(e, -s, lat))
    assert all(math.isnan(v) for v in astm_chord(e * 1e-3, s, lat))
    assert math.isnan(astm_chord(e, s)[1])


def test_dilation_onset_on_a_hand_made_curve():
    """eps_v = e - e^2 / (2 e*) is largest at e = e* = 1e-3, where s = 25 MPa."""
    e = np.linspace(0.0, 3e-3, 31)
    s = 25e3 * e
    ev = e - e ** 2 / (2 * 1e-3)
    stress, at = dilation_onset(ev, s)
    assert stress == pytest.approx(25.0, rel=1e-12) and at == pytest.approx(0.5e-3, rel=1e-12)
    # a volume that only shrinks (or only grows) never turns
    assert all(math.isnan(v) for v in dilation_onset(e, s))
    assert all(math.isnan(v) for v in dilation_onset(-e, s))


def test_a_loaded_chain_lattice_reads_its_bond_strain_on_the_gauge():
    """A 3 x 3 x 7 simple cubic lattice (spacing a = 2.1 r, gamma = 0.1: only
    the face neighbours bonded, no contacts) pressed between frictional platens
    and left to come to rest: every column is a chain of springs k_n = E pi r^2
    / a carrying F / 9, so the homogeneous strain of its bonds is
    F / (9 k_n a); the ends' platen contacts add to the platen strain only.
    Face bonds alone couple no lateral strain to the axial one (nu = 0)."""
    r, a = 1e-3, 2.1e-3
    prm = params(gamma=0.1, local_damping=0.7)
    x, radius, phase = lattice((3, 3, 7), r)
    x[:, :2] -= x[:, :2].mean(axis=0)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    assert len(bonds) == 9 * 6 + 2 * (2 * 3 * 7)  # 6 per column in z, 2 per row in x, y
    zb, zt = float((x[:, 2] - radius).min()), float((x[:, 2] + radius).max())
    sim = Simulation(x, radius, phase, bonds, prm, platens=Platens(zb, zt, speed=0.0,
                                                                   end_friction=0.3),
                     threads=1)
    # the gauge ends on layers 1 and 5 (the slices hold one layer each)
    g = Gauges.place(sim.x, sim.radius, zb, zt, 4 * a / (zt - zb))
    assert g.length == pytest.approx(4 * a, rel=1e-12) and len(g.bottom) == 9
    sim.platen_speed = 2e-4 * (zt - zb) / (2000 * sim.dt)  # 1e-4 each end, in 2000 steps
    sim.run(2000)
    sim.platen_speed = 0.0
    sim.run(6000)
    bottom, top = sim.platen_reactions
    assert bottom == pytest.approx(top, rel=1e-3)
    kn = bond_stiffness(prm, r, a)[0]
    strain = -g.axial_extension(sim.x)
    assert strain == pytest.approx(0.5 * (bottom + top) / 9 / (kn * a), rel=0.01)
    platen_strain = (zt - zb - sim.platen_gap) / (zt - zb)
    assert platen_strain > 1.05 * strain  # the end contacts are outside the gauge
    assert abs(g.lateral_extension(sim.x)) < 0.01 * strain


@pytest.mark.parametrize("value", [0, -0.5, 1.5])
def test_loading_refuses_a_gauge_length_ratio_outside_0_1(value):
    with pytest.raises(ValueError, match=r"gauge_length_ratio must be in \(0, 1\]"):
        Loading(gauge_length_ratio=value)


@pytest.mark.parametrize("value", [0, 1.2, "half", [0.5, 0.6]])
def test_a_study_refuses_a_bad_gauge_length_ratio(tmp_path, value):
    path = write(tmp_path, dict(BASE, loading={"end_friction": 0.2, "gauge_length_ratio": value}))
    with pytest.raises(ConfigError, match=r"s\.yaml: 'loading\.gauge_length_ratio'"):
        load_study(path)


def test_a_study_gauge_length_ratio_reaches_the_runs_and_their_ids(tmp_path):
    base = load_study(write(tmp_path, BASE))
    whole = load_study(write(tmp_path, dict(BASE, loading={
        "end_friction": [0.0, "fixed"], "gauge_length_ratio": 1}), "g.yaml"))
    assert {r.gauge_length_ratio for r in base.runs} == {0.5}
    assert {r.gauge_length_ratio for r in whole.runs} == {1.0}
    assert not ({r.run_id(base.material) for r in base.runs}
                & {r.run_id(whole.material) for r in whole.runs})


def test_simulate_refuses_a_bad_gauge_length_ratio(tmp_path):
    out = tmp_path / "r.h5"
    res = CliRunner().invoke(main, ["simulate", "--diameter-mm", "30", "--aspect-ratio", "2",
                                    "--gauge-length-ratio", "1.5", "--out", str(out)])
    assert res.exit_code != 0 and "--gauge-length-ratio must be in (0, 1]" in res.output
    assert not out.exists()


def old_format_result(n=40):
    """A run as files before the gauges recorded it (model version 3): no gauge
    datasets, no platen modulus, Poisson's ratio or dilation onset."""
    e = np.linspace(0.0, 4e-3, n)
    s = np.where(e < 2e-3, 20e3 * e, 40.0 - 30e3 * (e - 2e-3))
    curve = {"step": np.arange(n, dtype=np.int64) * 10, "strain": e, "stress_mpa": s,
             "top_force_n": s * 1e3, "bottom_force_n": s * 1e3,
             "broken_bonds": np.zeros((n, 4), dtype=np.int64), "kinetic_energy_j": 0 * e}
    breaks = {"step": np.zeros(0, np.int64), "position_m": np.zeros((0, 3)),
              "family": np.zeros(0, np.int8), "mode": np.zeros(0, np.int8)}
    attrs = {"peak_stress_mpa": 40.0, "peak_strain": 2e-3, "modulus_gpa": 20.0,
             "n_particles": 100, "n_bonds": 500, "steps": 400, "wall_s": 1.0,
             "diameter_mm": 30.0, "height_mm": 60.0, "nominal_diameter_mm": 30.0,
             "nominal_height_mm": 60.0, "aspect_ratio": 2.0, "end_friction": 0.2}
    return TestResult(curve, breaks, attrs)


def test_an_old_run_file_without_the_gauges_still_collects_and_reports(tmp_path):
    results = tmp_path / "results"
    (results / "runs").mkdir(parents=True)
    old = write_run(results / "runs" / "aaaa000000000000.h5", old_format_result(), "{}", 0)
    with h5py.File(old, "a") as f:
        f.attrs["model_version"] = "3"
    assert run_file_problem(old) is None
    new = old_format_result()
    n = len(new.curve["strain"])
    new.curve.update(gauge_strain=0.9 * new.curve["strain"],
                     lateral_strain=-0.2 * new.curve["strain"],
                     volumetric_strain=0.5 * new.curve["strain"] - 1e2 * new.curve["strain"] ** 2)
    new.attrs.update(seed=1, platen_modulus_gpa=18.0, poisson_ratio=0.2,
                     peak_gauge_strain=1.8e-3, dilation_onset_stress_mpa=math.nan)
    write_run(results / "runs" / "bbbb000000000000.h5", new, "{}", 1)
    table = collect(results).set_index("run_id")
    assert (table["status"] == "done").all()
    assert math.isnan(table.loc["aaaa000000000000", "poisson_ratio"])
    assert math.isnan(table.loc["aaaa000000000000", "platen_modulus_gpa"])
    assert table.loc["bbbb000000000000", "poisson_ratio"] == 0.2
    assert table.loc["bbbb000000000000", "platen_modulus_gpa"] == 18.0
    # the peak strain on the gauge beside the platens' one; an old file has none
    assert table.loc["bbbb000000000000", "peak_gauge_strain"] == 1.8e-3
    assert table.loc["bbbb000000000000", "peak_strain"] == 2e-3
    assert math.isnan(table.loc["aaaa000000000000", "peak_gauge_strain"])
    # the NaN onset is listed as unmeasured, never written as NaN
    attrs = read_run(results / "runs" / "bbbb000000000000.h5")["attrs"]
    assert "dilation_onset_stress_mpa" in attrs["unmeasured"].split(",")
    report = build_report(results)
    assert report.groups["poisson_ratio_mean"].iat[0] == pytest.approx(0.2)
    assert report.groups["peak_gauge_strain_mean"].iat[0] == pytest.approx(1.8e-3)
    assert report.groups["peak_strain_mean"].iat[0] == pytest.approx(2e-3)
    header, _, row = markdown_table(report.groups).splitlines()
    cells = dict(zip(header.strip("| ").split(" | "), row.strip("| ").split(" | ")))
    assert cells["peak strain, platens [1e-3]"] == "2.000 ± 0.000"  # both runs
    assert cells["peak strain, gauge [1e-3]"] == "1.800"  # the new run alone
    names = {p.name for p in report.figures}
    assert "volumetric_strain_d30mm.png" in names
    assert any("no volumetric strain" in n for n in report.notes)
    # a gauge curve of another length than the rest makes a file incomplete
    with h5py.File(results / "runs" / "bbbb000000000000.h5", "a") as f:
        del f["lateral_strain"]
        f["lateral_strain"] = np.zeros(n - 1)
    assert "unequal lengths" in run_file_problem(results / "runs" / "bbbb000000000000.h5")


def test_a_run_records_its_gauges_in_its_file(tmp_path):
    """A small compression run (the protocol's own loop) writes the gauge
    curves and figures; volumetric = gauge + 2 lateral on every sample."""
    from dem_size.experiment.compression import run_compression
    from dem_size.specimen.packing import Packing

    x, radius, phase = centred_block(n=(5, 5, 8), jitter=0.0)
    res = run_compression(Packing(x, radius, phase), params(), Loading(transits_to_peak=2.0),
                          threads=1)
    c, a = res.curve, res.attrs
    assert np.allclose(c["volumetric_strain"], c["gauge_strain"] + 2 * c["lateral_strain"])
    # (the first samples read 0: the ends' motion has not reached the gauge yet)
    assert np.all(c["gauge_strain"] >= 0) and a["peak_gauge_strain"] > 0
    for key in ("modulus_gpa", "platen_modulus_gpa", "poisson_ratio",
                "dilation_onset_stress_mpa", "gauge_length_mm"):
        assert key in a
    path = write_run(tmp_path / "r.h5", res, yaml.safe_dump({}), 0)
    assert run_file_problem(path) is None
    run = read_run(path)
    assert len(run["gauge_strain"]) == len(run["strain"]) == len(run["lateral_strain"])
