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


def test_neighbour_list_of_unequal_spheres_by_hand():
    # on the x axis: r 1 mm at 0, r 1 mm at 2.1 mm, r 5 mm at 8 mm, r 1 mm at 14.5 mm;
    # skin 0.2 mm: 0-1 at 2.1 <= 2.2 mm, 1-2 at 5.9 <= 6.2 mm, 2-3 at 6.5 > 6.2 mm,
    # 0-2 at 8 > 6.2 mm; the 5 mm sphere must find a partner four cells of the
    # smallest pair's size (2.2 mm) away
    x = np.array([[0.0, 0, 0], [2.1e-3, 0, 0], [8e-3, 0, 0], [14.5e-3, 0, 0]])
    radius = np.array([1e-3, 1e-3, 5e-3, 1e-3])
    empty = np.zeros(len(x) + 1, dtype=np.int64)
    start, pj = kernels.neighbour_pairs(x, radius, 1.0, 0.2e-3, empty, np.zeros(0, np.int64))
    assert start.tolist() == [0, 1, 2, 2, 2] and pj.tolist() == [1, 2]
    # at scale 1.2 (bond creation's 1 + gamma): 2-3 within 1.2 x 6 + 0.2 = 7.4 mm, 0-2 not
    start, pj = kernels.neighbour_pairs(x, radius, 1.2, 0.2e-3, empty, np.zeros(0, np.int64))
    assert start.tolist() == [0, 1, 2, 3, 3] and pj.tolist() == [1, 2, 3]
    # a bond 1-2 (listed under 1) removes that pair
    start, pj = kernels.neighbour_pairs(x, radius, 1.2, 0.2e-3, np.array([0, 0, 1, 1, 1]),
                                        np.array([2]))
    assert start.tolist() == [0, 1, 1, 2, 2] and pj.tolist() == [1, 3]


@pytest.mark.parametrize("scale, skin", [(1.0, 0.0), (1.0, 0.4e-3), (1.5, 0.1e-3)])
def test_neighbour_list_of_a_graded_packing_matches_brute_force(scale, skin):
    # aggregates five times the mortar's radius, as in the default grading, some
    # pairs bonded: the list is every unbonded pair within the cut, j sorted
    rng = np.random.default_rng(7)
    n = 300
    radius = np.where(rng.random(n) < 0.1, 5e-3, 1e-3) * rng.uniform(0.8, 1.0, n)
    x = rng.uniform(0.0, 30e-3, (n, 3))
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    cut = scale * (radius[:, None] + radius[None]) + skin
    near = [(i, j) for i, j in zip(*np.nonzero(d <= cut)) if i < j]
    bonded = sorted(near[::3])
    bond_start = np.searchsorted(np.array([i for i, _ in bonded]), np.arange(n + 1))
    bond_j = np.array([j for _, j in bonded], dtype=np.int64)
    start, pj = kernels.neighbour_pairs(x, radius, scale, skin, bond_start.astype(np.int64),
                                        bond_j)
    got = [(i, int(j)) for i in range(n) for j in pj[start[i]:start[i + 1]]]
    assert got == sorted(set(near) - set(bonded))
    assert len(got) > len(bonded) > 30


# the packing DEM's step: frictionless contacts, translations only ---------------------
def frictionless_scene(translation_only, threads=1, list_skin_ratio=1.0,
                       search_skin_ratio=None):
    """A jittered lattice of spheres grown into overlap inside a wall and two
    platens: frictionless, damped, no bonds (as the packing DEM's scenes)."""
    prm = params(contact_shear_ratio=0.0, local_damping=0.7)
    x, radius, phase = lattice((4, 4, 5), jitter=0.02, seed=5, aggregate_fraction=0.3)
    radius = radius * np.random.default_rng(2).uniform(1.0, 1.08, len(radius))
    x[:, :2] -= 4.2e-3
    # in random order and in chunks of 16, as a packing's spheres are placed: the
    # force sums run over five chunks whose pairs reach into each other's
    order = np.random.default_rng(3).permutation(len(radius))
    return Simulation(x[order], radius[order], phase[order], BondSet.empty(), prm,
                      platens=Platens(0.0, 11.5e-3, 0.0, 0.0, wall_radius=5.2e-3),
                      threads=threads, list_skin_ratio=list_skin_ratio,
                      translation_only=translation_only, chunk_particles=16,
                      search_skin_ratio=search_skin_ratio)


