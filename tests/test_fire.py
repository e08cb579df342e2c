"""The packing generator's version 2: FIRE (`Simulation.minimize`,
`kernels.run_chunk_fire`) against numbers derived by hand, and the packings it
makes."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from dem_size.batch.estimate import FIRE_STEP_COST, packing_file, packing_steps
from dem_size.config import ConfigError, Grading
from dem_size.config.study import load_study
from dem_size.core import BondSet, ModelParameters, Platens, Simulation, kernels
from dem_size.specimen.cache import packing_key
from helpers import assert_packing_is_dense_contained_and_relaxed
from dem_size.specimen.generate import (FIRE_GENERATOR, GENERATOR_VERSION, GENERATORS,
                                        PACKING_DT_SAFETY, PACKING_PHASES, pack_cylinder)

SMALL = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))
D, H = 0.024, 0.02


def _two_spheres(overlap):
    """Two spheres of radius 1 mm on the axis of a wide packing mould, ``overlap``
    [m] into each other along x; the packing DEM's phases (E = 10 GPa)."""
    r = 1e-3
    x = np.array([[-(r - overlap / 2), 0.0, 0.01], [r - overlap / 2, 0.0, 0.01]])
    prm = ModelParameters(phases=PACKING_PHASES, contact_shear_ratio=0.0, local_damping=0.7,
                          dt_safety=PACKING_DT_SAFETY)
    return Simulation(x, np.full(2, r), np.zeros(2, dtype=np.int8), BondSet.empty(), prm,
                      platens=Platens(0.0, 0.02, 0.0, 0.0, wall_radius=0.01), threads=1,
                      translation_only=True)


def test_fire_update_by_hand():
    state = np.array([1.0, kernels.FIRE_ALPHA_START, 0.0])
    # downhill: the step and the mixing hold for FIRE_N_DELAY steps, then change
    for _ in range(kernels.FIRE_N_DELAY):
        assert not kernels.fire_update(state, 1.0, 10.0, 0.1)
    assert state[kernels.FIRE_DT] == 1.0 and state[kernels.FIRE_ALPHA] == 0.1
    assert not kernels.fire_update(state, 1.0, 10.0, 0.1)
    assert state[kernels.FIRE_DT] == pytest.approx(1.1)
    assert state[kernels.FIRE_ALPHA] == pytest.approx(0.099)
    for _ in range(40):  # the step stops at dt_max
        kernels.fire_update(state, 1.0, 2.0, 0.1)
    assert state[kernels.FIRE_DT] == 2.0
    # uphill (or at rest, power 0): half the step, the mixing from the start
    assert kernels.fire_update(state, 0.0, 2.0, 0.1)
    assert state[kernels.FIRE_DT] == 1.0
    assert state[kernels.FIRE_ALPHA] == kernels.FIRE_ALPHA_START
    assert state[kernels.FIRE_N_POSITIVE] == 0.0
    for _ in range(10):
        kernels.fire_update(state, -1.0, 2.0, 0.1)
    assert state[kernels.FIRE_DT] == 0.1  # not below dt_min


def test_one_fire_step_from_rest_by_hand():
    """From rest the power is 0: the step halves (dt0 / 2), v = dt F / m, and
    the mixing (1 - a) v + a |v| F / |F| leaves it, since v is along F: each
    sphere moves dt^2 k delta / m away from the other, k = pi E r / 2."""
    delta = 1e-5
    sim = _two_spheres(delta)
    x0 = sim.x.copy()
    dt = 0.5 * sim.dt
    sim.minimize(1)
    k = math.pi * 10e9 * 1e-3 / 2.0
    move = dt ** 2 * k * delta / sim.mass[0]
    np.testing.assert_allclose(sim.x[:, 0] - x0[:, 0], [-move, move], rtol=1e-12)
    np.testing.assert_array_equal(sim.x[:, 1:], x0[:, 1:])
    assert sim.step_count == 1
    np.testing.assert_allclose(sim.v[:, 0], [-move / dt, move / dt], rtol=1e-12)


