"""Surface compensation (issue 18, the free surface): the bonds of a sphere
that a free surface deprives of neighbours are made stiffer, and with their
openings kept stronger as forces, by n_ref / n_i. Counts, factors, forces,
energies and the time step against numbers worked out by hand."""

import math

import numpy as np
import pytest
import yaml

from dem_size.config.material import DEFAULT_MATERIAL, ConfigError, load_material
from dem_size.config.study import load_study
from dem_size.core import (AGGREGATE, MORTAR, BondSet, ModelParameters, Simulation, create_bonds,
                           kernels)
from dem_size.core.bonds import (SURFACE_FACTOR_MAX, bonds_per_particle, surface_factors,
                                 surface_sphere_factors)
from dem_size.experiment.protocol import Specimen, mantle_depth, specimen_bonds
from dem_size.specimen.packing import Packing
import helpers
from helpers import params

R = 1e-3


def cube(k=7, r=R):
    """A simple cubic lattice of k^3 touching spheres (spacing 2 r) and each
    centre's depth below the faces of its box (the outermost centres lie r deep)."""
    g = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (2.0 * r * g + r).astype(float)
    depth = r * (2 * np.minimum(g, k - 1 - g).min(axis=1) + 1)  # exact: no bin edge split
    return x, np.full(len(x), r), np.full(len(x), MORTAR, dtype=np.int8), depth, g


def test_a_cubes_outer_layer_gets_six_over_its_mean_count():
    """gamma 0.1 bonds the 6 face neighbours only (2 r <= 2.2 r < 2 sqrt 2 r).
    The layer is depth < 1.1 r + 0.1 r = 1.2 r: the outermost spheres (depth r,
    one depth bin); the next ones (3 r) are core, with 6 bonds, so n_ref = 6.
    The outer layer of a 7^3 cube has 6 x 25 face spheres with 5 bonds, 12 x 5
    edge ones with 4 and 8 corners with 3: a mean of 1014 / 218, so each of
    them gets s = 6 x 218 / 1014; a bond's factor is the mean of its two
    spheres'."""
    x, radius, phase, depth, g = cube()
    bonds = create_bonds(x, radius, phase, 0.1)
    counts = bonds_per_particle(len(x), bonds)
    outer = ((g == 0) | (g == 6)).sum(axis=1)  # 0 inside, 1 face, 2 edge, 3 corner
    assert np.array_equal(counts, 6 - outer)
    assert np.bincount(outer).tolist() == [125, 150, 60, 8]
    s_outer = 6 * 218 / 1014
    by_hand = np.where(outer > 0, s_outer, 1.0)
    s = surface_sphere_factors(counts, radius, phase, depth, 0.1)
    np.testing.assert_allclose(s, by_hand, rtol=1e-15)
    f = surface_factors(bonds, radius, phase, depth, 0.1)
    np.testing.assert_allclose(f, 0.5 * (by_hand[bonds.i] + by_hand[bonds.j]), rtol=1e-15)
    # two core spheres keep 1 exactly; a core-layer bond gets (1 + s) / 2
    core_bond = (outer[bonds.i] == 0) & (outer[bonds.j] == 0)
    assert core_bond.any() and np.all(f[core_bond] == 1.0)
    assert np.any(np.isclose(f, 0.5 * (1 + s_outer), rtol=1e-15))


