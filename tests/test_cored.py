"""Cored specimens beside cast ones (issue 16, section 2): the coring, its cache
key and run ids, the wall-layer figures, the capped ends, and bad input."""

import dataclasses
import math

import numpy as np
import pytest
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import ConfigError, Grading, load_material
from dem_size.config.study import RunSpec, load_study
from dem_size.core.params import AGGREGATE, MORTAR
from dem_size.specimen.cache import cache_paths, packing_key
from dem_size.specimen.generate import (CORING_MARGIN, core_cylinder, coring_mould,
                                        pack_cylinder)
from dem_size.specimen.packing import Packing
from dem_size.specimen.wall_layer import wall_layer

from test_study import BASE, ROOT, write

SMALL = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))
D, H = 0.012, 0.012
# a short growth and relaxation: these tests are about the cut, not the packing's quality
QUICK = {"growth_stages": 6, "steps_per_stage": 100, "relax_steps": 500, "max_removals": 0,
         "threads": 1}


@pytest.fixture(scope="module")
def cored():
    return core_cylinder(D, H, SMALL, seed=3, **QUICK)


def test_the_coring_mould_is_two_largest_aggregates_wider_and_higher():
    mould_d, mould_h, margin = coring_mould(D, H, SMALL)
    assert margin == pytest.approx(CORING_MARGIN * 5e-3)
    assert mould_d - D >= 2 * 5e-3 - 1e-15 and mould_h - H >= 2 * 5e-3 - 1e-15


def test_a_cored_specimen_is_the_mould_packing_cut_by_centres(cored):
    packing, report = cored
    x, r = packing.x, packing.radius
    # every centre inside the target cylinder, every sphere between the end planes
    assert np.all(np.hypot(x[:, 0], x[:, 1]) < D / 2)
    assert np.all((x[:, 2] - r >= 0) & (x[:, 2] + r <= H))
    # and the drill goes through the bulk: some spheres reach beyond the mantle
    assert np.any(np.hypot(x[:, 0], x[:, 1]) + r > D / 2)
    # exactly the particles of the larger mould's packing (same seed) whose
    # centres lie inside the mantle and spheres between the cuts, shifted by the
    # margin
    mould_d, mould_h, margin = coring_mould(D, H, SMALL)
    big, _ = pack_cylinder(mould_d, mould_h, SMALL, 3, **QUICK)
    z = big.x[:, 2] - margin
    inside = ((np.hypot(big.x[:, 0], big.x[:, 1]) < D / 2) & (z - big.radius >= 0)
              & (z + big.radius <= H))
    assert np.count_nonzero((np.hypot(big.x[:, 0], big.x[:, 1]) < D / 2) & (z > 0)
                            & (z < H)) > len(packing)  # the saw took the spheres it cut
    assert len(packing) == int(np.count_nonzero(inside)) == report.n_particles
    assert np.array_equal(np.sort(packing.radius), np.sort(big.radius[inside]))
    volume = 4 / 3 * math.pi * np.sum(packing.radius ** 3)
    assert report.solid_fraction == pytest.approx(volume / (math.pi * D ** 2 / 4 * H))


def test_coring_is_deterministic(cored):
    again, _ = core_cylinder(D, H, SMALL, seed=3, **QUICK)
    packing, _ = cored
    assert np.array_equal(packing.x, again.x)
    assert np.array_equal(packing.radius, again.radius)
    assert np.array_equal(packing.phase, again.phase)