def test_fire_brings_two_overlapping_spheres_to_touch():
    sim = _two_spheres(1e-4)  # 10 % of the radius
    sim.minimize(400)
    gap = np.linalg.norm(sim.x[1] - sim.x[0]) - 2e-3
    # the overlap gone: once apart no force acts, the power is 0 and FIRE stops
    # the spheres (a free sphere keeps no speed), a hair apart
    assert -1e-9 * 1e-3 < gap < 1e-3 * 1e-3
    np.testing.assert_array_equal(sim.force, 0.0)
    assert not sim.v.any()
    assert sim.x[0, 0] == pytest.approx(-sim.x[1, 0], rel=1e-12)  # symmetric


def test_minimize_refuses_what_it_cannot_relax():
    sim = _two_spheres(1e-5)
    prm = ModelParameters(phases=PACKING_PHASES, contact_shear_ratio=0.0, local_damping=0.7)
    other = Simulation(sim.x, sim.radius, sim.phase, BondSet.empty(), prm,
                       platens=Platens(0.0, 0.02, 0.0, 0.0, wall_radius=0.01), threads=1)
    with pytest.raises(ValueError, match="translation_only"):
        other.minimize(1)
    sim.platen_speed = 0.1
    with pytest.raises(ValueError, match="at rest"):
        sim.minimize(1)


@pytest.fixture(scope="module")
def fire_packing():
    return pack_cylinder(D, H, SMALL, seed=11, threads=1, generator=FIRE_GENERATOR)


def test_generator_2_packs_dense_contained_and_relaxed(fire_packing):
    pk, rep = fire_packing
    overlap = assert_packing_is_dense_contained_and_relaxed(pk, rep, D, H, SMALL)
    assert overlap[overlap > 0].mean() < 1e-3  # the mean bound, recomputed
    assert rep.steps < 35200  # generator 1 takes 35,200 steps on this narrow cylinder


def test_generator_2_is_deterministic_on_any_threads(fire_packing):
    pk, _ = fire_packing
    again, _ = pack_cylinder(D, H, SMALL, seed=11, threads=2, generator=FIRE_GENERATOR)
    np.testing.assert_array_equal(pk.x, again.x)
    np.testing.assert_array_equal(pk.radius, again.radius)
    other, _ = pack_cylinder(D, H, SMALL, seed=12, threads=1, generator=FIRE_GENERATOR)
    assert other.x.shape != pk.x.shape or not np.array_equal(other.x, pk.x)
    first, _ = pack_cylinder(D, H, SMALL, seed=11, threads=1, generator="1")
    assert first.x.shape != pk.x.shape or not np.array_equal(first.x, pk.x)


def test_the_cache_keys_the_generator():
    assert GENERATOR_VERSION == FIRE_GENERATOR == "2"  # the default since 2026-12-25
    assert packing_key(D, H, SMALL, 11)["generator_version"] == "2"
    assert packing_key(D, H, SMALL, 11, generator="1")["generator_version"] == "1"
    with pytest.raises(ValueError, match="generator"):
        pack_cylinder(D, H, SMALL, seed=11, threads=1, generator="3")


ROOT = Path(__file__).resolve().parents[1]
STUDY = {"name": "t", "material": str(ROOT / "configs" / "concrete.yaml"),
         "specimen": {"diameter_mm": [50], "aspect_ratio": [2.0]},
         "loading": {"end_friction": [0.2]}, "replicates": 2}


