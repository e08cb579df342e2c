"""The energy budget (docs/model.md, Energy): every dissipation term against a
number worked out by hand, and the whole balance on a specimen broken in
compression."""

import math

import numpy as np
import pytest

from dem_size.core import MORTAR, BondSet, Platens, Simulation, create_bonds
from dem_size.experiment.compression import Loading, run_compression
from dem_size.specimen.packing import Packing
from dem_size.store.runfile import read_run, write_run
from helpers import E_MORTAR, breaking_block, bonded_pair, family, lattice, lattice_sim, params


def test_damping_takes_exactly_the_energy_the_vibration_loses():
    strong = family(tensile_strength=1e9, cohesion=1e10, moment_factor=1.0)
    prm = params(local_damping=0.3, dt_safety=0.05, families=(strong, strong))
    sim = lattice_sim((4, 4, 4), prm=prm, jitter=0.02, seed=0)
    rng = np.random.default_rng(0)
    sim.set_velocity(rng.normal(0.0, 1e-3, sim.v.shape), rng.normal(0.0, 1.0, sim.w.shape))
    e0 = sim.total_energy()
    for _ in range(10):
        sim.run(300)
        b = sim.energy_budget()
        assert b["platen_work_j"] == 0.0 and b["initial_j"] == e0
        stored = b["kinetic_j"] + b["elastic_j"]
        # what is left plus what the damping took is what there was, to the
        # leapfrog's own energy error (about 1e-4 at this step)
        assert stored + b["damping_j"] == pytest.approx(e0, rel=1e-3)
    assert b["damping_j"] > 0.8 * e0  # most of it is gone
    assert b["friction_j"] == b["bond_dissipation_j"] == 0.0
    assert b["balance_error"] < 1e-3


def test_undamped_vibration_dissipates_nothing():
    strong = family(tensile_strength=1e9, cohesion=1e10)
    prm = params(local_damping=0.0, dt_safety=0.05, families=(strong, strong))
    sim = lattice_sim((3, 3, 3), prm=prm, jitter=0.02, seed=1)
    sim.set_velocity(np.random.default_rng(1).normal(0.0, 1e-3, sim.v.shape))
    sim.run(500)
    b = sim.energy_budget()
    assert b["damping_j"] == 0.0 and b["friction_j"] == 0.0
    assert b["balance_error"] < 1e-3


def slide(sim, velocity, steps):
    """Hold the particles where they are and slide them at ``velocity`` (N, 3):
    the contact laws see the displacement velocity * dt each step."""
    for _ in range(steps):
        sim.v[:] = velocity
        sim.w[:] = 0.0
        sim.evaluate_forces()


def test_sliding_contact_dissipates_mu_n_times_the_slip():
    r, overlap = 1e-3, 1e-6
    x = np.array([[0.0, 0.0, 0.0], [2 * r - overlap, 0.0, 0.0]])
    radius = np.full(2, r)
    phase = np.full(2, MORTAR, dtype=np.int8)
    prm = params()
    sim = Simulation(x, radius, phase, BondSet.from_pairs(x, radius, phase, [], []), prm,
                     threads=1)
    assert sim.pair_j.shape[0] == 1
    kn = math.pi * r * r / (2 * r / E_MORTAR)
    normal = kn * overlap
    mu = prm.phases[MORTAR].friction
    stick = mu * normal / (prm.contact_shear_ratio * kn)  # tangential spring at the limit
    steps, u = 400, 10 * stick
    v = np.zeros((2, 3))
    v[1, 1] = u / (steps * sim.dt)
    slide(sim, v, steps)
    b = sim.energy_budget()
    assert b["friction_j"] == pytest.approx(mu * normal * (u - stick), rel=1e-3)
    assert b["platen_friction_j"] == 0.0


def test_sliding_on_a_platen_dissipates_end_friction_n_times_the_slip():
    r, overlap, mu_end = 1e-3, 1e-6, 0.6
    x = np.array([[0.0, 0.0, r - overlap]])
    prm = params()
    sim = Simulation(x, np.array([r]), np.array([MORTAR], dtype=np.int8),
                     BondSet.from_pairs(x, np.array([r]), np.zeros(1, np.int8), [], []), prm,
                     platens=Platens(0.0, 1.0, end_friction=mu_end), threads=1)
    kn = math.pi * r * E_MORTAR
    normal = kn * overlap
    stick = mu_end * normal / (prm.contact_shear_ratio * kn)
    steps, u = 400, 8 * stick
    v = np.zeros((1, 3))
    v[0, 0] = u / (steps * sim.dt)
    slide(sim, v, steps)
    b = sim.energy_budget()
    assert b["platen_friction_j"] == b["friction_j"]
    assert b["friction_j"] == pytest.approx(mu_end * normal * (u - stick), rel=1e-3)


def pull(sim, openings):
    """Set the opening of a bonded pair on the x axis to each value in turn."""
    l0 = sim.bonds.l0[0]
    for u in openings:
        sim.x[1, 0] = sim.x[0, 0] + l0 + u
        sim.evaluate_forces()