def test_cored_packings_have_their_own_cache_key_and_cast_keys_are_unchanged():
    cast = packing_key(0.03, 0.06, SMALL, 0)
    cored = packing_key(0.03, 0.06, SMALL, 0, "cored")
    assert "preparation" not in cast and cored["preparation"] == "cored"
    assert cache_paths(cast)[0] != cache_paths(cored)[0]
    # the D 30 x 60 mm seed 0 packing of the default grading (every material file
    # here has the same), as keyed before there
    # was a preparation (computed on commit aa1c0d3): cast runs find it again
    # (generator version 1's: version 2, the default since, has its own key)
    study = load_study(ROOT / "studies" / "size_effect_30_60.yaml")
    key = packing_key(0.03, 0.06, study.material.grading(), 0, generator="1")
    assert cache_paths(key)[0].name == "c671acd0204858d29567.csv"
    assert cache_paths(packing_key(0.03, 0.06, study.material.grading(), 0))[0] != \
        cache_paths(key)[0]


def test_cast_run_ids_are_unchanged_and_cored_ones_differ(monkeypatch):
    import dem_size.config.study as study_module
    study = load_study(ROOT / "studies" / "quick.yaml")
    today = [r.run_id(study.material) for r in study.runs]
    # (model version 5 changed the order of the force sums, and so every id: the
    # pins below are of model version 4 and the packing generator's version 1,
    # which the id function must still give)
    monkeypatch.setattr(study_module, "MODEL_VERSION", "4")
    study = dataclasses.replace(study, runs=tuple(dataclasses.replace(r, generator="1")
                                                  for r in study.runs))
    # the ids of studies/quick.yaml at model version 4 with the bonds'
    # strength_weibull_modulus, pinned: a cast run's id has no preparation in it,
    # so it must not move when preparations are added or changed. Against the
    # concrete of issue 7 (the default when they were pinned) ...
    issue7 = load_material(ROOT / "configs" / "concrete_issue7.yaml")
    assert [r.run_id(issue7) for r in study.runs] == [
        "4eee9cd7f99ced7e", "66aab64c79850435", "d0c7695a91596d6d", "cfa33aaf6b333fc8",
        "2ed8ba24286b5915", "d026581d35382a32", "f47fd23847956f56", "855635149e94e03a"]
    # ... against issue 18's calibration without the surface compensation (the
    # default until 2026-12-21), a new material ...
    uncompensated = load_material(None, {"bonds.surface_compensation": 0})
    assert [r.run_id(uncompensated) for r in study.runs] == [
        "675a485112844737", "a5f1ad5c28282230", "0884bd01b3d3e63f", "ec7323d98e881247",
        "d88eb6165ab3ff2e", "8938b0bd089e714c", "e045aaa950304609", "ba18d9840a6c60b6"]
    # ... and against today's default, with it, another
    assert [r.run_id(study.material) for r in study.runs] == [
        "247768cb53093000", "b84559f964b71769", "e2d536067afca88c", "dcb75695dab53592",
        "8314bb3473272c57", "acf82ff191a39cdf", "5293c4e8c87299df", "e6f3b0c256e0e6cd"]
    # a new model version is a new run, every one of them
    assert not set(today) & {r.run_id(study.material) for r in study.runs}
    run = study.runs[0]
    assert run.preparation == "cast"
    assert "preparation" not in run.resolved(study.material)["specimen"]
    cored = RunSpec(run.diameter_mm, run.aspect_ratio, run.end_friction, run.seed,
                    run.transits_to_peak, "cored")
    assert cored.run_id(study.material) != run.run_id(study.material)


def test_a_study_lists_preparations_like_the_other_variables(tmp_path):
    data = dict(BASE, specimen={**BASE["specimen"], "preparation": ["cast", "cored"]})
    study = load_study(write(tmp_path, data))
    assert len(study.runs) == 2 * 3 * 2 * 2 * 3
    assert {r.preparation for r in study.runs} == {"cast", "cored"}
    ids = [r.run_id(study.material) for r in study.runs]
    assert len(set(ids)) == len(ids)
    # without the key every run is cast, with the ids it always had
    plain = load_study(write(tmp_path, BASE, "plain.yaml"))
    cast = [r.run_id(study.material) for r in study.runs if r.preparation == "cast"]
    assert cast == [r.run_id(plain.material) for r in plain.runs]