def test_a_study_names_its_generator_and_version_1_keeps_its_ids(tmp_path):
    default = tmp_path / "a.yaml"
    default.write_text(yaml.safe_dump(STUDY))
    one = tmp_path / "b.yaml"
    one.write_text(yaml.safe_dump({**STUDY, "specimen": {**STUDY["specimen"], "generator": 1}}))
    two = tmp_path / "c.yaml"
    two.write_text(yaml.safe_dump({**STUDY, "specimen": {**STUDY["specimen"],
                                                         "generator": "2"}}))
    a, b, c = (load_study(p) for p in (default, one, two))
    ids = [[r.run_id(s.material) for r in s.runs] for s in (a, b, c)]
    assert ids[0] == ids[2]  # version 2 is the default
    assert not set(ids[0]) & set(ids[1])
    assert {r.generator for r in b.runs} == {"1"} and {r.generator for r in a.runs} == {"2"}
    # a run of version 1 has the id it had before there was a choice: its
    # resolved configuration is the one it always was
    assert b.runs[0].resolved(b.material)["packing"] == {"generator_version": "1",
                                                         "solid_fraction": 0.64}
    est = {r.generator: packing_file(r, s.material) for s in (a, b) for r in s.runs[:1]}
    assert est["1"] != est["2"]  # another packing in the cache


@pytest.mark.parametrize("value", [3, "fire", True, [1, 2]])
def test_an_unknown_generator_is_refused_naming_file_and_key(tmp_path, value):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**STUDY, "specimen": {**STUDY["specimen"],
                                                          "generator": value}}))
    with pytest.raises(ConfigError) as err:
        load_study(path)
    assert str(path) in str(err.value) and "'specimen.generator'" in str(err.value)


def test_the_command_lines_generators_are_the_generators():
    from dem_size.cli import calibrate, pack, simulate
    for command in (pack, simulate, calibrate):
        option = next(p for p in command.params if p.name == "generator")
        assert tuple(option.type.choices) == GENERATORS
        # simulate's None is the default version (and refused with --packing FILE)
        assert option.default == (None if command is simulate else GENERATOR_VERSION)


def test_the_plan_counts_version_2s_steps():
    assert packing_steps(20000) == packing_steps(20000, FIRE_GENERATOR)  # the default
    # in version 1's steps: 1,300 at 20,000 particles (the floor), 20,000 x
    # 1.191^-0.95 = 16,926 at 1,191, each x 1.5 for its dearer step
    assert packing_steps(20000, FIRE_GENERATOR) == pytest.approx(1300 * FIRE_STEP_COST)
    assert packing_steps(1191, FIRE_GENERATOR) == pytest.approx(16926 * 1.5, rel=1e-3)
    # against the measured means of 5 seeds (benchmarks/fire): 17,020 and 2,260
    assert packing_steps(1191) / 1.5 == pytest.approx(17020, rel=0.05)
    assert packing_steps(10006) / 1.5 == pytest.approx(2260, rel=0.05)
    assert packing_steps(20000, "1") > 5 * packing_steps(20000)  # 10,780 and 1,950


def test_generator_2s_lists_change_no_number(monkeypatch):
    """FIRE's forces come from the packing DEM's list taken from a wider one:
    every contact is in every list and a pair out of contact adds exact zeros,
    so the packing with the core's list, searched at every rebuild, is the same
    bit for bit, with more searches."""
    from dem_size.specimen import generate
    tiny = (0.016, 0.012)
    fast, fast_report = pack_cylinder(*tiny, SMALL, seed=11, threads=1, generator="2")
    monkeypatch.setattr(generate, "PACKING_LIST_SKIN_RATIO", None)
    monkeypatch.setattr(generate, "PACKING_SEARCH_SKIN_RATIO", None)
    plain, plain_report = pack_cylinder(*tiny, SMALL, seed=11, threads=1, generator="2")
    assert len(fast) > 150
    np.testing.assert_array_equal(fast.x, plain.x)
    np.testing.assert_array_equal(fast.radius, plain.radius)
    assert fast_report == plain_report


def test_generator_2s_packing_is_the_same_on_every_machine(fire_packing):
    """Version 2's bytes, pinned as version 1's are (tests/test_generate.py):
    its sums run in one order on one thread, its powers are the C library's."""
    import hashlib
    pk, report = fire_packing
    digest = hashlib.sha256(np.ascontiguousarray(pk.x).tobytes() + pk.radius.tobytes()
                            + pk.phase.tobytes()).hexdigest()
    # (this narrow 24 x 20 mm cylinder jams: mortar spheres are taken out and
    # it relaxes again, as version 1's 35,200 steps do too)
    assert (len(pk), report.steps) == (909, 22700)
    assert digest == "0145ddea7ebedc2ad956f369b8fa7652ffb5e7656310bb74c41761668f55561c"


