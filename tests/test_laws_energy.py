"""Absolute checks of the stored energies (beside the energy-closure tests of
tests/test_energy.py, which compare the code with itself: a stiffness error
shared by a force and its energy would pass them, not these). Each energy is
worked out by hand from MODEL.md for an asymmetric scene."""

import math

import numpy as np
import pytest

from dem_size.core import AGGREGATE, MORTAR, BondSet, Platens, Simulation, kernels
from test_laws_bonds import E1, E2, N, PRM, Bond, place
from test_laws_contacts_motion import E_A, E_M, PHASES, mass
from helpers import params


@pytest.mark.parametrize("case", ["itz_small_mortar_first", "mm_j_smaller"])
def test_bond_elastic_energy_by_hand(case):
    """Bond elastic energy (1 - D) (k_n u_n^2 + k_s |u_s|^2 + k_b |th_b|^2 +
    k_t th_t^2) / 2, each stiffness by hand (MODEL.md section 3): the bond is
    opened by u, sheared by turning its axis by psi (|u_s| = L0 sin(psi)), bent
    by c about E2 without moving the contact points and twisted by t about the
    axis; then the same after damage."""
    b = Bond(case)
    sim = b.sim()
    u = 0.3 * b.u0
    sin_psi = 0.2 * b.fam.cohesion / (b.fam.shear_ratio * b.fam.modulus)
    cos_psi = math.sqrt(1 - sin_psi ** 2)
    m = cos_psi * N + sin_psi * E1
    bend_axis = E2  # perpendicular to the turned axis m as well
    c = 0.2 * b.u0 / (b.beta * b.rb)
    t = 0.3 * b.u0 / b.rb
    th_i = -b.rho_j * c * bend_axis
    th_j = b.rho_i * c * bend_axis + t * m
    place(sim, (b.l0 + u) * m, shift=(1e-5, -2e-5, 3e-5), theta_i=th_i, theta_j=th_j)
    assert sim.bond_state[0] == kernels.BOND_INTACT
    # |u_s|: turning the axis shears by L0 sin(psi) along t; opening along m adds none;
    # the rho-weighted bending moves no contact point; the twist about m neither
    energy = 0.5 * (b.kn * u ** 2 + b.ks * (b.l0 * sin_psi) ** 2 + b.kb * c ** 2 + b.kt * t ** 2)
    assert sim.elastic_energy() == pytest.approx(energy, rel=1e-9)
    # damaged: pulled to kappa = 1.5 u0, then back to the state above
    kappa = 1.5 * b.u0
    place(sim, (b.l0 + kappa) * N)
    place(sim, (b.l0 + u) * m, shift=(1e-5, -2e-5, 3e-5), theta_i=th_i, theta_j=th_j)
    g = b.u0 * (b.uf - kappa) / (kappa * (b.uf - b.u0))
    assert sim.elastic_energy() == pytest.approx(g * energy, rel=1e-9)


def test_contact_and_platen_energy_by_hand():
    """Contact energy (k_n delta^2 + alpha_c k_n |s|^2) / 2 with
    k_n = pi Rb^2 / (r_i / E_i + r_j / E_j), and platen-contact energy
    (pi r E delta^2 + alpha_c pi r E |s|^2) / 2, the tangential springs s
    grown by sliding (below the Coulomb limit) for a known number of steps."""
    alpha_c = 0.3
    prm = params(phases=PHASES, contact_shear_ratio=alpha_c)
    r = np.array([1.0e-3, 1.6e-3, 1.3e-3])
    phase = np.array([MORTAR, AGGREGATE, AGGREGATE], dtype=np.int8)
    delta, delta_p = 1.2e-6, 0.8e-6
    x0 = np.array([0.0, 0.0, 10e-3])
    x = np.array([x0, x0 + (r[0] + r[1] - delta) * N, [8e-3, 0.0, r[2] - delta_p]])
    sim = Simulation(x, r, phase, BondSet.empty(), prm,
                     platens=Platens(0.0, 0.05, end_friction=0.5), threads=1)
    assert sim.pair_i.tolist() == [0] and sim.pair_j.tolist() == [1]
    kn = math.pi * r[0] ** 2 / (r[0] / E_M + r[1] / E_A)
    kn_p = math.pi * r[2] * E_A
    v = np.zeros((3, 3))
    v[1] = 0.05 * E1
    v[2] = [0.03, -0.04, 0.0]
    steps = 20
    for _ in range(steps):
        sim.v[:] = v
        sim.w[:] = 0.0
        sim.evaluate_forces()
    s = steps * sim.dt * 0.05
    s_p = steps * sim.dt * 0.05  # |(0.03, -0.04)| = 0.05
    assert alpha_c * kn * s < 0.5 * kn * delta and alpha_c * kn_p * s_p < 0.5 * kn_p * delta_p
    energy = 0.5 * kn * (delta ** 2 + alpha_c * s ** 2) + 0.5 * kn_p * (
        delta_p ** 2 + alpha_c * s_p ** 2)
    assert sim.elastic_energy() == pytest.approx(energy, rel=1e-9)


def test_kinetic_energy_by_hand():
    """Kinetic energy sum of m v^2 / 2 + I |w|^2 / 2 with m = 4/3 pi r^3 rho
    and I = 2/5 m r^2, for spheres of both phases given velocities and spins."""
    prm = params(phases=PHASES)
    r = np.array([1.0e-3, 1.6e-3])
    phase = np.array([MORTAR, AGGREGATE], dtype=np.int8)
    delta = 1e-7  # touching, so that a stiffness sets the time step
    x = np.array([[0.0, 0.0, 0.0], (r[0] + r[1] - delta) * N])
    sim = Simulation(x, r, phase, BondSet.empty(), prm, threads=1)
    v = np.array([[0.1, -0.2, 0.05], [0.0, 0.3, -0.1]])
    w = np.array([[40.0, 0.0, -25.0], [10.0, 60.0, 5.0]])
    sim.set_velocity(v, w)
    energy = sum(0.5 * mass(r[p], phase[p]) * (v[p] @ v[p])
                 + 0.5 * 0.4 * mass(r[p], phase[p]) * r[p] ** 2 * (w[p] @ w[p]) for p in range(2))
    assert sim.kinetic_energy() == pytest.approx(energy, rel=1e-12)
    elastic = 0.5 * math.pi * r[0] ** 2 / (r[0] / E_M + r[1] / E_A) * delta ** 2
    assert sim.energy_budget()["initial_j"] == pytest.approx(energy + elastic, rel=1e-9)
