"""The triaxial test (dem_size/experiment/triaxial.py): the membrane's cells and
forces against hand-derived numbers, its work in the energy budget, and a small
confined run whose lateral stress stays at the pressure up to the peak."""

import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import Grading, load_material
from dem_size.config.study import RunSpec, load_study
from dem_size.core import BondSet, Simulation, kernels
from dem_size.experiment.compression import Loading, run_compression
from dem_size.experiment.triaxial import Membrane, triaxial_loading
from dem_size.specimen.generate import pack_cylinder

from helpers import params

SMALL = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))


def lone_sphere(rho: float, r: float, z: float = 0.0, theta: float = 0.0) -> Simulation:
    """Particle 0 alone at distance rho from the axis; a bonded pair at rest on
    the axis (which no membrane cell reaches) gives the scene its time step."""
    x = np.array([[rho * math.cos(theta), rho * math.sin(theta), z],
                  [0.0, 0.0, -r], [0.0, 0.0, r]])
    radius = np.full(3, r)
    phase = np.zeros(3, dtype=np.int8)
    bonds = BondSet.from_pairs(x, radius, phase, [1], [2])
    return Simulation(x, radius, phase, bonds, params(local_damping=0.0), threads=1)


def test_membrane_on_a_lone_sphere_pushes_its_silhouette_times_the_pressure():
    # A sphere of radius r at distance rho >> r from the axis: the rays that meet
    # it fill a disc of radius r in (rho delta, z), each cell's area counted at
    # the radius where its ray meets the sphere, rho cos(delta) + sqrt(r^2 - d^2).
    # Summed over the disc: (1 / rho) * integral of (rho + sqrt(r^2 - s^2 - h^2))
    # = pi r^2 + 2 pi r^3 / (3 rho), to O((r / rho)^2); the force points to the axis.
    r, rho, p = 1e-3, 0.1, 2e6
    theta = 0.3
    sim = lone_sphere(rho, r, theta=theta)
    cell = r / 40
    sim.platen_slots[kernels.PLATEN_Z_BOTTOM] = -2 * r
    sim.platen_slots[kernels.PLATEN_Z_TOP] = 2 * r
    m = Membrane(cell, rho, 4 * r)
    m.update(sim, p)
    expected = p * (math.pi * r ** 2 + 2 * math.pi * r ** 3 / (3 * rho))
    f = sim.membrane_force[0]
    assert list(sim.membrane_particles) == [0]
    assert -(f[0] * math.cos(theta) + f[1] * math.sin(theta)) == pytest.approx(expected, rel=5e-3)
    # tangential and axial components cancel over the disc
    assert abs(-f[0] * math.sin(theta) + f[1] * math.cos(theta)) < 5e-3 * expected
    assert abs(f[2]) == 0.0
    # the cells its ray misses push nothing, and count in the area: the lateral
    # stress is the sphere's share of the surface times p
    owned = m.n_owned / (m.n_theta * m.n_z)
    assert m.lateral_stress(sim) == pytest.approx(p * owned, rel=1e-9)


def test_the_outer_of_two_spheres_on_a_ray_takes_its_cells():
    r = 1e-3
    x = np.array([[0.02, 0.0, 0.0], [0.02 + 1.5 * r, 0.0, 0.0]])  # overlapping, outer second
    owner, reach = kernels.membrane_cells(x, np.full(2, r), 400, -2 * r, r / 10, 40)
    hit = owner >= 0
    assert set(owner[hit]) == {0, 1}
    # the ray through both centres meets the outer sphere at its far side
    a = 200 + 400 * 20  # theta = 0 lies between cells 199 and 200; height 0 between 19 and 20
    assert owner[a] == 1
    # at the cell centre's angle delta = d_theta / 2 and height h = dz / 2 off it
    rho, delta, h = 0.02 + 1.5 * r, math.pi / 400, r / 20
    d2 = (rho * math.sin(delta)) ** 2 + h ** 2
    assert reach[a] == pytest.approx(rho * math.cos(delta) + math.sqrt(r * r - d2), rel=1e-12)