def _fire_by_hand(x, v, m, k, reach, state, dt_max, dt_min, n):
    """FIRE on two spheres along x, as docs/model.md states it, in plain Python:
    returns the positions and velocities after n steps and how many were uphill."""
    x, v = list(x), list(v)
    uphill = 0
    for _ in range(n):
        d = x[1] - x[0]
        f = k * (reach - d) if d < reach else 0.0
        force = [-f, f]
        power = force[0] * v[0] + force[1] * v[1]
        if power > 0:
            state[2] += 1
            if state[2] > 5:
                state[0] = min(state[0] * 1.1, dt_max)
                state[1] *= 0.99
        else:
            uphill += 1
            state[2] = 0
            state[0] = max(state[0] * 0.5, dt_min)
            state[1] = 0.1
            x = [xi - 0.5 * state[0] * vi for xi, vi in zip(x, v)]
            v = [0.0, 0.0]
        dt, a = state[0], state[1]
        v = [vi + dt * fi / m for vi, fi in zip(v, force)]
        vv = math.sqrt(sum(vi * vi for vi in v))
        ff = math.sqrt(sum(fi * fi for fi in force))
        if ff > 0:
            v = [(1 - a) * vi + a * vv / ff * fi for vi, fi in zip(v, force)]
        x = [xi + dt * vi for xi, vi in zip(x, v)]
    return x, v, uphill


@pytest.mark.parametrize("steps", [5, 30, 60])
def test_fire_steps_with_their_uphill_restarts_by_hand(steps):
    sim = _two_spheres(1e-4)
    x0 = sim.x[:, 0].copy()
    state = [sim.dt, 0.1, 0.0]
    x, v, uphill = _fire_by_hand(x0, [0.0, 0.0], sim.mass[0], math.pi * 10e9 * 1e-3 / 2.0,
                                 2e-3, state, 2.0 * sim.dt, 0.02 * sim.dt, steps)
    sim.minimize(steps)
    np.testing.assert_allclose(sim.x[:, 0], x, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(sim.v[:, 0], v, rtol=1e-9, atol=1e-15)
    assert sim._fire[kernels.FIRE_DT] == pytest.approx(state[0], rel=1e-12)
    if steps >= 30:
        assert uphill > 1  # the restarts are in it, not only the first step from rest


def test_a_study_records_its_generator_in_each_run_and_the_summary(tmp_path):
    import h5py
    import pandas as pd

    from dem_size.batch.runner import RunOptions, run_study
    from dem_size.store.summary import collect
    small = {"grading.aggregate_diameters_mm": [3, 5], "grading.mortar_diameters_mm": [1.6, 2.4],
             "bonds.mm.moment_factor": 1.0, "bonds.itz.moment_factor": 1.0}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({
        "name": "g", "material": str(ROOT / "configs" / "concrete.yaml"), "overrides": small,
        "specimen": {"diameter_mm": [20], "aspect_ratio": [1.0], "generator": 2},
        "loading": {"end_friction": [0.0], "transits_to_peak": 20}}))
    out = tmp_path / "res"
    outcome = run_study(load_study(path), RunOptions(out=out, cache_dir=str(tmp_path / "c"),
                                                     quiet=True, workers=1))
    assert outcome.done == 1
    table = pd.read_csv(out / "summary.csv", dtype={"generator": str})
    assert list(table["generator"]) == ["2"]
    (run_file,) = (out / "runs").glob("*.h5")
    with h5py.File(run_file, "a") as f:
        assert f.attrs["generator"] == "2"
        del f.attrs["generator"]  # as a file made before there was a choice
    # the plan's spec says which (the study's); without a plan, a file that does
    # not say is of the time before there was a choice: version 1
    assert list(collect(out)["generator"]) == ["2"]
    (out / "plan.json").unlink()
    assert list(collect(out)["generator"]) == ["1"]