def test_normal_forces_of_two_overlapping_spheres_by_hand():
    # r 1 mm and 2 mm, E_mortar 20 GPa and E 50 GPa (aggregate), overlap 1 um:
    # k_n = pi (1 mm)^2 / (1 mm / 20 GPa + 2 mm / 50 GPa) = pi 1e-6 / 9e-14
    #     = 3.4907e7 N/m, F = 34.907 N along the line of centres (3, 4, 0) / 5
    prm = params(contact_shear_ratio=0.0)
    gap = 3e-3 - 1e-6
    x = np.array([[0.0, 0.0, 0.0], [0.6 * gap, 0.8 * gap, 0.0]])
    sim = Simulation(x, np.array([1e-3, 2e-3]), np.array([MORTAR, 1], dtype=np.int8),
                     BondSet.empty(), prm, threads=1, translation_only=True)
    sim.force[:] = 0.0
    kernels.normal_forces(sim._particles(), sim._pairs(), sim.chunk_first, sim._normal_slots(),
                          sim._platen_state(), sim._law())
    f = math.pi * 1e-6 / (1e-3 / 20e9 + 2e-3 / 50e9) * 1e-6
    assert f == pytest.approx(34.907, rel=1e-4)
    np.testing.assert_allclose(sim.force, [[-0.6 * f, -0.8 * f, 0.0], [0.6 * f, 0.8 * f, 0.0]],
                               rtol=1e-6)


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("skins", [(1.0, None), (0.3, 3.0)])
def test_translation_only_steps_move_the_particles_as_the_full_step(threads, skins):
    # (0.3, 3.0): the packing DEM's lists, taken from a wider one between searches
    full = frictionless_scene(False, threads)
    fast = frictionless_scene(True, threads, *skins)
    w0 = fast.w.copy()
    for sim in (full, fast):
        sim.run(400)
    assert full.n_rebuilds > 1  # the lists were rebuilt on the way
    assert full.step_count == fast.step_count
    if skins[1] is None:
        assert full.n_rebuilds == fast.n_rebuilds
    else:
        assert fast.n_searches < fast.n_rebuilds
    # the bytes: a -0 where the full step has +0 would show here
    for a, b in ((fast.x, full.x), (fast.v, full.v), (fast.force, full.force)):
        assert a.tobytes() == b.tobytes()
    np.testing.assert_array_equal(fast.w, w0)  # the rotations stay as they were
    assert np.abs(full.v).max() > 1e-3  # the spheres did move


def test_a_list_taken_from_the_wider_one_is_the_searchs_list(monkeypatch):
    # at every rebuild of a scene with a search skin of 3 r_min, its list of 0.3
    # r_min and its platen and wall candidates are those a search makes then
    from dem_size.core import simulation

    checked = []
    original = simulation.Simulation.rebuild

    def rebuild(self):
        original(self)
        start, pj, bottom, top, wall = self._candidates(self.skin)
        for a, b in ((self.pair_start, start), (self.pair_j, pj), (self.bottom_candidates,
                     bottom), (self.top_candidates, top), (self.wall_candidates, wall)):
            np.testing.assert_array_equal(a, b)
        checked.append(len(pj))

    monkeypatch.setattr(simulation.Simulation, "rebuild", rebuild)
    sim = frictionless_scene(True, 1, 0.3, 3.0)
    sim.scale_radii(1.02)  # the radii change: the wider list is made again
    searched = sim.n_searches
    sim.run(600)
    assert len(checked) > 10 and min(checked) > 0
    assert 1 <= sim.n_searches - searched < (sim.n_rebuilds - 1) / 3


