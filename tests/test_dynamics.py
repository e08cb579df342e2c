"""Integration, time step, energy and determinism (MODEL.md section 6)."""

import math

import numpy as np
import pytest

from dem_size.core import (MORTAR, BondSet, InstabilityError, Platens, Simulation,
                           create_bonds, kernels)
import helpers
from helpers import bond_stiffness, family, lattice_sim, params


def excited_lattice(damping, dt_safety, seed=0):
    """An elastic bonded block set vibrating by random velocities and spins."""
    strong = family(tensile_strength=1e9, cohesion=1e10, moment_factor=1.0)
    prm = params(local_damping=damping, dt_safety=dt_safety, families=(strong, strong))
    sim = lattice_sim((4, 4, 4), prm=prm, jitter=0.02, seed=seed)
    assert sim.pair_j.shape[0] == 0
    rng = np.random.default_rng(seed)
    sim.set_velocity(rng.normal(0.0, 1e-3, sim.v.shape), rng.normal(0.0, 1.0, sim.w.shape))
    return sim


# 8. energy --------------------------------------------------------------------------
def test_undamped_bonded_assembly_conserves_energy():
    # leapfrog's energy error is bounded and scales with (omega dt)^2: 4e-4 at
    # dt_safety 0.1, 1.1e-4 at 0.05, 3.4e-5 at 0.025 (measured); no drift
    sim = excited_lattice(damping=0.0, dt_safety=0.025)
    e0 = sim.total_energy()
    assert e0 > 0 and sim.elastic_energy() == 0.0
    energies = []
    for _ in range(100):
        sim.run(100)
        energies.append(sim.total_energy())
    assert sim.step_count == 10_000
    drift = np.abs(np.array(energies) - e0).max() / e0
    assert drift < 1e-4
    assert sim.elastic_energy() > 0.1 * e0  # energy really moved into the bonds


def test_local_damping_only_removes_energy():
    sim = excited_lattice(damping=0.3, dt_safety=0.05)
    e0 = sim.total_energy()
    energies = [e0]
    for _ in range(50):
        sim.run(100)
        energies.append(sim.total_energy())
    energies = np.array(energies)
    assert np.all(np.diff(energies) <= 1e-6 * e0)
    assert energies[-1] < 0.2 * e0


# 9. wave speed ----------------------------------------------------------------------
def test_compression_wave_travels_at_l0_sqrt_kn_over_m():
    n, r = 260, 1e-3
    prm = params(gamma=0.01, dt_safety=0.1)  # gamma 0.01: nearest neighbours only
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * 2 * r
    radius = np.full(n, r)
    phase = np.full(n, MORTAR, dtype=np.int8)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    assert len(bonds) == n - 1
    sim = Simulation(x, radius, phase, bonds, prm, threads=1)
    v = np.zeros((n, 3))
    v[0, 0] = 1e-3  # an impulse at the end of the chain
    sim.set_velocity(v)
    stations = (60, 180)
    history = []
    for _ in range(int(260 / math.sqrt(bond_stiffness(prm, r, 2 * r)[0] / sim.mass[0])
                       / sim.dt)):
        sim.run(1)
        history.append(sim.v[stations, 0].copy())
    history = np.array(history)
    # arrival: the first maximum of the velocity at each station
    arrival = []
    for k in range(2):
        v_k = history[:, k]
        peak = np.flatnonzero((v_k[1:-1] > v_k[:-2]) & (v_k[1:-1] >= v_k[2:])
                              & (v_k[1:-1] > 0.2 * v_k.max()))[0] + 1
        arrival.append(peak * sim.dt)
    speed = (stations[1] - stations[0]) * 2 * r / (arrival[1] - arrival[0])
    kn = bond_stiffness(prm, r, 2 * r)[0]
    assert speed == pytest.approx(2 * r * math.sqrt(kn / sim.mass[0]), rel=0.02)


# 10. critical time step ------------------------------------------------------------
def test_critical_time_step_by_hand_for_a_pair():
    from helpers import bonded_pair
    prm = params()
    sim = bonded_pair(prm=prm)
    kn, ks, kb, kt = bond_stiffness(prm, 1e-3, 2e-3)
    m = sim.mass[0]
    inertia = 0.4 * m * 1e-6
    dt_t = math.sqrt(m / kn)
    dt_r = math.sqrt(inertia / (max(kb, kt) + ks * 1e-6))
    assert sim.dt_crit == pytest.approx(min(dt_t, dt_r), rel=1e-12)
    assert sim.dt == pytest.approx(prm.dt_safety * sim.dt_crit, rel=1e-15)


def compressed_block(dt_safety, threads=1, steps=3000, strain_rate=50.0):
    prm = params(dt_safety=dt_safety, local_damping=0.3)
    sim = lattice_sim((6, 6, 8), prm=prm, platens=True, end_friction=0.3, strain_rate=strain_rate,
                      jitter=0.02, seed=4, aggregate_fraction=0.2, threads=threads)
    sim.run(steps)
    return sim


