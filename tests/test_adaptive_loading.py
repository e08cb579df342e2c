"""The adaptive loading rate (issue 17): the unbalanced-force ratio against
scenes whose every force is known, the rate law's response, a small run that
follows it and repeats itself, and the tolerance key's checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import ConfigError, Grading, load_material
from dem_size.config.loading import Loading
from dem_size.config.study import RunSpec, load_study
from dem_size.core import MORTAR, BondSet, Simulation, kernels
from dem_size.experiment.compression import run_compression
from dem_size.experiment.protocol import AdaptiveRate
from dem_size.specimen.generate import pack_cylinder
from dem_size.store.runfile import write_run

from helpers import E_MORTAR, bond_stiffness, params

SMALL = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))
R = 1e-3


def chain(u: float) -> Simulation:
    """Three spheres on the x axis, bonded 0-1 and 1-2, the outer two then
    pulled out by u each: both bonds carry k_n u, the middle sphere is in
    equilibrium and each outer one feels k_n u."""
    x = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0], [4 * R, 0.0, 0.0]])
    radius = np.full(3, R)
    phase = np.full(3, MORTAR, dtype=np.int8)
    sim = Simulation(x, radius, phase, BondSet.from_pairs(x, radius, phase, [0, 1], [1, 2]),
                     params(), threads=1)
    sim.x[0, 0] -= u
    sim.x[2, 0] += u
    sim.evaluate_forces()
    return sim


def test_unbalanced_force_ratio_of_a_stretched_chain_is_two_thirds():
    u = 1e-7  # strain 5e-5, under the bonds' 1.7e-4 at sigma_t
    sim = chain(u)
    kn = bond_stiffness(params(), R, 2 * R)[0]
    total, count = kernels.interaction_force_sum(sim._particles(), sim._live_bonds(),
                                                 sim._pairs(), sim._law())
    assert count == 2
    assert total == pytest.approx(2 * kn * u, rel=1e-9)
    # mean |F| on a particle (k_n u, 0, k_n u) / 3 over the mean bond force k_n u
    assert sim.unbalanced_force_ratio() == pytest.approx(2.0 / 3.0, rel=1e-9)


def test_unbalanced_force_ratio_of_two_touching_spheres_is_one():
    delta = 1e-6
    x = np.array([[0.0, 0.0, 0.0], [2 * R - delta, 0.0, 0.0]])
    radius = np.full(2, R)
    phase = np.full(2, MORTAR, dtype=np.int8)
    sim = Simulation(x, radius, phase, BondSet.from_pairs(x, radius, phase, [], []),
                     params(), threads=1)
    kn = math.pi * R ** 2 / (2 * R / E_MORTAR)  # the two spheres' springs in series
    total, count = kernels.interaction_force_sum(sim._particles(), sim._live_bonds(),
                                                 sim._pairs(), sim._law())
    assert count == 1 and total == pytest.approx(kn * delta, rel=1e-9)
    assert sim.unbalanced_force_ratio() == pytest.approx(1.0, rel=1e-9)


def test_unbalanced_force_ratio_is_zero_at_rest_and_ignores_held_particles():
    sim = chain(0.0)
    assert sim.unbalanced_force_ratio() == 0.0
    sim = chain(1e-7)
    sim.hold(np.array([True, False, True]), (0.0, 0.0, 0.0))
    # only the middle sphere is free, and it is in equilibrium
    assert sim.unbalanced_force_ratio() == pytest.approx(0.0, abs=1e-9)


def test_rate_law_lowers_the_speed_over_the_tolerance_and_raises_it_under():
    law = AdaptiveRate(tolerance=0.01, floor=0.25, cap=4.0)
    assert law.factor == 4.0  # it starts at the elastic speed of the fixed rate
    assert law.update(0.0) == 4.0  # and never goes past it
    assert law.update(0.04) == pytest.approx(2.0)  # sqrt(0.01 / 0.04) = 1/2
    assert law.update(0.01 / 1.21) == pytest.approx(2.2)  # sqrt(1.21) = 1.1
    assert law.update(0.01 / 100) == pytest.approx(2.75)  # at most 1.25 per interval
    assert law.update(100.0) == pytest.approx(1.375)  # at least 1/2
    for _ in range(5):
        law.update(1.0)
    assert law.factor == 0.25  # the floor
    assert law.update(0.01) == 0.25  # at the tolerance: unchanged
    assert law.steps(100) == 400 and AdaptiveRate(0.01, 0.25, 4.0).steps(100) == 25
    assert list(law.curve()["rate_factor"][:3]) == [4.0, 4.0, 2.0]


def test_rate_law_refuses_a_floor_above_the_cap():
    with pytest.raises(ValueError, match="floor"):
        AdaptiveRate(0.01, 5.0, 4.0)


@pytest.fixture(scope="module")
def small_specimen():
    packing, _ = pack_cylinder(0.015, 0.030, SMALL, seed=0, threads=1)
    return packing


@pytest.fixture(scope="module")
def adaptive_runs(small_specimen):
    prm = load_material(None, {"numerics.unbalanced_force_tolerance": 0.02}).model_parameters()
    loading = Loading(transits_to_peak=40, rate="adaptive")
    return [run_compression(small_specimen, prm, loading, threads=1, diameter=0.015)
            for _ in range(2)]


def test_a_run_follows_the_rate_law_within_its_bounds(adaptive_runs):
    res = adaptive_runs[0]
    r, f = res.curve["unbalanced_force_ratio"], res.curve["rate_factor"]
    assert r.shape == f.shape == res.curve["stress_mpa"].shape
    assert f[0] == 4.0 and np.all((f >= 0.5) & (f <= 4.0))
    tol = 0.02
    # the factor is held at the cap during the start ramp, then after each
    # sample moves as the law says, from the ratio measured
    held = int(np.argmax(f != 4.0))
    assert held >= 1 and np.all(f[:held] == 4.0)
    law = AdaptiveRate(tol, 0.5, 4.0)
    for k in range(held - 1, len(r) - 1):
        assert f[k] == law.factor
        law.update(r[k])
        if r[k] > tol and f[k] > 0.5:
            assert f[k + 1] < f[k]
        if r[k] < tol and f[k] < 4.0:
            assert f[k + 1] > f[k]
    # it ran both ways: slowed down somewhere and sped up again somewhere
    assert np.any(np.diff(f) < 0) and np.any(np.diff(f) > 0)
    # the samples fall every fixed platen displacement: the interval's steps
    # are the set rate's over the factor
    steps = np.diff(res.curve["step"])
    interval = res.attrs["output_interval_steps"]
    assert np.array_equal(steps, np.maximum(1, np.round(interval / f[1:])).astype(int))
    assert res.attrs["loading_rate"] == "adaptive"
    assert res.attrs["unbalanced_force_tolerance"] == tol
    assert res.attrs["peak_stress_mpa"] > 0


def test_same_inputs_give_the_same_adaptive_run(adaptive_runs):
    a, b = adaptive_runs
    for k in a.curve:
        assert np.array_equal(a.curve[k], b.curve[k]), k
    assert a.attrs["steps"] == b.attrs["steps"]


def test_the_fixed_rate_adds_nothing(small_specimen):
    prm = load_material(None).model_parameters()
    res = run_compression(small_specimen, prm, Loading(transits_to_peak=10, strain_limit=4e-4),
                          threads=1, diameter=0.015)
    assert "rate_factor" not in res.curve and "loading_rate" not in res.attrs


@pytest.mark.parametrize("value, words", [(0, "a number in (0, 1)"), (-0.01, "(0, 1)"),
                                          (1.5, "(0, 1)"), ("tight", "(0, 1)"),
                                          (True, "(0, 1)")])
def test_bad_tolerances_are_refused_with_the_key_named(value, words):
    with pytest.raises(ConfigError) as exc:
        load_material(None, {"numerics.unbalanced_force_tolerance": value})
    msg = str(exc.value)
    assert "'numerics.unbalanced_force_tolerance'" in msg and words in msg
    assert "concrete.yaml" in msg


def test_a_material_file_without_the_tolerance_gets_the_default(tmp_path):
    data = load_material(None).data
    del data["numerics"]["unbalanced_force_tolerance"]
    path = tmp_path / "old.yaml"
    path.write_text(yaml.safe_dump(data))
    assert load_material(path).model_parameters().unbalanced_force_tolerance == 0.01


def test_only_the_adaptive_rate_changes_a_run_id(tmp_path):
    mat = load_material(None)
    fixed = RunSpec(30.0, 2.0, 0.2, 0, 240.0)
    resolved = fixed.resolved(mat)
    assert "rate" not in resolved["loading"] and "min_rate_factor" not in resolved["loading"]
    assert "unbalanced_force_tolerance" not in resolved["material"]["numerics"]
    # the tolerance only counts where it is read
    other = load_material(None, {"numerics.unbalanced_force_tolerance": 0.02})
    assert fixed.run_id(other) == fixed.run_id(mat)
    adaptive = RunSpec(30.0, 2.0, 0.2, 0, 240.0, rate="adaptive")
    assert adaptive.run_id(mat) != fixed.run_id(mat)
    assert adaptive.run_id(other) != adaptive.run_id(mat)
    # a study chooses it with loading.rate, and a bad value names the key
    base = {"name": "t", "specimen": {"diameter_mm": [30], "aspect_ratio": [2]},
            "loading": {"end_friction": [0.2], "rate": "adaptive"}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(base))
    assert [r.rate for r in load_study(p).runs] == ["adaptive"]
    base["loading"]["rate"] = "quick"
    p.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError, match=r"s\.yaml: 'loading\.rate' must be one of"):
        load_study(p)


def test_simulate_refuses_an_unknown_rate():
    res = CliRunner().invoke(main, ["simulate", "--diameter-mm", "30", "--aspect-ratio", "2",
                                    "--rate", "quick", "--out", "x.h5"])
    assert res.exit_code != 0 and "--rate" in res.output


def test_loading_refuses_an_unknown_rate_and_a_bad_floor():
    with pytest.raises(ValueError, match="rate must be"):
        Loading(rate="quick")
    with pytest.raises(ValueError, match="min_rate_factor"):
        Loading(rate="adaptive", min_rate_factor=0.0)


def test_an_adaptive_run_file_records_its_rate(adaptive_runs, tmp_path):
    from dem_size.batch.execute import run_config
    from dem_size.store.runfile import check_run_file, read_curve

    mat = load_material(None, {"numerics.unbalanced_force_tolerance": 0.02})
    loading = Loading(transits_to_peak=40, rate="adaptive")
    path = write_run(tmp_path / "a.h5", adaptive_runs[0], run_config(mat, {}, loading), 0)
    check_run_file(path)
    curve = read_curve(path)
    assert np.array_equal(curve["rate_factor"], adaptive_runs[0].curve["rate_factor"])
    config = yaml.safe_load(run_config(mat, {}, loading))
    assert config["loading"]["rate"] == "adaptive"
    assert config["material"]["numerics"]["unbalanced_force_tolerance"] == 0.02
    # a fixed-rate run's record has no rate settings (as before there was a choice)
    assert "rate" not in yaml.safe_load(run_config(mat, {}, Loading()))["loading"]
    # a record of unequal length is not a complete run file
    import h5py

    with h5py.File(path, "r+") as f:
        del f["rate_factor"]
        f["rate_factor"] = np.ones(3)
    with pytest.raises(Exception, match="unequal lengths"):
        check_run_file(path)