@pytest.mark.parametrize("value, words", [("drilled", "'drilled'"), ([], "empty list"),
                                          (["cast", "cast"], "twice"), (3, "3")])
def test_an_unknown_preparation_is_refused_naming_file_and_key(tmp_path, value, words):
    data = dict(BASE, specimen={**BASE["specimen"], "preparation": value})
    path = write(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        load_study(path)
    message = str(err.value)
    assert str(path) in message and "'specimen.preparation'" in message and words in message


def test_the_command_line_refuses_a_bad_preparation(tmp_path):
    out = tmp_path / "r.h5"
    res = CliRunner().invoke(main, ["simulate", "--diameter-mm", "30", "--aspect-ratio", "2",
                                    "--preparation", "drilled", "--out", str(out)])
    assert res.exit_code == 2 and "--preparation" in res.output and not out.exists()
    packing = tmp_path / "p.csv"
    packing.write_text("x,y,z,radius,phase\n")
    res = CliRunner().invoke(main, ["simulate", "--packing", str(packing), "--preparation",
                                    "cored", "--out", str(out)])
    assert res.exit_code != 0 and "--preparation" in res.output and not out.exists()


def test_wall_layer_figures_of_a_hand_built_packing():
    mm = 1e-3
    # a 20 mm x 10 mm cylinder, d_max 4 mm: layer 1 mm, core 2 mm or more inside
    # the mantle, both over the 8 mm between the two end layers
    rows = [((9.5, 0, 5), 0.5, AGGREGATE),   # A wall, bonded to G
            ((9.5, 0, 5.9), 0.5, MORTAR),    # G wall (gap -0.1 mm: overlapping)
            ((-9.4, 0, 5), 0.5, MORTAR),     # B wall, no bond
            ((0, 0, 4), 1.0, AGGREGATE),     # C core, touching D
            ((0, 0, 6), 1.0, MORTAR),        # D core, 0.5 mm from E: |d| / (r + r) = 1.25
            ((0, 0, 8.5), 1.0, MORTAR),      # E core (1.5 mm below the top)
            ((0, 5, 0.5), 0.5, MORTAR)]      # F in the bottom end layer: neither
    packing = Packing(np.array([r[0] for r in rows], float) * mm,
                      np.array([r[1] for r in rows]) * mm,
                      np.array([r[2] for r in rows], dtype=np.int8))
    got = wall_layer(packing, 20 * mm, 4 * mm, gamma=0.5, z_ends=(0.0, 10 * mm))
    assert got["wall_layer_mm"] == pytest.approx(1.0)
    # wall: 3 spheres of r 0.5 mm (pi / 6 mm^3 each) in pi (10^2 - 9^2) 8 = 152 pi mm^3
    assert got["wall_solid_fraction"] == pytest.approx(0.5 / 152)
    # core: 3 spheres of r 1 mm (4 pi / 3 each) in pi 8^2 8 = 512 pi mm^3
    assert got["core_solid_fraction"] == pytest.approx(4 / 512)
    assert got["wall_bonds_per_particle"] == pytest.approx(2 / 3)   # A 1, G 1, B 0
    assert got["core_bonds_per_particle"] == pytest.approx(4 / 3)   # C 1, D 2, E 1
    assert got["wall_aggregate_fraction"] == pytest.approx(1 / 3)
    assert got["core_aggregate_fraction"] == pytest.approx(1 / 3)
    # end layers: F alone, pi / 6 mm^3 in 2 x 1 mm x pi 10^2
    assert got["end_solid_fraction"] == pytest.approx(1 / 1200)


def test_capped_ends_move_rigidly_and_measure_their_own_approach():
    from dem_size.config.loading import Loading
    from dem_size.core import Simulation, create_bonds
    from dem_size.experiment.compression import CappedCompression
    from dem_size.experiment.protocol import Specimen

    from helpers import lattice, params

    x, r, phase = lattice((3, 3, 6))  # r 1 mm, spacing 2.1 mm: 6 layers, 11.5 mm high
    packing = Packing(x, r, phase)
    test = CappedCompression(Loading(), packing)
    # the caps are the layers whose surfaces reach within a mean radius of the ends
    assert test.bottom.sum() == 9 and test.top.sum() == 9
    assert np.all(x[test.bottom, 2] == x[:, 2].min()) and np.all(x[test.top, 2] == x[:, 2].max())
    prm = params()
    sim = Simulation(x, r, phase, create_bonds(x, r, phase, prm.gamma), prm, threads=1)
    zb, zt = packing.bounds_z()
    specimen = Specimen(zb, zt, 6.3e-3)
    test.start(sim, specimen, c_p=2000.0)
    assert test.tare == pytest.approx(0.0, abs=1e-9)  # an unstressed lattice presses on nothing
    speed, steps = 0.01, 200
    test.drive(sim, speed)
    sim.run(steps)
    strain, top, bottom = test.measure(sim, specimen)
    # each cap moved speed x steps x dt towards the other, exactly
    assert strain == pytest.approx(2 * speed * steps * sim.dt / (zt - zb), rel=1e-9)
    assert top > 0 and bottom > 0  # the column, shortened, pushes both caps back


def test_a_run_records_its_preparation_and_wall_layer(tmp_path):
    from dem_size.batch.execute import specimen_attrs
    from dem_size.config.material import load_material

    material = load_material(None, {"grading.aggregate_diameters_mm": [3.0, 5.0],
                                    "grading.mortar_diameters_mm": [1.6, 2.4]},
                             override_source="test")
    packing, _ = core_cylinder(D, H, material.grading(), seed=3, **QUICK)
    attrs = specimen_attrs(packing, D, H, material, "cored")
    assert attrs["preparation"] == "cored"
    assert attrs == {"preparation": "cored",
                     **wall_layer(packing, D, 5e-3, material.model_parameters().gamma,
                                  (0.0, H))}
    assert 0 < attrs["wall_solid_fraction"] < 1 and 0 < attrs["core_solid_fraction"] < 1


def test_an_older_run_file_without_the_wall_layer_is_complete_and_cast(tmp_path):
    from dem_size.store.runfile import run_file_problem
    from dem_size.store.summary import WALL_COLUMNS, collect

    from test_hostile_input import synthetic_run

    (tmp_path / "runs").mkdir()
    path = synthetic_run(tmp_path / "runs" / "0123456789abcdef.h5")
    assert run_file_problem(path) is None
    table = collect(tmp_path)
    row = table.iloc[0]
    assert row["status"] == "done" and row["preparation"] == "cast"
    assert all(math.isnan(row[k]) for k in WALL_COLUMNS)


def test_pack_makes_and_caches_a_cored_packing(tmp_path, monkeypatch):
    from dem_size.specimen import generate
    from dem_size.specimen.packing import read_packing_csv

    # the short growth of QUICK (a full packing of this narrow mould takes minutes)
    full = generate.pack_cylinder
    monkeypatch.setattr(generate, "pack_cylinder",
                        lambda *a, **kw: full(*a, **{**kw, **QUICK}))

    small = ["--set", "grading.aggregate_diameters_mm=[3.0, 5.0]",
             "--set", "grading.mortar_diameters_mm=[1.6, 2.4]"]
    args = ["pack", "--diameter-mm", "12", "--aspect-ratio", "1", "--seed", "2",
            "--cache-dir", str(tmp_path / "cache"), *small]
    cast = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "cast.csv")])
    cored = CliRunner().invoke(main, [*args, "--preparation", "cored",
                                      "--out", str(tmp_path / "cored.csv")])
    assert cast.exit_code == 0 and cored.exit_code == 0, cast.output + cored.output
    assert len(list((tmp_path / "cache").glob("*.json"))) == 2  # one entry each
    packing = read_packing_csv(tmp_path / "cored.csv")
    x, r = packing.x, packing.radius
    assert np.all(np.hypot(x[:, 0], x[:, 1]) < 6e-3 * (1 + 1e-8))
    assert np.all(x[:, 2] - r >= -1e-11) and np.all(x[:, 2] + r <= 12e-3 + 1e-11)
    assert not np.array_equal(packing.x, read_packing_csv(tmp_path / "cast.csv").x)


