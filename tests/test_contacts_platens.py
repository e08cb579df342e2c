"""Contacts, platens and the neighbour list (MODEL.md sections 4-5)."""

import math

import numpy as np
import pytest

from dem_size.core import MORTAR, BondSet, Platens, Simulation, kernels
from helpers import E_MORTAR, lattice, params


def single_on_platen(end_friction, delta=1e-6, r=1e-3, prm=None):
    prm = prm or params()
    x = np.array([[0.0, 0.0, r - delta]])  # bottom platen at z = 0, top far above
    sim = Simulation(x, np.array([r]), np.array([MORTAR], dtype=np.int8), BondSet.empty(),
                     prm, platens=Platens(0.0, 1.0, speed=0.0, end_friction=end_friction),
                     threads=1)
    return sim


# 7. sliding on a platen ---------------------------------------------------------
@pytest.mark.parametrize("mu", [0.0, 0.2, 0.5])
def test_sliding_sphere_on_platen_saturates_at_mu_n(mu):
    r, delta = 1e-3, 1e-6
    prm = params()
    sim = single_on_platen(mu, delta, r, prm)
    kn = math.pi * r * E_MORTAR  # rigid platen: k_n = pi r E_i
    kt = prm.contact_shear_ratio * kn
    normal = kn * delta
    v = 0.1  # m/s, sliding along x
    sim.v[0] = [v, 0.0, 0.0]
    forces = []
    for _ in range(400):
        sim.evaluate_forces()
        forces.append(sim.force[0].copy())
    forces = np.array(forces)
    assert forces[:, 2] == pytest.approx(normal, rel=1e-12)
    assert sim.platen_reactions[0] == pytest.approx(normal, rel=1e-12)
    ft = -forces[:, 0]
    if mu == 0.0:
        assert np.all(ft == 0.0)
        assert np.all(sim.torque == 0.0)
        return
    steps = np.arange(1, 401)
    elastic = kt * v * sim.dt * steps  # the tangential spring before it slips
    expected = np.minimum(elastic, mu * normal)
    assert ft == pytest.approx(expected, rel=1e-9)
    assert ft[-1] == pytest.approx(mu * normal, rel=1e-12)
    assert elastic[-1] > 2 * mu * normal  # it did slide
    # the friction force (-ft, 0, 0) acts at the contact point (0, 0, -r) from the
    # centre: torque (0, 0, -r) x (-ft, 0, 0) = (0, r ft, 0)
    assert sim.torque[0, 1] == pytest.approx(r * ft[-1], rel=1e-12)


def test_fixed_platen_does_not_slip():
    r, delta = 1e-3, 1e-6
    prm = params()
    sim = single_on_platen(math.inf, delta, r, prm)
    kt = prm.contact_shear_ratio * math.pi * r * E_MORTAR
    sim.v[0] = [0.1, 0.0, 0.0]
    for _ in range(400):
        sim.evaluate_forces()
    assert -sim.force[0, 0] == pytest.approx(kt * 0.1 * sim.dt * 400, rel=1e-9)
    assert -sim.force[0, 0] > 2.0 * sim.force[0, 2]  # beyond any Coulomb limit below 2


def test_top_platen_pushes_down():
    r, delta = 1e-3, 2e-6
    sim = Simulation(np.array([[0.0, 0.0, 0.5 - r + delta]]), np.array([r]),
                     np.array([MORTAR], dtype=np.int8), BondSet.empty(), params(),
                     platens=Platens(-1.0, 0.5, end_friction=0.3), threads=1)
    # (the overlap is recovered from z = 0.5 m with ~1e-16 m round-off)
    assert sim.force[0, 2] == pytest.approx(-math.pi * r * E_MORTAR * delta, rel=1e-9)
    assert sim.platen_reactions == (0.0, pytest.approx(math.pi * r * E_MORTAR * delta, rel=1e-9))


# particle-particle contacts --------------------------------------------------------
def contact_pair(delta, r_i=1e-3, r_j=2e-3, phases=(0, 1), prm=None):
    prm = prm or params()
    x = np.array([[0.0, 0.0, 0.0], [r_i + r_j - delta, 0.0, 0.0]])
    return Simulation(x, np.array([r_i, r_j]), np.array(phases, dtype=np.int8), BondSet.empty(),
                      prm, threads=1)