def test_the_wider_list_is_searched_again_before_a_pair_can_be_missing():
    # two spheres of r 1 mm, 0.3 mm (the list's skin s) + 3 mm (the search's S)
    # + 1 um apart: in no list. Each moves (S - s) / 2 + 1 um towards the other:
    # now 0.3 mm - 1 um apart, within the list's reach, which a list taken from
    # the wider one of before would miss
    r, s_list, s_search = 1e-3, 0.3e-3, 3.3e-3
    gap = s_search + 1e-6
    x = np.array([[0.0, 0.0, 0.0], [2 * r + gap, 0.0, 0.0]])
    # (both resting on the bottom platen, so that a stiffness sets the time step)
    sim = Simulation(x, np.full(2, r), np.zeros(2, np.int8), BondSet.empty(),
                     params(contact_shear_ratio=0.0), platens=Platens(-r + 1e-9, math.inf),
                     threads=1, translation_only=True, search_skin_ratio=s_search / r)
    assert sim.skin == pytest.approx(s_list) and sim.search_skin == pytest.approx(s_search)
    assert len(sim.pair_j) == 0
    step = 0.5 * (s_search - s_list) + 1e-6
    sim.x[0, 0] += step
    sim.x[1, 0] -= step
    searched = sim.n_searches
    sim.rebuild()
    assert sim.n_searches == searched + 1
    assert list(sim.pair_j) == [1]
    # a move within half the difference keeps the wider list; a sphere moved
    # away by more than the list's skin leaves the list taken from it
    sim.x[1, 0] -= 0.1e-3
    sim.rebuild()
    assert sim.n_searches == searched + 1 and list(sim.pair_j) == [1]
    sim.x[1, 0] += 0.5e-3
    sim.rebuild()
    assert sim.n_searches == searched + 1 and len(sim.pair_j) == 0


def test_search_skin_ratio_is_for_scenes_without_bonds_and_at_least_the_lists():
    x, radius, phase = lattice((2, 2, 2))
    from dem_size.core import create_bonds
    bonds = create_bonds(x, radius, phase, 0.5)
    with pytest.raises(ValueError, match="search_skin_ratio"):
        Simulation(x, radius, phase, bonds, params(), search_skin_ratio=3.0)
    with pytest.raises(ValueError, match="search_skin_ratio"):
        Simulation(x, radius, phase, BondSet.empty(), params(), list_skin_ratio=1.0,
                   search_skin_ratio=0.5)


def test_boundary_candidates_are_numpys_test_at_the_margin():
    # the platen and wall candidates of `kernels.boundary_candidates` against the
    # test written with NumPy's hypot, on spheres placed a few ulp either side
    # of the wall's skin and at random
    rng = np.random.default_rng(4)
    n, wall, skin = 4000, 5e-3, 0.3e-3
    radius = rng.uniform(0.5e-3, 1.5e-3, n)
    ang = rng.uniform(0.0, 2.0 * math.pi, n)
    rho = wall - skin - radius
    rho[: n // 2] = rng.uniform(0.0, wall, n // 2)
    rho[n // 2:] = rho[n // 2:] * (1.0 + rng.integers(-4, 5, n - n // 2) * 2.2e-16)
    x = np.column_stack([rho * np.cos(ang), rho * np.sin(ang), rng.uniform(0.0, 10e-3, n)])
    zb, zt = 1e-3, 9e-3
    bottom, top, near = kernels.boundary_candidates(x, radius, zb, zt, wall, skin)
    want = np.flatnonzero(np.hypot(x[:, 0], x[:, 1]) + radius > wall - skin)
    np.testing.assert_array_equal(near, want)
    np.testing.assert_array_equal(bottom, np.flatnonzero(x[:, 2] - radius < zb + skin))
    np.testing.assert_array_equal(top, np.flatnonzero(x[:, 2] + radius > zt - skin))
    margin = want[want >= n // 2]
    assert 0 < len(margin) < n - n // 2  # both sides of the margin were tried


def test_translation_only_refuses_bonds_friction_and_grips():
    x, radius, phase = lattice((2, 2, 2))
    with pytest.raises(ValueError, match="translation_only"):
        Simulation(x, radius, phase, BondSet.empty(), params(), translation_only=True)
    sim = frictionless_scene(True)
    with pytest.raises(ValueError, match="translation_only"):
        sim.hold(np.ones(sim.n, dtype=bool), 0.0)


def test_the_largest_displacement_and_a_position_not_finite():
    # (3, 4, 0) mm is the largest move, 5 mm; a NaN anywhere makes the answer NaN,
    # so that a broken position never passes for a small move
    then = np.zeros((4, 3))
    now = np.array([[1e-3, 0.0, 0.0], [3e-3, 4e-3, 0.0], [0.0, 0.0, -2e-3], [0.0, 1e-3, 0.0]])
    assert kernels.largest_displacement2(now, then) == pytest.approx(25e-6, rel=1e-12)
    for p in range(4):
        bad = now.copy()
        bad[p, 1] = np.nan
        assert np.isnan(kernels.largest_displacement2(bad, then))
