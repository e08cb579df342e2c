"""Broken bonds leave the bond loop (issue 6): at a neighbour-list rebuild the
broken bonds are dropped from the arrays the kernels loop over, and their pairs
become ordinary contacts of the neighbour list, tangential springs included. The
physics must not change: the same contact forces, the same stored energy, every
break recorded once under its original bond index."""

import math

import numpy as np
import pytest

from dem_size.core import kernels
import helpers
from helpers import E_MORTAR, bonded_pair, params

R = 1e-3


def contact_stiffness(r_i=R, r_j=R, e_i=E_MORTAR, e_j=E_MORTAR):
    """k_n of the contact law (MODEL.md section 4), by hand: pi Rb^2 / (r_i/E_i + r_j/E_j)."""
    return math.pi * min(r_i, r_j) ** 2 / (r_i / e_i + r_j / e_j)


def test_a_broken_bond_leaves_the_loop_and_comes_back_as_a_contact():
    prm = params()
    fam = prm.families[0]
    sim = bonded_pair(prm=prm)
    u_t = fam.tensile_strength * 2 * R / fam.modulus
    sim.x[1] = sim.x0[1] + [1.5 * u_t, 0.0, 0.0]
    sim.evaluate_forces()
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION
    sim.rebuild()
    assert sim.n_compactions == 1 and sim._live.shape[0] == 0
    # the pair is now a candidate of the neighbour list, and the record keeps the bond
    assert sim.pair_j.tolist() == [1]
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION
    assert sim.break_log().bond.tolist() == [0]
    delta = 1e-6
    sim.x[1] = sim.x0[1] - [delta, 0.0, 0.0]
    sim.evaluate_forces()
    kn = contact_stiffness()
    assert sim.force[1, 0] == pytest.approx(kn * delta, rel=1e-9)
    assert sim.force[0, 0] == pytest.approx(-kn * delta, rel=1e-9)
    assert sim.elastic_energy() == pytest.approx(0.5 * kn * delta ** 2, rel=1e-9)


@pytest.mark.parametrize("step", [2e-8, -3e-8])
def test_the_tangential_spring_of_a_broken_bond_survives_the_move(step):
    """A broken, touching pair sheared in steps: with and without compaction the
    forces are the same at every step, across the rebuild that moves the pair."""
    prm = params()
    sims = []
    for fraction in (0.0, math.inf):
        s = bonded_pair(prm=prm, gap=-2e-6)  # overlapping by 2 um
        s.compact_fraction = fraction
        s.bond_state[0] = kernels.BOND_BROKEN_SHEAR
        s.bond_geom[0, :3] = 0.0  # (what the kernel does when a bond breaks)
        sims.append(s)
    for k in range(6):
        for s in sims:
            s.x[1, 1] = s.x0[1, 1] + step * (k + 1)
            s.v[1, 1] = step / s.dt  # the spring grows by the relative velocity times dt
            if k == 2:
                s.rebuild()
            s.evaluate_forces()
        moved, kept = sims
        np.testing.assert_allclose(moved.force, kept.force, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(moved.torque, kept.torque, rtol=1e-12, atol=0.0)
    assert moved.n_compactions == 1 and kept.n_compactions == 0
    # the contact's spring is the bond's: six increments of `step`, in y
    spring = moved.pair_us[0]
    np.testing.assert_allclose(spring, kept.bond_geom[0, :3], rtol=1e-12, atol=0.0)
    assert abs(spring[1]) == pytest.approx(6 * abs(step), rel=1e-6)


def breaking_block(fraction, threads=1):
    sim = helpers.breaking_block(threads)
    sim.compact_fraction = fraction
    return sim


def test_compaction_keeps_the_energy_and_the_forces():
    """Two copies of the same state, rebuilt with and without dropping the broken
    bonds: the stored energy and the forces agree to round-off."""
    kept, moved = breaking_block(math.inf), breaking_block(math.inf)
    kept.run(4000)
    moved.run(4000)
    broken = int(np.count_nonzero(moved.bond_state))
    assert broken > 20 and moved.n_compactions == 0
    moved.compact_fraction = 0.0
    kept.rebuild()
    moved.rebuild()
    assert moved.n_compactions == 1 and kept.n_compactions == 0
    assert moved._live.shape[0] == len(moved.bonds) - broken
    assert np.all(moved.bond_state[moved._live] == kernels.BOND_INTACT)
    assert moved.pair_j.shape[0] > kept.pair_j.shape[0]
    assert moved.elastic_energy() == pytest.approx(kept.elastic_energy(), rel=1e-12)
    kept.evaluate_forces()
    moved.evaluate_forces()
    scale = np.abs(kept.force).max()
    np.testing.assert_allclose(moved.force, kept.force, rtol=0.0, atol=1e-12 * scale)
    assert np.abs(kept.force).sum() > 0.0


def test_a_run_with_compaction_records_every_break_once():
    sim = breaking_block(0.01)
    sim.run(4000)
    assert sim.n_compactions > 1
    log = sim.break_log()
    broken = np.flatnonzero(sim.bond_state != 0)
    assert len(broken) > 20
    assert sorted(log.bond.tolist()) == broken.tolist()
    np.testing.assert_array_equal(log.family, sim.bonds.family[log.bond])
    assert sum(sim.broken_count().values()) == len(broken)
    # the energy budget still closes (the same tolerance as the runs without)
    assert sim.energy_budget()["balance_error"] < 0.02


def test_compaction_is_the_same_on_one_and_two_threads():
    one = breaking_block(0.01, threads=1)
    two = breaking_block(0.01, threads=2)
    one.run(4000)
    two.run(4000)
    assert one.n_compactions > 1
    for name in ("x", "v", "force", "bond_state", "bond_kappa", "pair_us"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)
