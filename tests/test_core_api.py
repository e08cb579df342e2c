"""The core's read-outs and its energy / time-step modules, against numbers
derived by hand (so that callers need not index the kernels' columns)."""

import math

import numpy as np
import pytest

from dem_size.core import BondSet, Platens, Simulation, energy, kernels, timestep
from dem_size.core.simulation import sphere_mass_inertia
from helpers import bonded_pair, family, params, RHO

R = 1e-3


def test_sphere_mass_and_inertia():
    mass, inertia = sphere_mass_inertia(np.array([2e-3]), np.array([2500.0]))
    m = 4.0 / 3.0 * math.pi * 8e-9 * 2500.0  # 8.3776e-5 kg
    assert mass[0] == pytest.approx(m, rel=1e-12)
    assert inertia[0] == pytest.approx(0.4 * m * 4e-6, rel=1e-12)
    sim = bonded_pair()
    assert sim.mass[0] == pytest.approx(4.0 / 3.0 * math.pi * R ** 3 * RHO, rel=1e-12)
    assert sim.inv_inertia[0] == pytest.approx(1.0 / (0.4 * sim.mass[0] * R ** 2), rel=1e-12)


def test_bond_read_outs():
    prm = params(families=(family(softening_ratio=1.0), family()))
    sim = bonded_pair(prm=prm)
    fam = prm.families[0]
    # k_n = E_b pi Rb^2 / L0 with Rb = 1 mm, L0 = 2 mm: 30e9 * pi * 1e-6 / 2e-3
    assert sim.bond_normal_stiffness[0] == pytest.approx(30e9 * math.pi * 1e-6 / 2e-3, rel=1e-12)
    u0 = fam.tensile_strength / fam.modulus * 2 * R  # (sigma_t / E_b) L0 = 3.333e-7 m
    assert sim.bond_onset_opening[0] == pytest.approx(u0, rel=1e-12)
    assert sim.family_params is sim.family  # the old name still reads the table
    assert sim.bond_intact.tolist() == [True]
    assert sim.bond_damage().tolist() == [0.0]
    # kappa half way between u0 and uf = 2 u0: D = 1 - u0 (0.5 u0) / (1.5 u0 u0) = 2/3
    sim.bond_kappa[0] = 1.5 * u0
    assert sim.bond_damage()[0] == pytest.approx(2.0 / 3.0, rel=1e-12)
    sim.bond_state[0] = kernels.BOND_BROKEN_TENSION
    assert sim.bond_damage().tolist() == [1.0]
    assert sim.bond_intact.tolist() == [False]


def test_platen_read_outs():
    x = np.array([[0.0, 0.0, 1e-3]])
    sim = Simulation(x, np.array([1e-3]), np.zeros(1, np.int8),
                     BondSet.empty(), params(),
                     platens=Platens(z_bottom=0.0, z_top=3e-3, wall_radius=5e-3))
    assert (sim.platen_z_bottom, sim.platen_z_top, sim.wall_radius) == (0.0, 3e-3, 5e-3)
    assert sim.platen_gap == pytest.approx(3e-3)


def test_energy_and_timestep_modules_are_what_the_simulation_reports():
    sim = bonded_pair()
    sim.x[1, 0] += 1e-8
    sim.evaluate_forces()
    kn = sim.bond_normal_stiffness[0]
    # only the bond is stretched: k_n u^2 / 2
    assert energy.elastic_energy(sim) == pytest.approx(0.5 * kn * 1e-16, rel=1e-6)
    assert energy.elastic_energy(sim) == sim.elastic_energy()
    assert energy.energy_budget(sim) == sim.energy_budget()
    # the bond (k_n = 4.71e7 N/m) is stiffer than the contact it would become,
    # pi Rb^2 / (2 r / E) = pi r E / 2 = 3.14e7 N/m
    k_contact = timestep.contact_stiffness(np.array([R]), np.array([R]),
                                           np.array([20e9]), np.array([20e9]))[0]
    assert k_contact == pytest.approx(math.pi * R * 20e9 / 2, rel=1e-12)
    # rotation limits: K_rot = k_n Rb^2 (0.5 max(0.5, alpha) + alpha (L0 / 2)^2 / Rb^2)
    # = 0.65 k_n Rb^2 with alpha = 0.4, I = 0.4 m r^2: dt_crit = sqrt(0.4 m / (0.65 k_n))
    m = sim.mass[0]
    assert timestep.critical_time_step(sim) == pytest.approx(math.sqrt(0.4 * m / (0.65 * kn)),
                                                             rel=1e-12)
    assert timestep.critical_time_step(sim) == sim.critical_time_step() == sim.dt_crit