def _slab_volume(c, r, z1, z2):
    """The volume of the sphere of centre height c and radius r between the planes z1 < z2."""
    a, b = max(z1, c - r), min(z2, c + r)
    if b <= a:
        return 0.0
    return math.pi * (r * r * (b - a) - ((b - c) ** 3 - (a - c) ** 3) / 3.0)


def test_the_volume_of_a_sphere_within_a_cylinder_by_hand():
    from dem_size.specimen.wall_layer import _lens_area, volume_within_circles

    # two unit circles a radius apart overlap in 2 pi / 3 - sqrt(3) / 2
    assert _lens_area(np.array([1.0]), np.array([1.0]), np.array([1.0]))[0] == pytest.approx(
        2 * math.pi / 3 - math.sqrt(3) / 2, rel=1e-12)
    # a disk wholly inside, a circle wholly inside the disk, apart
    np.testing.assert_allclose(_lens_area(np.array([1.0, 3.0, 1.0]), np.array([2.0, 0.5, 5.0]),
                                          np.array([4.0, 1.0, 2.0])),
                               [math.pi, math.pi, 0.0], rtol=1e-12)
    # a sphere on the axis: within rho < r lies 4 pi / 3 (r^3 - (r^2 - rho^2)^(3/2)), the
    # sphere less its napkin ring; within rho >= r all of it
    r, rho = 2.0, np.array([0.5, 1.0, 1.5, 1.9, 2.0, 3.0])
    v = 4 * math.pi / 3 * r ** 3
    exact = 4 * math.pi / 3 * (r ** 3 - np.maximum(r * r - rho ** 2, 0.0) ** 1.5)
    got = volume_within_circles(np.array([0.0]), np.array([r]), rho)[0]
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-3 * v)  # a kink in the sections
    # a sphere off the axis, wholly inside: all of it
    assert volume_within_circles(np.array([5.0]), np.array([r]), np.array([7.0]))[0, 0] == \
        pytest.approx(v, rel=1e-9)
    # ... and cut by circles, as at a mould's wall: against an independent integral, over
    # the height and the radius rho' about the axis of the angle the section spans there,
    # 2 acos((rho'^2 + d^2 - a^2) / (2 rho' d)), by the midpoint rule on 2,000 x 2,000 cells
    d, circles = 30.0, np.array([28.5, 29.0, 30.0, 31.0, 31.5])
    n = 2000
    z = -r + (np.arange(n) + 0.5) * (2 * r / n)
    a2 = r * r - z * z
    ref = []
    for c in circles:
        lo = d - r
        q = lo + (np.arange(n) + 0.5) * ((c - lo) / n)  # rho' from the sphere's nearest to c
        cos = (q[None, :] ** 2 + d * d - a2[:, None]) / (2 * q[None, :] * d)
        span = np.where(cos < -1, 2 * math.pi, 2 * np.arccos(np.clip(cos, -1, 1)))
        ref.append(np.sum(span * q[None, :]) * (c - lo) / n * (2 * r / n))
    got = volume_within_circles(np.array([d]), np.array([r]), circles)[0]
    np.testing.assert_allclose(got, ref, rtol=0, atol=2e-4 * v)
    # no circle below radius 0, a single radius as a number
    assert volume_within_circles(np.array([0.0]), np.array([1.0]), np.array([-0.5]))[0, 0] == 0.0
    assert volume_within_circles(np.array([0.0]), np.array([1.0]), 3.0).shape == (1, 1)