def test_softening_bond_dissipates_the_area_of_its_triangle():
    prm = params(families=(family(softening_ratio=1.0), family()))
    sim = bonded_pair(prm=prm)
    kn = sim.bond_geom[0, 5]
    u0 = sim.bond_geom[0, 7]
    uf = 2.0 * u0
    # part way into the softening branch and back to zero: the secant unloading
    # gives back F(kappa) kappa / 2, the rest of the work is gone
    kappa = 1.5 * u0
    pull(sim, np.linspace(0.0, kappa, 2001)[1:])
    pull(sim, np.linspace(kappa, 0.0, 501)[1:])
    force = kn * u0 * (uf - kappa) / (uf - u0)
    work = 0.5 * kn * u0 ** 2 + kn * u0 * ((uf - u0) ** 2 - (uf - kappa) ** 2) / (2 * (uf - u0))
    b = sim.energy_budget()
    assert sim.bond_state[0] == 0
    assert b["bond_softening_j"] == pytest.approx(work - 0.5 * force * kappa, rel=2e-3)
    assert b["bond_breakage_j"] == 0.0
    # on to the break: the whole triangle k_n u0 uf / 2
    pull(sim, np.linspace(0.0, 1.1 * uf, 4001)[1:])
    b = sim.energy_budget()
    assert sim.bond_state[0] != 0
    assert b["bond_dissipation_j"] == pytest.approx(0.5 * kn * u0 * uf, rel=2e-3)


def test_brittle_bond_loses_its_stored_energy_when_it_breaks():
    sim = bonded_pair()  # softening_ratio 0
    kn = sim.bond_geom[0, 5]
    u0 = sim.bond_geom[0, 7]
    pull(sim, [0.999 * u0])
    assert sim.bond_state[0] == 0 and sim.energy_budget()["bond_dissipation_j"] == 0.0
    pull(sim, [1.001 * u0])
    b = sim.energy_budget()
    assert sim.bond_state[0] != 0
    assert b["bond_softening_j"] == 0.0
    assert b["bond_breakage_j"] == pytest.approx(0.5 * kn * (1.001 * u0) ** 2, rel=1e-9)


def broken_block(threads=1):
    """A bonded block with aggregates, compressed between frictional platens
    past its peak: bonds soften and break, contacts and platens slip, the
    damping works."""
    return breaking_block(threads, platen_rate=5.0)


def test_energy_balance_of_a_specimen_broken_in_compression():
    sim = broken_block()
    force, errors = [], []
    for _ in range(12):
        sim.run(250)
        force.append(sum(sim.platen_reactions))
        errors.append(sim.energy_budget()["balance_error"])
    b = sim.energy_budget()
    k = int(np.argmax(force))
    assert 0 < k < len(force) - 1 and min(force[k:]) < 0.5 * force[k]  # past the peak
    assert (sim.bond_state != 0).sum() > 100
    supplied = b["supplied_j"]
    for term in ("damping_j", "friction_j", "bond_softening_j", "bond_breakage_j"):
        assert b[term] > 1e-3 * supplied, term
    assert b["bond_dissipation_j"] > 0.1 * supplied
    assert max(errors) < 0.02


def block_packing():
    x, radius, phase = lattice((5, 5, 8), jitter=0.02, seed=3, aggregate_fraction=0.3)
    return Packing(x, radius, phase)


def test_run_file_records_the_energy_budget(tmp_path):
    weak = family(tensile_strength=1e6, cohesion=2e6, softening_ratio=1.0, moment_factor=0.5)
    prm = params(families=(weak, weak), local_damping=0.3)
    res = run_compression(block_packing(), prm, Loading(transits_to_peak=10.0,
                                                        expected_peak_strain=0.001),
                          threads=1)
    a = res.attrs
    assert a["stop_reason"] == "post-peak"
    assert a["energy_balance_error"] < 0.02
    assert a["energy_bond_dissipation_j"] > 0 and a["energy_damping_j"] > 0
    err = res.curve["energy_balance_error"]
    assert err.shape == res.curve["strain"].shape and np.all(err < 0.02)
    assert np.all(np.diff(res.curve["platen_work_j"]) >= 0)
    path = write_run(tmp_path / "run.h5", res, "{}", seed=0)
    run = read_run(path)
    assert run["attrs"]["energy_balance_error"] == a["energy_balance_error"]
    for col in ("platen_work_j", "elastic_energy_j", "damping_energy_j", "friction_energy_j",
                "bond_energy_j", "energy_balance_error"):
        np.testing.assert_array_equal(run[col], res.curve[col])


def test_a_particle_thrown_off_is_parked_and_its_energy_booked():
    """A free particle flying away at v is stopped once it is half the scene's
    size beyond the scene's box; the budget books m v^2 / 2 as ejected, and the
    run does not stop as unstable."""
    from helpers import lattice_sim

    sim = lattice_sim((3, 3, 3))
    extent = float(np.ptp(sim.x, axis=0).max()) + 2e-3
    far = np.array([[1e-3, 1e-3, -3e-3]])  # 4 mm below the lattice, free
    sim2 = Simulation(np.vstack([sim.x, far]), np.append(sim.radius, 1e-3),
                      np.append(sim.phase, 0).astype(np.int8),
                      create_bonds(sim.x, sim.radius, sim.phase, 0.5), sim.params)
    speed = 20.0  # m/s along -z, away from the lattice
    v = np.zeros_like(sim2.x)
    v[-1, 2] = -speed
    sim2.set_velocity(v)
    m = sim2.mass[-1]
    steps = int(1.2 * extent / (speed * sim2.dt)) + 1000
    sim2.run(steps)
    assert sim2.parked.tolist() == [False] * (sim2.n - 1) + [True]
    assert np.all(sim2.v[-1] == 0.0)
    b = sim2.energy_budget()
    assert b["ejected_j"] == pytest.approx(0.5 * m * speed ** 2, rel=1e-9)
    assert b["balance_error"] < 1e-6