def test_each_radius_class_and_depth_has_its_own_reference_and_the_factor_is_capped():
    """Core spheres of radius 1 mm have 4 bonds, of 3 mm 10 (r_max 3 mm, gamma
    0.5: the layer is depth < 1.5 r + 1.5 mm, 3 mm for the small spheres and 6
    mm for the large; depth bins of half a radius). Two small surface spheres
    in the bin at 1.0-1.5 mm with 1 and 3 bonds (mean 2) both get 4 / 2; a
    large one with 5 bonds 10 / 5; a small one alone at 0.5-1.0 mm with 1 bond
    4 capped at SURFACE_FACTOR_MAX; one alone with 7 bonds, more than the core,
    4 / 7; an aggregate at the surface 1, as its phase has no core sphere here."""
    small, large = 1e-3, 3e-3
    radius = np.array([small] * 4 + [large] * 4 + [small, small, large, small, small, large])
    counts = np.array([4] * 4 + [10] * 4 + [1, 3, 5, 1, 7, 3])
    depth = np.array([20e-3] * 8 + [1.1e-3, 1.4e-3, 5e-3, 0.7e-3, 2.6e-3, 1e-3])
    phase = np.array([MORTAR] * 13 + [AGGREGATE], dtype=np.int8)
    s = surface_sphere_factors(counts, radius, phase, depth, 0.5)
    assert SURFACE_FACTOR_MAX == 3.0
    assert np.array_equal(s, [1.0] * 8 + [2.0, 2.0, 2.0, 3.0, 4 / 7, 1.0])
    # the 3-bond sphere moved into the next bin: the 1-bond one is alone, 4 / 1 capped;
    # the 3-bond one 4 / 3
    moved = surface_sphere_factors(counts, radius, phase,
                                   np.where(np.arange(14) == 9, 1.6e-3, depth), 0.5)
    assert moved[8] == 3.0 and moved[9] == pytest.approx(4 / 3, rel=1e-15)
    # a small sphere just below its layer (depth 3 mm) is core: 1
    assert surface_sphere_factors(counts, radius, phase,
                                  np.where(np.arange(14) == 12, 3e-3, depth), 0.5)[12] == 1.0
    with pytest.raises(ValueError, match="finite depth"):
        surface_sphere_factors(counts, radius, phase, np.where(depth > 0.01, np.nan, depth), 0.5)


def stretched_pair(s, u):
    """Two equal spheres on the x axis, one bond of stiffness factor s, opened by u."""
    prm = params(rotational_stiffness_factor=0.0)
    x = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0]])
    radius = np.full(2, R)
    phase = np.full(2, MORTAR, dtype=np.int8)
    bonds = BondSet.from_pairs(x, radius, phase, [0], [1])
    bonds.stiffness = np.array([s])
    sim = Simulation(x, radius, phase, bonds, prm, threads=1)
    sim.x[1] = sim.x0[1] + [u, 0.0, 0.0]
    sim.evaluate_forces()
    return sim, prm


@pytest.mark.parametrize("s", [1.0, 1.5, 2.75])
def test_a_compensated_bond_is_s_times_stiffer_and_stronger_and_breaks_at_the_same_opening(s):
    """k_n = s E_b pi R^2 / L0; the onset opening stays sigma_t L0 / E_b, so the
    bond carries s sigma_t pi R^2 at it; the stored energy is s k_n u^2 / 2 and
    the critical time step sqrt(m / (s k_n)) (the axial mode, as in
    test_dynamics)."""
    fam = params().families[0]
    l0 = 2 * R
    kn = fam.modulus * math.pi * R ** 2 / l0
    u_t = fam.tensile_strength * l0 / fam.modulus
    sim, prm = stretched_pair(s, 0.999 * u_t)
    assert sim.bond_state[0] == kernels.BOND_INTACT
    assert -sim.force[1, 0] == pytest.approx(s * kn * 0.999 * u_t, rel=1e-9)
    assert -sim.force[1, 0] / (math.pi * R ** 2) == pytest.approx(
        s * 0.999 * fam.tensile_strength, rel=1e-9)
    assert sim.elastic_energy() == pytest.approx(0.5 * s * kn * (0.999 * u_t) ** 2, rel=1e-9)
    m = 4.0 / 3.0 * math.pi * R ** 3 * helpers.RHO
    assert sim.dt == pytest.approx(prm.dt_safety * math.sqrt(m / (s * kn)), rel=1e-12)
    sim, _ = stretched_pair(s, 1.001 * u_t)
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION


def test_stiffness_factors_must_be_positive_and_finite():
    x = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0]])
    radius, phase = np.full(2, R), np.full(2, MORTAR, dtype=np.int8)
    for bad in ([0.0], [np.nan], [1.0, 1.0]):
        bonds = BondSet.from_pairs(x, radius, phase, [0], [1])
        bonds.stiffness = np.array(bad)
        with pytest.raises(ValueError, match="stiffness factors"):
            Simulation(x, radius, phase, bonds, params(), threads=1)


def test_a_specimens_mantle_spheres_get_the_factors_and_its_core_and_ends_do_not():
    """On a 7 x 7 x 7 cube of touching spheres inside a cylinder of diameter
    14 r about its axis (the lattice centred on the z axis), the depth below the
    mantle is 7 r - |x_xy|; with compensation off the bonds have no factors,
    with it on only spheres within (1 + gamma) r + gamma r of the mantle get
    them: the end faces' spheres (z outermost, deep below the mantle) keep 1."""
    x, radius, phase, _, g = cube()
    x[:, :2] -= 7 * R
    packing = Packing(x, radius, phase)
    specimen = Specimen(0.0, 14 * R, 14 * R)
    depth = mantle_depth(x, specimen.diameter)
    assert depth[0] == pytest.approx(7 * R - math.hypot(6 * R, 6 * R))
    off = specimen_bonds(packing, params(gamma=0.1), specimen)
    assert off.stiffness is None
    on = specimen_bonds(packing, params(gamma=0.1, surface_compensation=True), specimen)
    s = surface_sphere_factors(bonds_per_particle(len(x), on), radius, phase, depth, 0.1)
    assert np.array_equal(on.stiffness, 0.5 * (s[on.i] + s[on.j]))
    surface = depth < 1.2 * R
    assert np.all(s[~surface] == 1.0) and np.any(s[surface] > 1.0)
    # a sphere in the middle of an end face: 5 bonds, but it is not at the mantle
    middle_of_end = (g[:, 0] == 3) & (g[:, 1] == 3) & (g[:, 2] == 0)
    assert bonds_per_particle(len(x), on)[middle_of_end] == 5 and s[middle_of_end] == 1.0
    assert np.array_equal(off.i, on.i) and np.array_equal(off.strength, on.strength)


def material_file(tmp_path, value=None):
    data = yaml.safe_load(DEFAULT_MATERIAL.read_text())
    if value is None:
        del data["bonds"]["surface_compensation"]
    else:
        data["bonds"]["surface_compensation"] = value
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_default_concrete_has_it_on_and_a_file_without_the_key_has_it_off(tmp_path):
    # on in configs/concrete.yaml since 2026-12-21 (docs/calibration.md, "The
    # default with the surface compensation"); the core's own default is off
    assert load_material().data["bonds"]["surface_compensation"] == 1
    assert load_material().model_parameters().surface_compensation is True
    assert ModelParameters().surface_compensation is False
    # a file from before the key means 0, and resolves like one that says so
    before = load_material(material_file(tmp_path))
    assert before.data == load_material(material_file(tmp_path, 0)).data
    assert before.model_parameters().surface_compensation is False
    on = load_material(material_file(tmp_path, 1))
    assert on.model_parameters().surface_compensation is True
    assert on.data == load_material().data
    with pytest.raises(ConfigError, match="bonds.surface_compensation"):
        load_material(material_file(tmp_path, 2))


def test_compensation_is_a_new_run_and_off_is_the_old_one(tmp_path):
    study = tmp_path / "s.yaml"
    body = {"name": "s", "specimen": {"diameter_mm": [30], "aspect_ratio": [2]},
            "loading": {"end_friction": [0.2]}, "replicates": 1}
    ids = []
    for value in (None, 0, 1):
        study.write_text(yaml.safe_dump({**body, "material": str(material_file(tmp_path, value))}))
        s = load_study(study)
        ids.append(s.runs[0].run_id(s.material))
    assert ids[0] == ids[1] != ids[2]