def test_contact_normal_force_uses_moduli_in_series():
    r_i, r_j, delta = 1e-3, 2e-3, 1e-6
    prm = params()
    sim = contact_pair(delta, r_i, r_j, prm=prm)
    e_i, e_j = prm.phases[0].contact_modulus, prm.phases[1].contact_modulus
    kn = math.pi * r_i ** 2 / (r_i / e_i + r_j / e_j)
    assert sim.pair_j.shape[0] == 1
    assert sim.force[1, 0] == pytest.approx(kn * delta, rel=1e-9)
    assert sim.force[0, 0] == pytest.approx(-kn * delta, rel=1e-9)


def test_no_tension_in_contacts():
    sim = contact_pair(-1e-7)  # a small gap, within the skin
    assert sim.pair_j.shape[0] == 1
    assert np.all(sim.force == 0.0)


def test_contact_friction_saturates_at_mu_n():
    r_i, r_j, delta = 1e-3, 2e-3, 1e-6
    prm = params()
    sim = contact_pair(delta, r_i, r_j, prm=prm)
    e_i, e_j = prm.phases[0].contact_modulus, prm.phases[1].contact_modulus
    kn = math.pi * r_i ** 2 / (r_i / e_i + r_j / e_j)
    kt = prm.contact_shear_ratio * kn
    mu = min(prm.phases[0].friction, prm.phases[1].friction)
    v = 0.01
    sim.v[1] = [0.0, v, 0.0]
    ft = []
    for _ in range(300):
        sim.evaluate_forces()
        ft.append(-sim.force[1, 1])
    expected = np.minimum(kt * v * sim.dt * np.arange(1, 301), mu * kn * delta)
    assert np.array(ft) == pytest.approx(expected, rel=1e-9)


def test_contact_history_survives_a_neighbour_list_rebuild():
    sim = contact_pair(1e-6)
    sim.v[1] = [0.0, 0.01, 0.0]
    for _ in range(20):
        sim.evaluate_forces()
    before = sim.pair_us.copy()
    f_before = sim.force.copy()
    sim.v[1] = 0.0
    sim.rebuild()
    np.testing.assert_array_equal(sim.pair_us, before)
    sim.evaluate_forces()
    np.testing.assert_array_equal(sim.force, f_before)


# neighbour list ---------------------------------------------------------------------
def test_neighbour_list_matches_brute_force():
    x, radius, phase = lattice((5, 4, 6), jitter=0.3, seed=3, aggregate_fraction=0.3, spacing=2.0)
    radius = radius * np.random.default_rng(1).uniform(0.6, 1.2, len(radius))
    skin = 0.2e-3
    empty = np.zeros(len(x) + 1, dtype=np.int64)
    start, pj = kernels.neighbour_pairs(x, radius, 1.0, skin, empty, np.zeros(0, np.int64))
    got = {(i, j) for i in range(len(x)) for j in pj[start[i]:start[i + 1]]}
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    cut = radius[:, None] + radius[None] + skin
    want = {(i, j) for i, j in zip(*np.nonzero(d <= cut)) if i < j}
    assert got == want


def test_bonded_pairs_are_not_contact_candidates():
    prm = params()
    x, radius, phase = lattice((3, 3, 3), aggregate_fraction=0.5, seed=2)
    from dem_size.core import create_bonds
    bonds = create_bonds(x, radius, phase, prm.gamma)
    sim = Simulation(x, radius, phase, bonds, prm, threads=1)
    bonded = set(zip(bonds.i.tolist(), bonds.j.tolist()))
    cands = set(zip(sim.pair_i.tolist(), sim.pair_j.tolist()))
    assert bonded and cands  # aggregate-aggregate neighbours are candidates
    assert not bonded & cands
    for i, j in cands:
        assert phase[i] == phase[j] == 1 or np.linalg.norm(x[i] - x[j]) > (
            (1 + prm.gamma) * (radius[i] + radius[j]))