def test_membrane_work_is_counted_as_supplied_energy():
    # a free sphere under a constant force F = m a (no damping), set at rest:
    # the first step's drift is 0, then each kick adds a dt, so the positions
    # are x_n = a dt^2 n (n - 1) / 2 and the synchronous speed (n - 1/2) a dt:
    # kinetic energy m a^2 dt^2 (n^2 - n + 1/4) / 2 against the work F x_n =
    # m a^2 dt^2 (n^2 - n) / 2, a balance error of 1 / (4 (n^2 - n))
    sim = lone_sphere(0.05, 1e-3)
    force = np.array([[-3.0, 0.0, 0.0]])
    sim.set_membrane(np.array([0]), force)
    x0 = sim.x[0, 0]
    sim.reset_energy_reference()
    n = 50
    sim.run(n)
    a = force[0, 0] / sim.mass[0]
    assert sim.x[0, 0] - x0 == pytest.approx(0.5 * a * sim.dt ** 2 * n * (n - 1), rel=1e-9)
    work = force[0, 0] * (sim.x[0, 0] - x0)
    budget = sim.energy_budget()
    assert budget["membrane_work_j"] == pytest.approx(work, rel=1e-12)
    assert budget["kinetic_j"] == pytest.approx(
        0.5 * sim.mass[0] * (a * sim.dt) ** 2 * (n - 0.5) ** 2, rel=1e-9)
    assert budget["balance_error"] == pytest.approx(1 / (4 * (n * n - n)), rel=1e-6)
    # a new force keeps the work done so far and adds its own
    sim.set_membrane(np.array([0]), 2 * force)
    x1 = sim.x[0, 0]
    sim.run(10)
    assert sim.membrane_work == pytest.approx(work + 2 * force[0, 0] * (sim.x[0, 0] - x1),
                                              rel=1e-12)


@pytest.fixture(scope="module")
def small_specimen():
    # (a 12 mm cylinder of this grading, or a quickly packed one, is too
    # pre-stressed for the default concrete: its bonds burst at the start)
    packing, _ = pack_cylinder(0.015, 0.030, SMALL, seed=0, threads=1)
    return packing


def test_confined_run_holds_the_pressure_to_the_peak_and_is_stronger(small_specimen):
    prm = load_material(None).model_parameters()
    free = run_compression(small_specimen, prm, Loading(transits_to_peak=40), threads=1,
                           diameter=0.015)
    p = 0.1 * free.attrs["peak_stress_mpa"]
    confined = run_compression(small_specimen, prm, triaxial_loading(p, transits_to_peak=40),
                               threads=1, diameter=0.015)
    a, curve = confined.attrs, confined.curve
    peak = int(np.argmax(curve["stress_mpa"]))
    lateral = curve["lateral_stress_mpa"][:peak + 1]
    assert np.all(np.abs(lateral - p) <= 0.02 * p)
    assert a["lateral_stress_error_to_peak"] == pytest.approx(np.max(np.abs(lateral - p)) / p)
    # hydrostatic before the axial loading: the platens' stress is P too
    assert a["confined_axial_stress_mpa"] == pytest.approx(p, rel=0.02)
    assert curve["stress_mpa"][0] == pytest.approx(p, rel=0.05)
    assert a["test"] == "triaxial" and a["confinement_mpa"] == p
    assert a["peak_stress_mpa"] > free.attrs["peak_stress_mpa"] + p
    assert a["energy_balance_error"] < 0.05
    # the dilating specimen pushes the membrane out: it does work against it
    assert a["energy_membrane_work_j"] < 0


def test_unconfined_runs_keep_their_ids_and_confined_ones_get_new_ones():
    mat = load_material(None)
    plain = RunSpec(30.0, 2.0, 0.2, 0, 240.0)
    assert plain.run_id(mat) == RunSpec(30.0, 2.0, 0.2, 0, 240.0, confinement_mpa=0.0).run_id(mat)
    assert "confinement_mpa" not in plain.resolved(mat)["loading"]
    ids = {RunSpec(30.0, 2.0, 0.2, 0, 240.0, confinement_mpa=c).run_id(mat) for c in (0, 2, 4)}
    assert len(ids) == 3


def test_study_lists_confinements(tmp_path):
    f = tmp_path / "tri.yaml"
    f.write_text("name: tri\nspecimen: {diameter_mm: [30], aspect_ratio: [2]}\n"
                 "loading: {end_friction: [0.2], confinement_mpa: [0, 2, 4]}\nreplicates: 2\n")
    study = load_study(f)
    assert sorted({r.confinement_mpa for r in study.runs}) == [0.0, 2.0, 4.0]
    assert len(study.runs) == 6


@pytest.mark.parametrize("value, words", [("[-1]", "confining pressures >= 0"),
                                          ("[.nan]", "confining pressures >= 0"),
                                          ("[2, 2]", "twice")])
def test_bad_confinement_in_a_study_names_the_key(tmp_path, value, words):
    f = tmp_path / "bad.yaml"
    f.write_text("name: bad\nspecimen: {diameter_mm: [30], aspect_ratio: [2]}\n"
                 f"loading: {{end_friction: [0.2], confinement_mpa: {value}}}\n")
    r = CliRunner().invoke(main, ["plan", str(f)])
    assert r.exit_code == 2, r.output
    assert "loading.confinement_mpa" in r.output and words in r.output
    assert str(f) in r.output


