"""The cohesive bond law (MODEL.md section 3) against numbers derived by hand."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dem_size.core import MORTAR, AGGREGATE, kernels
from helpers import bond_stiffness, bonded_pair, family, params

R = 1e-3
L0 = 2 * R


def pull(sim, u):
    """Move particle 1 by u along the bond axis and evaluate the forces."""
    sim.x[1] = sim.x0[1] + np.array([u, 0.0, 0.0])
    sim.evaluate_forces()


# 1. normal force and brittle tensile failure ---------------------------------
@pytest.mark.parametrize("u", [1e-9, -3e-9, 2.5e-8])
def test_normal_force_is_kn_times_opening(u):
    prm = params()
    sim = bonded_pair(prm=prm)
    kn = bond_stiffness(prm, R, L0)[0]
    pull(sim, u)
    expected = kn * u  # tension positive; j is pulled back towards i
    assert sim.force[1, 0] == pytest.approx(-expected, rel=1e-9)
    assert sim.force[0, 0] == pytest.approx(expected, rel=1e-9)
    assert abs(sim.force[1, 1]) + abs(sim.force[1, 2]) < 1e-12 * abs(expected)


def test_itz_bond_uses_its_own_family():
    prm = params()
    sim = bonded_pair(r_i=1e-3, r_j=2e-3, prm=prm, phases=(MORTAR, AGGREGATE))
    kn = bond_stiffness(prm, 1e-3, 3e-3, f=1)[0]  # Rb = min(r_i, r_j) (Eq. 3)
    sim.x[1] = sim.x0[1] + [1e-9, 0, 0]
    sim.evaluate_forces()
    assert sim.force[1, 0] == pytest.approx(-kn * 1e-9, rel=1e-9)


def test_brittle_bond_breaks_when_sigma_reaches_sigma_t():
    prm = params()
    fam = prm.families[0]
    u_t = fam.tensile_strength * L0 / fam.modulus  # sigma = E u / L0 = sigma_t
    sim = bonded_pair(prm=prm)
    pull(sim, 0.999 * u_t)
    assert sim.bond_state[0] == kernels.BOND_INTACT
    kn = bond_stiffness(prm, R, L0)[0]
    assert -sim.force[1, 0] == pytest.approx(kn * 0.999 * u_t, rel=1e-9)  # F_n = k_n u_n
    sigma = -sim.force[1, 0] / (math.pi * R ** 2)
    assert sigma == pytest.approx(0.999 * fam.tensile_strength, rel=1e-9)
    pull(sim, 1.001 * u_t)
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION
    # broken and separated: no force at all, and it never comes back
    assert np.all(sim.force == 0.0)
    pull(sim, 0.5 * u_t)
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION
    assert np.all(sim.force == 0.0)
    log = sim.break_log()
    assert len(log.step) == 1 and log.mode[0] == kernels.BOND_BROKEN_TENSION
    assert log.family[0] == 0
    assert log.position[0] == pytest.approx([R + 0.5 * 1.001 * u_t, 0, 0], abs=1e-12)


def test_moment_raises_the_tensile_stress():
    """sigma = F_n / A + beta |M_b| Rb / I_b: a bending moment alone can break a bond."""
    prm = params(families=(family(moment_factor=1.0), family()))
    fam = prm.families[0]
    kb = bond_stiffness(prm, R, L0)[2]
    i_b = math.pi * R ** 4 / 4
    theta_t = fam.tensile_strength * i_b / (R * kb)  # beta kb theta Rb / I_b = sigma_t
    for factor, state in ((0.99, kernels.BOND_INTACT), (1.01, kernels.BOND_BROKEN_TENSION)):
        sim = bonded_pair(prm=prm)
        th = factor * theta_t
        sim.theta[0] = [0, 0, -th / 2]  # equal radii: counter-rotation is pure bending
        sim.theta[1] = [0, 0, th / 2]
        sim.evaluate_forces()
        assert sim.bond_state[0] == state


# 2. shear force and Mohr-Coulomb failure -----------------------------------------
def shear(sim, s, u=0.0):
    sim.x[1] = sim.x0[1] + np.array([u, s, 0.0])
    sim.evaluate_forces()


def test_shear_force_is_ks_times_displacement():
    prm = params()
    sim = bonded_pair(prm=prm)
    ks = bond_stiffness(prm, R, L0)[1]
    s = 1e-10
    shear(sim, s)
    assert sim.force[1, 1] == pytest.approx(-ks * s, rel=1e-6)  # n tilts by s / L0 ~ 5e-8
    assert sim.force[0, 1] == pytest.approx(ks * s, rel=1e-6)
    # the shear force acts at the contact point: torque d_ci x F_i on i
    assert sim.torque[0, 2] == pytest.approx(R * ks * s, rel=1e-6)


def test_shear_failure_at_cohesion_and_raised_by_compression():
    prm = params()
    fam = prm.families[0]
    kn, ks, _, _ = bond_stiffness(prm, R, L0)
    area = math.pi * R ** 2
    s_c = fam.cohesion * area / ks  # tau = ks s / A reaches c
    for factor, state in ((0.999, kernels.BOND_INTACT), (1.001, kernels.BOND_BROKEN_SHEAR)):
        sim = bonded_pair(prm=prm)
        shear(sim, factor * s_c)
        assert sim.bond_state[0] == state
    # under compression F_n < 0: tau_c = c - (F_n / A) tan(phi) > c
    u = -5e-7
    tau_c = fam.cohesion - (kn * u / area) * math.tan(math.radians(fam.friction_angle_deg))
    s_c2 = tau_c * area / ks
    assert s_c2 > 1.2 * s_c
    # (1 % margins: shearing by s also tilts n, a second-order change of F_n)
    for factor, state in ((0.99, kernels.BOND_INTACT), (1.01, kernels.BOND_BROKEN_SHEAR)):
        sim = bonded_pair(prm=prm)
        shear(sim, factor * s_c2, u=u)
        assert sim.bond_state[0] == state


# 3. bending and twisting ------------------------------------------------------
def test_bending_moment_is_kb_theta():
    prm = params()
    kb = bond_stiffness(prm, R, L0)[2]
    sim = bonded_pair(prm=prm)
    th = 1e-6
    sim.theta[0] = [0, 0, -th / 2]
    sim.theta[1] = [0, 0, th / 2]
    sim.evaluate_forces()
    assert sim.torque[1, 2] == pytest.approx(-kb * th, rel=1e-9)
    assert sim.torque[0, 2] == pytest.approx(kb * th, rel=1e-9)
    assert np.abs(sim.force).max() < 1e-9 * kb * th / R


def test_twisting_moment_is_kt_theta():
    prm = params()
    kt = bond_stiffness(prm, R, L0)[3]
    sim = bonded_pair(prm=prm)
    th = 2e-6
    sim.theta[1] = [th, 0, 0]  # about the bond axis: the contact point does not move
    sim.evaluate_forces()
    assert sim.torque[1, 0] == pytest.approx(-kt * th, rel=1e-9)
    assert sim.torque[0, 0] == pytest.approx(kt * th, rel=1e-9)
    assert np.abs(sim.force).max() < 1e-9 * kt * th / R


def test_rotational_stiffness_factor_zero_removes_bending_and_twisting():
    prm = params(rotational_stiffness_factor=0.0)
    sim = bonded_pair(prm=prm)
    sim.theta[1] = [1e-6, 0, 0]
    sim.evaluate_forces()
    assert np.all(sim.torque == 0.0)


# 4. rigid-body motion ---------------------------------------------------------
def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def test_rigid_translation_gives_no_force():
    prm = params()
    kn = bond_stiffness(prm, R, L0)[0]
    sim = bonded_pair(r_i=1.3e-3, r_j=0.7e-3, gap=0.2e-3, prm=prm)
    sim.x += np.array([3e-4, -2e-4, 5e-4])
    sim.evaluate_forces()
    scale = kn * L0  # the force of a unit strain
    assert np.abs(sim.force).max() < 1e-12 * scale
    assert np.abs(sim.torque).max() < 1e-12 * scale * R


def test_small_rigid_rotation_gives_no_force():
    prm = params()
    kn = bond_stiffness(prm, R, L0)[0]
    sim = bonded_pair(r_i=1.3e-3, r_j=0.7e-3, gap=0.2e-3, prm=prm)
    axis = np.array([0.3, -0.5, 0.8])
    phi = 1e-6
    rot = rotation(axis, phi)
    centre = sim.x0.mean(axis=0)
    sim.x[:] = (sim.x0 - centre) @ rot.T + centre
    sim.theta[:] = phi * axis / np.linalg.norm(axis)
    sim.evaluate_forces()
    scale = kn * L0
    # second-order terms of the small-rotation kinematics are ~phi^2 = 1e-12
    assert np.abs(sim.force).max() < 1e-10 * scale
    assert np.abs(sim.torque).max() < 1e-10 * scale * R


# 5. tension softening ---------------------------------------------------------
@pytest.mark.parametrize("ratio", [1.0, 3.0])
def test_softening_energy_equals_the_linear_softening_law(ratio):
    prm = params(families=(family(softening_ratio=ratio), family()))
    fam = prm.families[0]
    kn = bond_stiffness(prm, R, L0)[0]
    u0 = fam.tensile_strength * L0 / fam.modulus
    uf = (1 + ratio) * u0
    sim = bonded_pair(prm=prm)
    us = np.linspace(0.0, 1.05 * uf, 4001)
    forces = []
    for u in us:
        pull(sim, u)
        forces.append(-sim.force[1, 0])
    forces = np.array(forces)
    work = float(np.sum(0.5 * (forces[1:] + forces[:-1]) * np.diff(us)))
    expected = 0.5 * kn * u0 * uf  # area of the triangle under the law
    assert work == pytest.approx(expected, rel=0.01)
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION
    # peak force at onset, then a linear fall
    k = np.searchsorted(us, 0.5 * (u0 + uf))
    assert forces[k] == pytest.approx(kn * u0 * (uf - us[k]) / (uf - u0), rel=1e-9)


def test_damage_is_irreversible():
    prm = params(families=(family(softening_ratio=2.0), family()))
    fam = prm.families[0]
    kn = bond_stiffness(prm, R, L0)[0]
    u0 = fam.tensile_strength * L0 / fam.modulus
    sim = bonded_pair(prm=prm)
    pull(sim, 2.0 * u0)  # damage D = 1 - u0 (uf - u) / (u (uf - u0)) = 0.75
    pull(sim, 0.5 * u0)  # unloading: the stiffness stays (1 - D) kn
    assert -sim.force[1, 0] == pytest.approx(0.25 * kn * 0.5 * u0, rel=1e-9)
    assert sim.bond_state[0] == kernels.BOND_INTACT


# 6. action = reaction and angular momentum (property-based) -----------------
vec = st.tuples(*[st.floats(-1.0, 1.0)] * 3)


@settings(max_examples=60, deadline=None)
@given(r_i=st.floats(0.5e-3, 3e-3), r_j=st.floats(0.5e-3, 3e-3), gap=st.floats(-0.1, 0.4),
       du=vec, dth_i=vec, dth_j=vec, shift=vec, agg=st.booleans(), broken=st.booleans())
def test_forces_balance_and_torques_conserve_angular_momentum(r_i, r_j, gap, du, dth_i, dth_j,
                                                              shift, agg, broken):
    prm = params()
    phases = (MORTAR, AGGREGATE if agg else MORTAR)
    sim = bonded_pair(r_i, r_j, gap=gap * (r_i + r_j), prm=prm, phases=phases)
    if broken:  # a broken bond acts as a contact: check that law too
        sim.bond_state[0] = kernels.BOND_BROKEN_SHEAR
        sim.bond_geom[0, :3] = 0.0
    scale = 1e-7 * (r_i + r_j)
    sim.x[1] += scale * np.array(du)
    sim.x += 1e-2 * np.array(shift)
    sim.theta[0] = 1e-5 * np.array(dth_i)
    sim.theta[1] = 1e-5 * np.array(dth_j)
    sim.evaluate_forces()
    f, t, x = sim.force, sim.torque, sim.x
    fmag = np.abs(f).max()
    np.testing.assert_array_equal(f[0], -f[1])
    lever = np.abs(x).max() + r_i + r_j
    moment = np.cross(x[0], f[0]) + np.cross(x[1], f[1]) + t[0] + t[1]
    assert np.abs(moment).max() <= 1e-9 * (fmag * lever + np.abs(t).max()) + 1e-300


# Eq. 1 and the phase rule ------------------------------------------------------
def test_bonds_follow_eq1_and_never_join_two_aggregates():
    from dem_size.core import create_bonds
    from helpers import lattice
    x, radius, phase = lattice((5, 5, 5), jitter=0.02, seed=7, aggregate_fraction=0.4)
    radius = radius * np.random.default_rng(2).uniform(0.8, 1.0, len(radius))
    gamma = 0.3
    bonds = create_bonds(x, radius, phase, gamma)
    d = np.linalg.norm(x[:, None] - x[None], axis=-1) / (radius[:, None] + radius[None])
    agg = phase == AGGREGATE
    want = {(i, j) for i, j in zip(*np.nonzero(d <= 1 + gamma))
            if i < j and not (agg[i] and agg[j])}
    assert set(zip(bonds.i.tolist(), bonds.j.tolist())) == want
    both_mortar = (~agg[bonds.i]) & (~agg[bonds.j])
    np.testing.assert_array_equal(bonds.family == 0, both_mortar)
    np.testing.assert_allclose(bonds.rb, np.minimum(radius[bonds.i], radius[bonds.j]))
    with pytest.raises(ValueError, match="gamma"):
        create_bonds(x, radius, phase, 0.0)
