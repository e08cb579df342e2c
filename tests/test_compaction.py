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


def test_compacted_block_has_the_hand_derived_energy_and_forces():
    """Beside the test above (which compares the code with itself): a touching
    lattice with aggregates, compressed affinely by eps along z, with every third
    bond broken by hand and then dropped from the bond loop. Its elastic energy
    and forces are summed here: the intact bonds (k_n = E_b pi Rb^2 / L0,
    k_s = alpha k_n, u_n = |d| - L0, u_s = du - (du.n) n, du = d - d0) and every
    overlapping pair not held by an intact bond, broken bonds and unbonded
    aggregate pairs alike, as a contact k_n = pi Rb^2 / (r_i / E_i + r_j / E_j)
    pushing by k_n delta (no tangential spring yet: nothing has slid)."""
    from dem_size.core import Simulation, create_bonds
    from helpers import lattice
    prm = params()
    x, radius, phase = lattice((4, 4, 6), jitter=0.0, seed=2, aggregate_fraction=0.3,
                               spacing=2.0)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    sim = Simulation(x, radius, phase, bonds, prm, threads=2, chunk_particles=30)
    eps = 2e-4
    y = x.copy()
    y[:, 2] -= eps * (x[:, 2] - x[:, 2].mean())
    broken = np.zeros(len(bonds), dtype=bool)
    broken[::3] = True
    sim.bond_state[broken] = kernels.BOND_BROKEN_TENSION
    sim.bond_geom[broken, :3] = 0.0  # (what the kernel does when a bond breaks)
    sim.compact_fraction = 0.0
    sim.x[:] = y
    sim.rebuild()
    assert sim.n_compactions == 1 and sim._live.shape[0] == len(bonds) - broken.sum()
    sim.v[:] = 0.0
    sim.w[:] = 0.0
    sim.evaluate_forces()
    # by hand: intact bonds
    e_phase = np.array([p.contact_modulus for p in prm.phases])
    i, j = bonds.i[~broken], bonds.j[~broken]
    d0, d = x[j] - x[i], y[j] - y[i]
    l0, dist = np.linalg.norm(d0, axis=1), np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    rb = np.minimum(radius[i], radius[j])
    fams = [prm.families[f] for f in bonds.family[~broken]]
    kn = np.array([f.modulus for f in fams]) * math.pi * rb ** 2 / l0
    ks = np.array([f.shear_ratio for f in fams]) * kn
    du = d - d0
    us = du - np.sum(du * n, axis=1)[:, None] * n
    energy = 0.5 * np.sum(kn * (dist - l0) ** 2 + ks * np.sum(us * us, axis=1))
    force = np.zeros_like(x)
    f_j = -(kn * (dist - l0))[:, None] * n - ks[:, None] * us
    np.add.at(force, j, f_j)
    np.add.at(force, i, -f_j)
    # by hand: contacts, every overlapping pair without an intact bond
    held = set(zip(i.tolist(), j.tolist()))
    n_contacts = 0
    for a in range(len(y)):
        for b in range(a + 1, len(y)):
            gap = np.linalg.norm(y[b] - y[a])
            delta = radius[a] + radius[b] - gap
            if delta <= 0 or (a, b) in held:
                continue
            k = math.pi * min(radius[a], radius[b]) ** 2 / (
                radius[a] / e_phase[phase[a]] + radius[b] / e_phase[phase[b]])
            energy += 0.5 * k * delta ** 2
            push = k * delta * (y[b] - y[a]) / gap
            force[b] += push
            force[a] -= push
            n_contacts += 1
    n_from_bonds = int(np.count_nonzero(broken & (np.linalg.norm(
        y[bonds.j] - y[bonds.i], axis=1) < radius[bonds.i] + radius[bonds.j])))
    assert n_from_bonds > 5 and n_contacts > n_from_bonds  # unbonded aggregate pairs too
    assert sim.elastic_energy() == pytest.approx(energy, rel=1e-9)
    scale = np.abs(force).max()
    np.testing.assert_allclose(sim.force, force, rtol=0, atol=1e-9 * scale)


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


