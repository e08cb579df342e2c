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
def test_time_step_of_a_bonded_pair_is_derived_from_its_axial_mode():
    """Critical time step dt_crit = min_i sqrt(m_i / K_i), K_i the sum of the
    normal stiffnesses on i, derived rather than restated: two equal free
    spheres joined by one bond (no rotational springs, alpha 0.3 so that no
    rotation is stiffer) have K_i = k_n = E_b pi r^2 / (2 r) each, and their
    axial mode has omega^2 = 2 k_n / m. At the default dt_safety 1,
    omega dt = sqrt(2), where the leapfrog step matrix has trace
    2 - (omega dt)^2 = 0 and determinant 1, so M^2 = -I: the opening and its
    rate change sign every 2 steps exactly. A time step 1 % off, or a wrong
    k_n or mass, breaks that by percents."""
    from helpers import bonded_pair
    from dem_size.core import ModelParameters
    prm = params(dt_safety=ModelParameters().dt_safety, rotational_stiffness_factor=0.0,
                 families=(family(shear_ratio=0.3), family()))
    assert prm.dt_safety == 1.0
    r = 1e-3
    sim = bonded_pair(prm=prm)
    m = 4.0 / 3.0 * math.pi * r ** 3 * helpers.RHO
    kn = prm.families[0].modulus * math.pi * r ** 2 / (2 * r)
    assert sim.dt == pytest.approx(math.sqrt(m / kn), rel=1e-12)
    v = np.zeros((2, 3))
    v[:, 0] = [-0.01, 0.01]  # the axial mode only (u = 0 at the start)
    sim.set_velocity(v)
    # at omega dt = sqrt(2) the energy leapfrog conserves is m v^2 / 2 + k u^2
    # (1 - (omega dt)^2 / 4) / 2, so the energy at the synchronous times swings by
    # a factor 2 and would trip the stability check, which is not under test here
    sim.energy_tolerance = math.inf
    sim.run(1)  # off the node of the opening
    openings, rates = [], []
    for _ in range(4):
        sim.run(2)
        openings.append(sim.x[1, 0] - sim.x[0, 0] - 2 * r)
        rates.append(sim.v[1, 0] - sim.v[0, 0])
    scale = abs(openings[0])
    assert scale > 0
    for k in range(1, 4):
        assert openings[k] == pytest.approx(-openings[k - 1], abs=1e-9 * scale)
        assert rates[k] == pytest.approx(-rates[k - 1], rel=1e-8)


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


def test_the_default_time_step_is_stable_and_closes_the_energy_budget():
    """dt_safety 1 (the default) on a compressed block with aggregates, contacts
    and platens: the run is stable and its energy budget closes."""
    from dem_size.core import ModelParameters
    sim = compressed_block(ModelParameters().dt_safety)
    assert sim.params.dt_safety == 1.0 and sim.dt == sim.dt_crit
    assert np.isfinite(sim.x).all() and sim.platen_reactions[0] > 0
    assert sim.energy_budget()["balance_error"] < 0.02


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
                 "pair_us", "platen_slots"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)
    np.testing.assert_array_equal(one.break_log().step, two.break_log().step)


def test_chunked_forces_on_one_and_two_threads_match_a_hand_sum():
    """Beside the determinism tests (which compare the code with itself): the
    force and torque sums over several overlapping chunks, on 1 and 2 threads,
    equal a sum over the bonds done here for an affine stretch of a block with
    aggregates (both bond families, oblique face-diagonal bonds):
    d = d0 + eps d0_z z, u_n = |d| - L0, u_s = du - (du.n) n with du = d - d0,
    F_j = -(k_n u_n n + k_s u_s), k_n = E_b pi Rb^2 / L0, torques d_c x F."""
    from helpers import lattice
    from dem_size.core import BondSet
    prm = params()
    x, radius, phase = lattice((6, 6, 10), jitter=0.02, seed=5, aggregate_fraction=0.3)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    eps = 5e-5
    stretched = x.copy()
    stretched[:, 2] += eps * (x[:, 2] - x[:, 2].mean())
    # by hand
    i, j = bonds.i, bonds.j
    d0 = x[j] - x[i]
    d = stretched[j] - stretched[i]
    l0 = np.linalg.norm(d0, axis=1)
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    rb = np.minimum(radius[i], radius[j])
    fam = [prm.families[f] for f in bonds.family]
    kn = np.array([f.modulus for f in fam]) * math.pi * rb ** 2 / l0
    ks = np.array([f.shear_ratio for f in fam]) * kn
    du = d - d0
    us = du - np.sum(du * n, axis=1)[:, None] * n
    f_j = -(kn * (dist - l0))[:, None] * n - ks[:, None] * us
    rho_i = radius[i] / (radius[i] + radius[j])
    force = np.zeros_like(x)
    torque = np.zeros_like(x)
    np.add.at(force, j, f_j)
    np.add.at(force, i, -f_j)
    np.add.at(torque, i, np.cross(rho_i[:, None] * d, -f_j))
    np.add.at(torque, j, np.cross(-(1 - rho_i)[:, None] * d, f_j))
    scale = np.abs(f_j).max()
    assert len(set(bonds.family.tolist())) == 2 and scale > 0
    for threads in (1, 2):
        sim = Simulation(x, radius, phase, BondSet.from_pairs(x, radius, phase, i, j), prm,
                         threads=threads, chunk_particles=50)
        assert sim.chunk_first.shape[0] > 4 and np.any(sim.chunk_end > sim.chunk_first[1:])
        sim.x[:] = stretched
        sim.evaluate_forces()
        assert np.all(sim.bond_state == 0)
        np.testing.assert_allclose(sim.force, force, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(sim.torque, torque, rtol=0, atol=1e-9 * scale * 1e-3)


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