def test_half_the_critical_step_is_stable():
    sim = compressed_block(0.5)
    assert np.isfinite(sim.x).all()
    assert sim.platen_reactions[0] > 0


def test_three_times_the_critical_step_is_reported_unstable():
    with pytest.raises(InstabilityError, match="dt_safety"):
        compressed_block(3.0)


def test_non_finite_state_is_reported():
    sim = compressed_block(0.5, steps=10)
    sim.v[3, 1] = np.nan
    with pytest.raises(InstabilityError, match="non-finite"):
        sim.run(1)


# determinism ------------------------------------------------------------------------
def breaking_block(threads, chunk_particles=50):
    sim = helpers.breaking_block(threads, chunk_particles)
    sim.run(4000)
    return sim


def test_one_and_two_threads_give_identical_results():
    one = breaking_block(1)
    two = breaking_block(2)
    assert one.chunk_first.shape[0] > 4  # several chunks, buffers overlapping
    assert np.any(one.chunk_end > one.chunk_first[1:])
    assert (one.bond_state != 0).sum() > 20  # bonds broke, broken pairs became contacts
    assert one.n_rebuilds > 1 and one.pair_j.shape[0] > 0
    for name in ("x", "v", "theta", "w", "force", "torque", "bond_kappa", "bond_state",
                 "pair_us", "platen"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)
    np.testing.assert_array_equal(one.break_log().step, two.break_log().step)


def test_same_inputs_same_numbers():
    a = breaking_block(1)
    b = breaking_block(1)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.break_log().position, b.break_log().position)


def test_break_log_records_every_broken_bond_once():
    sim = breaking_block(1)
    log = sim.break_log()
    broken = np.flatnonzero(sim.bond_state != 0)
    assert sorted(log.bond.tolist()) == broken.tolist()
    assert np.all(np.diff(log.step) >= 0)
    assert set(log.mode.tolist()) <= {kernels.BOND_BROKEN_TENSION, kernels.BOND_BROKEN_SHEAR}
    counts = sim.broken_count()
    assert sum(counts.values()) == len(broken)


def test_small_break_log_overflows_without_losing_records():
    weak = family(tensile_strength=0.5e6, cohesion=1.0e6, softening_ratio=1.0)
    prm = params(families=(weak, weak), local_damping=0.2)
    from helpers import lattice
    x, radius, phase = lattice((6, 6, 10), jitter=0.02, seed=5, aggregate_fraction=0.3)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    zb, zt = float((x[:, 2] - radius).min()), float((x[:, 2] + radius).max())
    pl = Platens(zb, zt, speed=100.0 * (zt - zb), end_friction=0.4)
    big = Simulation(x, radius, phase, bonds, prm, platens=pl, threads=1)
    small = Simulation(x, radius, phase, bonds, prm, platens=pl, threads=1, log_capacity=3)
    big.run(4000)
    small.run(4000)
    np.testing.assert_array_equal(big.x, small.x)
    for name in ("step", "bond", "position", "mode"):
        np.testing.assert_array_equal(getattr(big.break_log(), name),
                                      getattr(small.break_log(), name))
    assert len(big.break_log().step) > 3


def test_loading_starts_from_rest_and_stores_the_platen_work():
    sim = compressed_block(0.5, steps=10, strain_rate=0.5)  # stays elastic
    assert sim.initial_energy == 0.0  # no prestress: nothing overlaps at the start
    sim.run(2000)
    assert sim.platen_work > 0
    assert (sim.bond_state != 0).sum() == 0
    # without breaks the work went into elastic and kinetic energy and damping
    stored = sim.elastic_energy() + sim.kinetic_energy()
    assert 0.3 * sim.platen_work < stored <= sim.platen_work * (1 + 1e-6)


def test_infinite_position_stops_with_a_clear_error_not_a_crash():
    sim = compressed_block(0.5, steps=10)
    sim.x[5, 0] = np.inf
    with pytest.raises(InstabilityError, match="non-finite"):
        sim.run(5)


def test_unsorted_or_reversed_bonds_are_refused():
    from helpers import bonded_pair
    sim = bonded_pair()
    bad = BondSet(np.array([1]), np.array([0]), np.array([2e-3]), np.array([1e-3]),
                  np.array([0], dtype=np.int8))
    with pytest.raises(ValueError, match="i < j"):
        Simulation(sim.x0, sim.radius, sim.phase, bad, params())


@pytest.mark.parametrize("kw, key", [({"gamma": 0.0}, "gamma"), ({"dt_safety": -1.0}, "dt_safety"),
                                     ({"local_damping": 1.0}, "local_damping")])
def test_impossible_parameters_are_refused(kw, key):
    with pytest.raises(ValueError, match=key):
        params(**kw)
    with pytest.raises(ValueError, match="softening_ratio"):
        family(softening_ratio=-1.0)