def test_far_broken_bonds_leave_the_loop_between_rebuilds_and_no_number_changes():
    """Between two rebuilds the broken bonds whose spheres cannot touch before
    the next one are taken out of the bond loop (`_drop_far_broken`): the
    state, the forces, the energy ledger and the break log stay the same bit
    for bit, over chunks of steps and the rebuilds between them."""
    on, off = breaking_block(0.01), breaking_block(0.01)
    off.drop_far_broken = False
    # (without handovers, which would take most broken bonds out before the drop
    # could: `test_handovers_do_not_depend_on_how_a_run_is_split` drops with them)
    on.handover_interval = off.handover_interval = 0
    rows = []
    for _ in range(8):
        on.run(500)
        off.run(500)
        rows.append((on._live.shape[0], off._live.shape[0]))
        for name in ("x", "v", "theta", "w", "force", "torque", "bond_state", "bond_kappa",
                     "pair_us", "dissipation", "damping_work", "platen_slots"):
            # the bytes: a -0 where there was a +0 would count
            assert getattr(on, name).tobytes() == getattr(off, name).tobytes(), name
        assert on.elastic_energy() == off.elastic_energy()
        assert on.energy_budget() == off.energy_budget()
        assert on.unbalanced_force_ratio() == off.unbalanced_force_ratio()
    assert on.n_bond_drops > 0 and off.n_bond_drops == 0
    assert any(a < b for a, b in rows)  # the loop was shorter between some rebuilds
    assert (on.n_rebuilds, on.n_compactions) == (off.n_rebuilds, off.n_compactions)
    a, b = on.break_log(), off.break_log()
    for name in ("step", "bond", "position"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert on.broken_count() == off.broken_count()


@pytest.mark.parametrize("over, dropped", [(1e-6, True), (-1e-6, False)])
def test_a_broken_bond_leaves_between_rebuilds_only_out_of_reach(over, dropped):
    """The bound by hand: a force is evaluated only while each sphere is within
    half the skin s of where it was at the last rebuild, so two spheres whose
    centres were then more than r_i + r_j + s apart cannot touch before the next
    one. A broken bond whose gap at that rebuild is s (1 + 1e-6) leaves the loop;
    one at s (1 - 1e-6) stays. Either way its pair is a contact again once a
    rebuild finds it within reach."""
    prm = params()
    skin = prm.verlet_skin_ratio * R
    sim = bonded_pair(prm=prm, gap=skin * (1.0 + over))
    assert sim.skin == pytest.approx(skin, rel=1e-12)
    sim.drop_min, sim.compact_fraction = 1, 0.0
    sim.bond_state[0] = kernels.BOND_BROKEN_TENSION
    sim.bond_geom[0, :3] = 0.0  # (what the kernel does when a bond breaks)
    # the spheres have moved towards each other since the rebuild, each by less
    # than half the skin: the test is on where they were then, not where they are
    sim.x[0, 0] += 0.4 * skin
    sim.x[1, 0] -= 0.4 * skin
    sim._drop_far_broken()
    assert sim._live.shape[0] == (0 if dropped else 1)
    assert sim.n_bond_drops == (1 if dropped else 0)
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION  # the record keeps it
    delta = 1e-6
    sim.x[0] = 0.0
    sim.x[1] = [2 * R - delta, 0.0, 0.0]
    sim.rebuild()
    # either way this rebuild counts one compaction, as it would without the drop
    assert sim.n_compactions == 1
    assert sim._live.shape[0] == 0 and sim.pair_j.tolist() == [1]
    sim.evaluate_forces()
    assert sim.force[1, 0] == pytest.approx(contact_stiffness() * delta, rel=1e-9)


def _lattice_with_broken_bonds(n_broken, fraction):
    """A touching 4 x 4 x 6 lattice (spacing 2 r, so every face-bonded pair is in
    contact), compressed by 1e-4 along z, with its first ``n_broken`` bonds
    broken by hand; a rebuild compacts above ``fraction`` of the bonds."""
    from dem_size.core import Simulation, create_bonds
    from helpers import lattice
    prm = params()
    x, radius, phase = lattice((4, 4, 6), jitter=0.0, seed=2, aggregate_fraction=0.3,
                               spacing=2.0)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    sim = Simulation(x, radius, phase, bonds, prm, threads=1, chunk_particles=30)
    sim.x[:, 2] -= 1e-4 * (x[:, 2] - x[:, 2].mean())
    sim.bond_state[:n_broken] = kernels.BOND_BROKEN_TENSION
    sim.bond_geom[:n_broken, :3] = 0.0  # (what the kernel does when a bond breaks)
    sim.compact_fraction = fraction
    sim.reset_energy_reference()  # (the compression is the state the run starts from)
    return sim


@pytest.mark.parametrize("extra, handed_over", [(0, False), (1, True)])
def test_broken_bonds_are_handed_over_once_a_rebuild_would_compact(extra, handed_over):
    """At a multiple of `handover_interval` steps, `_hand_over_broken` rebuilds
    once the broken bonds are more than `compact_fraction` of the loop's rows:
    with 0.1 and B bonds, floor(0.1 B) broken bonds stay in the loop and one
    more is handed over (not at a step count between the multiples). The
    handed-over pairs within reach are contact candidates with the forces they
    had, to round-off (the order of the sums changes), and the next steps follow
    the copy that keeps them in the bond loop."""
    fraction = 0.1
    n_bonds = _lattice_with_broken_bonds(0, fraction)._live.shape[0]
    k = math.floor(fraction * n_bonds) + extra
    assert (k > fraction * n_bonds) == handed_over
    sim, kept = _lattice_with_broken_bonds(k, fraction), _lattice_with_broken_bonds(k, fraction)
    kept.handover_interval = 0
    sim.evaluate_forces()
    before = sim.force.copy()
    rebuilds = sim.n_rebuilds
    sim.step_count = 7  # between two multiples: nothing
    sim._hand_over_broken()
    assert sim.n_handovers == 0 and sim._live.shape[0] == n_bonds
    sim.step_count = 2 * sim.handover_interval
    sim._hand_over_broken()
    kept._hand_over_broken()
    assert kept.n_handovers == 0 and kept._live.shape[0] == n_bonds
    assert sim.n_handovers == int(handed_over)
    assert sim._live.shape[0] == (n_bonds - k if handed_over else n_bonds)
    assert sim.n_rebuilds == rebuilds + int(handed_over)
    if handed_over:
        # the broken pairs within r_i + r_j + skin (the face neighbours, which touch:
        # spacing 2 r, compressed) are now candidates; the face diagonals (2.83 r
        # apart) are not within reach and are in no list
        listed = set(zip(sim.pair_i.tolist(), sim.pair_j.tolist()))
        i, j = sim.bonds.i[:k], sim.bonds.j[:k]
        gap = np.linalg.norm(sim.x[j] - sim.x[i], axis=1) - sim.radius[i] - sim.radius[j]
        near = gap < sim.skin
        assert near.sum() > 5 and (~near).sum() > 5
        assert all((a, b) in listed for a, b in zip(i[near].tolist(), j[near].tolist()))
        assert not any((a, b) in listed for a, b in zip(i[~near].tolist(), j[~near].tolist()))
    sim.evaluate_forces()
    scale = np.abs(before).max()
    assert scale > 0.0
    np.testing.assert_allclose(sim.force, before, rtol=0.0, atol=1e-12 * scale)
    sim.step_count = kept.step_count = 0
    for s in (sim, kept):
        s.run(50)
    np.testing.assert_allclose(sim.x, kept.x, rtol=0.0, atol=1e-12 * np.abs(kept.x).max())
    np.testing.assert_allclose(sim.v, kept.v, rtol=0.0,
                               atol=1e-9 * np.abs(kept.v).max() + 1e-300)


STATE = ("x", "v", "theta", "w", "force", "torque", "bond_state", "bond_kappa", "pair_us",
         "dissipation", "damping_work", "platen_slots")


def test_a_run_hands_over_its_broken_bonds_and_records_every_break_once():
    """Over a breaking run, at every multiple of `handover_interval` steps the
    bonds broken since the last compaction are at most `compact_fraction` of
    the loop's rows; every break is recorded once, and the energy budget
    closes within the tolerance of the runs without handovers
    (`test_a_run_with_compaction_records_every_break_once`)."""
    sim = breaking_block(0.01)
    for _ in range(20):
        sim.run(sim.handover_interval)
        n_live = sim._live.shape[0]
        n_gone = int(np.count_nonzero(sim._live_state > 0))
        assert not sim._compacts(n_gone, n_live, sim._dropped_since_build)
    assert sim.n_handovers > 0
    log = sim.break_log()
    broken = np.flatnonzero(sim.bond_state != 0)
    assert len(broken) > 20
    assert sorted(log.bond.tolist()) == broken.tolist()
    assert sim.energy_budget()["balance_error"] < 0.02


def test_handovers_do_not_depend_on_how_a_run_is_split(monkeypatch):
    """The same steps in one call of `run` and in calls of 137, 263 and 1,600
    steps, with the far broken bonds dropped and not, and with a small break
    log (drained as it fills): the same state and break log, bit for bit, with
    handovers."""
    from dem_size.core.simulation import Simulation
    whole = breaking_block(0.01)
    whole.run(2000)
    assert whole.n_handovers > 0
    fills = []
    log_all = Simulation._log_all_breaks
    monkeypatch.setattr(Simulation, "_log_all_breaks",
                        lambda self: (fills.append(self.step_count), log_all(self))[1])
    for drop, log in ((True, None), (False, 16)):
        fills.clear()
        split = breaking_block(0.01)
        split.drop_far_broken = drop
        split.drop_min, split.drop_share = 1, 0.0  # (drops as often as they can)
        if log is not None:
            for name in ("log_step", "log_bond"):
                setattr(split, name, getattr(split, name)[:log].copy())
            split.log_position = split.log_position[:log].copy()
        for n in (137, 263, 1600):
            split.run(n)
        for name in STATE:
            assert getattr(split, name).tobytes() == getattr(whole, name).tobytes(), name
        assert (split.n_handovers, split.n_compactions) == (whole.n_handovers,
                                                             whole.n_compactions)
        assert (split.n_bond_drops > 0) == drop
        assert (len(fills) > 0) == (log is not None)  # the small log filled, mid-chunk
        a, b = split.break_log(), whole.break_log()
        for name in ("step", "bond", "position"):
            assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_a_handover_never_rebuilds_without_compacting():
    """Where a rebuild would not compact (`compact_fraction` above the broken
    share), no handover is made: a rebuild then would move nothing."""
    sim = _lattice_with_broken_bonds(40, math.inf)
    sim._hand_over_broken()
    assert sim.n_handovers == 0 and sim._live.shape[0] == len(sim.bonds)


@pytest.mark.parametrize("interval", [-200, 200.0, None])
def test_a_handover_interval_that_is_not_a_count_of_steps_is_refused(interval):
    sim = breaking_block(0.01)
    sim.handover_interval = interval
    with pytest.raises(ValueError, match="handover_interval"):
        sim.run(10)