def test_depth_profile_takes_each_sphere_in_slabs_by_hand():
    from dem_size.specimen.wall_layer import depth_profile

    mm = 1e-3
    edges = np.arange(0.0, 5.01, 1.0) * mm
    D, H = 400 * mm, 40 * mm
    # A: an aggregate 2.5 mm above the bottom, B: mortar 2.5 mm below the top (both deep
    # below the mantle), C: mortar 2.5 mm below the mantle at mid-height, E: in the bulk
    # F: a corner sphere, 2.5 mm from the mantle and the bottom (in neither profile nor
    # the bulk); G: mortar poking 1 mm through the bottom plane (only what lies above it)
    rows = [((0, 0, 2.5), 2.0, AGGREGATE), ((10, 0, 37.5), 2.0, MORTAR),
            ((197.5, 0, 20), 2.0, MORTAR), ((-50, 0, 20), 1.5, AGGREGATE),
            ((0, -197.5, 2.5), 2.0, AGGREGATE), ((0, 50, 1.0), 2.0, MORTAR)]
    packing = Packing(np.array([r[0] for r in rows], float) * mm,
                      np.array([r[1] for r in rows]) * mm,
                      np.array([r[2] for r in rows], dtype=np.int8))
    got = depth_profile(packing, D, H, edges)
    r = 2.0 * mm
    slabs = np.array([_slab_volume(2.5 * mm, r, a, a + mm) for a in edges[:-1]])
    g = np.array([_slab_volume(1.0 * mm, r, a, a + mm) for a in edges[:-1]])
    end_v = 2 * math.pi * (200 * mm - 5 * mm) ** 2 * mm  # both ends, deeper than 5 mm in
    # A and B alike, and G above the plane: A's and B's slabs and G's over the slab volume
    np.testing.assert_allclose(got["end_solid"], (2 * slabs + g) / end_v, rtol=1e-9)
    assert np.sum(g) < 4 / 3 * math.pi * r ** 3  # G's part below the plane is not counted
    # the aggregate share: A's slab over A's, B's and G's
    np.testing.assert_allclose(got["end_aggregate"], slabs / (2 * slabs + g), rtol=1e-9)
    # C: annuli of a radius 100 times its own are its slabs to within 1 %, and
    # the five hold all of it
    radial_v = math.pi * ((200 * mm - edges[:-1]) ** 2 - (200 * mm - edges[1:]) ** 2) * (H - 10 * mm)
    np.testing.assert_allclose(got["radial_solid"], slabs / radial_v, rtol=0.01)
    assert np.sum(got["radial_solid"] * radial_v) == pytest.approx(4 / 3 * math.pi * r ** 3,
                                                                   rel=1e-4)
    np.testing.assert_allclose(got["radial_aggregate"], 0.0, atol=1e-12)
    # E alone in the bulk, its whole volume, all of it aggregate
    bulk_v = math.pi * (195 * mm) ** 2 * (H - 10 * mm)
    assert got["bulk_solid"] == pytest.approx(4 / 3 * math.pi * (1.5 * mm) ** 3 / bulk_v, rel=1e-12)
    assert got["bulk_aggregate"] == 1.0
    # an empty bin gives NaN for its share, a profile deeper than the cylinder allows is refused
    far = Packing(np.array([[0.0, 0.0, 20 * mm]]), np.array([1e-3]), np.array([MORTAR], np.int8))
    empty = depth_profile(far, D, H, edges)
    assert np.all(empty["end_solid"] == 0) and np.all(np.isnan(empty["end_aggregate"]))
    with pytest.raises(ValueError, match="leaves no bulk"):
        depth_profile(far, 8 * mm, H, edges)
    with pytest.raises(ValueError, match="increase from 0"):
        depth_profile(far, D, H, edges[1:])