def test_confinement_with_cored_specimens_is_refused(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("name: bad\nspecimen: {diameter_mm: [30], aspect_ratio: [2], "
                 "preparation: [cored]}\nloading: {end_friction: [0.2], confinement_mpa: [2]}\n")
    r = CliRunner().invoke(main, ["plan", str(f)])
    assert r.exit_code == 2 and "loading.confinement_mpa" in r.output


@pytest.mark.parametrize("args, words", [
    (["--loading", "triaxial"], "needs --confinement-mpa"),
    (["--loading", "triaxial", "--confinement-mpa", "-2"], "--confinement-mpa must be > 0"),
    (["--loading", "triaxial", "--confinement-mpa", "0"], "--confinement-mpa must be > 0"),
    (["--confinement-mpa", "2"], "give that too"),
    (["--loading", "triaxial", "--confinement-mpa", "2", "--preparation", "cored"],
     "--preparation cast")])
def test_bad_confinement_on_the_command_line(tmp_path, args, words):
    out = tmp_path / "run.h5"
    r = CliRunner().invoke(main, ["simulate", "--diameter-mm", "30", "--aspect-ratio", "2",
                                  "--out", str(out), *args])
    assert r.exit_code != 0 and words in r.output, r.output
    assert not out.exists()


def test_richart_fit_by_hand():
    from dem_size.report.analyses import fit_richart

    # exact points of f_cc = 38 + 4 P: k = 4, sin(phi) = 3 / 5, phi = 36.87 deg
    p = np.array([0.0, 0.0, 2.0, 2.0, 4.0, 8.0])
    fit = fit_richart(p, 38.0 + 4.0 * p, (45.0, 2.0, "cast", "0.2"))
    assert (fit.f_c_mpa, fit.k) == (pytest.approx(38.0), pytest.approx(4.0))
    assert fit.friction_angle_deg == pytest.approx(math.degrees(math.asin(0.6)))
    assert fit.k_std == pytest.approx(0.0, abs=1e-9) and fit.n_points == 6
    assert fit.max_confinement_over_f_c == pytest.approx(8.0 / 38.0)
    # scattered points: the slope's deviation s / sqrt(sum (P - mean P)^2)
    f = 38.0 + 4.0 * p + np.array([1.0, -1.0, 0.5, -0.5, 0.0, 0.0])
    fit = fit_richart(p, f)
    s = math.sqrt(np.sum((f - fit.stress_mpa(p)) ** 2) / 4)
    assert fit.k_std == pytest.approx(s / math.sqrt(np.sum((p - p.mean()) ** 2)), rel=1e-9)
    # d phi / d k = 1 / ((k + 1) sqrt(k))
    assert fit.friction_angle_std_deg == pytest.approx(
        math.degrees(fit.k_std / ((fit.k + 1) * math.sqrt(fit.k))), rel=1e-9)


def test_report_of_a_confinement_study_fits_richart(tmp_path):
    import yaml

    from dem_size.report import build_report
    from dem_size.store.runfile import write_run
    from test_report_analyses import synthetic_run

    results = tmp_path / "results"
    (results / "runs").mkdir(parents=True)
    config = yaml.safe_dump({"material": {"grading": {"aggregate_diameters_mm": [4, 8],
                                                      "mortar_diameters_mm": [1, 2]}}})
    for p in (0.0, 2.0, 4.0):
        for seed in (0, 1):
            run = synthetic_run(35.0 + 4.5 * p + seed, 45.0, seed)
            run.attrs.update(run_id=f"p{p:g}s{seed}", confinement_mpa=p)
            write_run(results / "runs" / f"p{p:g}s{seed}.h5", run, config, seed)
    rep = build_report(results)
    (fit,) = rep.richart
    assert fit.k == pytest.approx(4.5) and fit.f_c_mpa == pytest.approx(35.5)
    page = rep.page.read_text()
    assert "## Confined strength (Richart)" in page and "| 45 | 2 | cast | μ = 0.2 |" in page
    names = {f.name for f in rep.figures}
    assert {"richart_fit.png", "confined_stress_strain_d45mm_hd2_cast_mu0.2.png"} <= names
    # the group table keeps the confinements apart; the compression analyses see P = 0 only
    assert sorted(rep.all_groups["confinement_mpa"]) == [0.0, 2.0, 4.0]
    assert list(rep.groups["confinement_mpa"]) == [0.0]
    table = pd.read_csv(results / "report" / "richart_fit.csv")
    assert table.k.iat[0] == pytest.approx(4.5)
