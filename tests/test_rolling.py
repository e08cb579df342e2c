"""The contacts' rolling and twisting resistance (`contacts.rolling_friction`,
eta; docs/model.md, Contacts) against numbers worked out here from its
definition: springs k_r = k_t Rbar^2 (Rbar = r_i r_j / (r_i + r_j)) on the
bending and twisting parts of the relative rotation theta_j - theta_i
accumulated while the spheres touch, each moment capped at eta Rbar F_n; the
moment M acts +M on i and -M on j. Then the energy it stores and dissipates,
its history across a broken bond and the neighbour-list rebuilds, and that
without it (eta 0) nothing changes."""

import math

import numpy as np
import pytest

from dem_size.core import AGGREGATE, MORTAR, BondSet, Phase, Simulation, kernels
from dem_size.config.material import load_material
from helpers import breaking_block, params

E_M, E_A = 20e9, 50e9
PHASES = (Phase(2400.0, E_M, 0.5), Phase(2700.0, E_A, 0.6))
N = np.array([0.36, -0.48, 0.8])
E1 = np.array([0.8, 0.6, 0.0])
E2 = np.cross(N, E1)
R_I, R_J = 1.0e-3, 1.6e-3  # a mortar sphere against an aggregate


def rolling_pair(delta, eta, shear_ratio=0.35):
    x_i = np.array([0.2e-3, 0.1e-3, -0.3e-3])
    x = np.array([x_i, x_i + (R_I + R_J - delta) * N])
    prm = params(phases=PHASES, contact_shear_ratio=shear_ratio, rolling_friction=eta)
    sim = Simulation(x, np.array([R_I, R_J]), np.array([MORTAR, AGGREGATE], dtype=np.int8),
                     BondSet.empty(), prm, threads=1)
    assert sim.pair_j.tolist() == [1]
    kn = math.pi * R_I ** 2 / (R_I / E_M + R_J / E_A)
    return sim, kn, shear_ratio * kn


def rolling_spins(a, twist):
    """Spins under which the contact points do not slide (w_j x d_cj = w_i x
    d_ci for the tangential spins, w x n = 0 for the twisting ones): only the
    rolling law acts besides the normal spring. The relative rotation rate
    w_j - w_i is -(1 + r_i / r_j) a E1 in the tangent plane and its twist
    rate ``twist`` about n."""
    w_i = a * E1 + 0.3 * twist * N
    w_j = -(R_I / R_J) * a * E1 + 1.3 * twist * N
    return w_i, w_j


@pytest.mark.parametrize("eta", [0.05, 0.3])
def test_rolling_and_twisting_springs_and_their_caps(eta):
    delta = 1.2e-6
    sim, kn, kt = rolling_pair(delta, eta)
    rbar = R_I * R_J / (R_I + R_J)
    kr = kt * rbar ** 2
    m_max = eta * rbar * kn * delta
    a, twist = 40.0, 25.0
    w_i, w_j = rolling_spins(a, twist)
    bend_rate = -(1.0 + R_I / R_J) * a * E1
    # steps to reach 1.6 times the larger of the two caps' rotations
    steps = int(1.6 * m_max / (kr * min(np.linalg.norm(bend_rate), twist) * sim.dt)) + 2
    capped = [False, False]
    for k in range(1, steps + 1):
        sim.v[:] = 0.0
        sim.w[:] = [w_i, w_j]
        sim.evaluate_forces()
        bend = kr * k * sim.dt * bend_rate
        tw = kr * k * sim.dt * twist
        if np.linalg.norm(bend) > m_max:
            bend *= m_max / np.linalg.norm(bend)
            capped[0] = True
        if abs(tw) > m_max:
            tw *= m_max / abs(tw)
            capped[1] = True
        m = bend + tw * N
        f = kn * delta
        np.testing.assert_allclose(sim.force[1], f * N, rtol=1e-9, atol=1e-9 * f)
        np.testing.assert_allclose(sim.torque[0], m, rtol=1e-9, atol=1e-9 * m_max)
        np.testing.assert_allclose(sim.torque[1], -m, rtol=1e-9, atol=1e-9 * m_max)
    assert capped == [True, True]


def test_no_rolling_resistance_without_eta():
    sim, kn, kt = rolling_pair(1.2e-6, 0.0)
    w_i, w_j = rolling_spins(40.0, 25.0)
    for _ in range(50):
        sim.w[:] = [w_i, w_j]
        sim.evaluate_forces()
    assert np.abs(sim.torque).max() <= 1e-12 * kn * 1.2e-6 * R_I
    assert sim.pair_roll.shape == (0, kernels.N_ROLL)


def test_rolling_spring_energy_and_the_dissipation_of_its_caps():
    """Below the caps the springs store k_r (|bend|^2 + twist^2) / 2; rolling on
    at the caps dissipates m_max per radian of relative rotation, bending and
    twisting each (the tangential springs, not loaded, dissipate nothing)."""
    delta, eta = 1.2e-6, 0.1
    sim, kn, kt = rolling_pair(delta, eta)
    rbar = R_I * R_J / (R_I + R_J)
    kr = kt * rbar ** 2
    m_max = eta * rbar * kn * delta
    a, twist = 40.0, 25.0
    w_i, w_j = rolling_spins(a, twist)
    bend_rate = (1.0 + R_I / R_J) * a
    e_normal = 0.5 * kn * delta ** 2
    k = 3
    for _ in range(k):
        sim.w[:] = [w_i, w_j]
        sim.evaluate_forces()
    rot_b, rot_t = k * sim.dt * bend_rate, k * sim.dt * twist
    assert kr * max(rot_b, rot_t) < m_max  # still elastic
    assert sim.elastic_energy() == pytest.approx(
        e_normal + 0.5 * kr * (rot_b ** 2 + rot_t ** 2), rel=1e-9)
    assert sim.energy_budget()["friction_j"] == 0.0
    steps = int(20 * m_max / (kr * twist * sim.dt))
    for _ in range(steps):
        sim.w[:] = [w_i, w_j]
        sim.evaluate_forces()
    rot_b, rot_t = (k + steps) * sim.dt * bend_rate, (k + steps) * sim.dt * twist
    # each spring sits at m_max (energy m_max^2 / (2 k_r)) and has dissipated
    # m_max times the rotation beyond the one that loaded it to the cap (to
    # the trapezoidal booking of the one step that crosses the cap: a few 1e-7)
    stick = m_max / kr
    expected = m_max * (rot_b - stick) + m_max * (rot_t - stick)
    assert sim.energy_budget()["friction_j"] == pytest.approx(expected, rel=1e-5)
    assert sim.elastic_energy() == pytest.approx(e_normal + m_max ** 2 / kr, rel=1e-9)


def test_energy_balance_and_threads_of_a_broken_block_with_rolling_resistance():
    """Bonds break and become contacts, the broken ones leave the bond loop
    (compaction) and the neighbour list is rebuilt: the rolling histories go
    with them, the energy budget still closes, one and two threads agree to
    the bit, and the resistance changes the run."""
    one = breaking_block(threads=1, rolling_friction=0.2)
    two = breaking_block(threads=2, rolling_friction=0.2)
    free = breaking_block(threads=1)
    for sim in (one, two, free):
        sim.run(4000)
    assert one.n_compactions >= 1 and one.n_rebuilds > 1
    rolling = np.abs(one.pair_roll).sum(axis=1) > 0
    assert rolling.sum() > 10
    # measured 0.0017; the rolling caps dissipate about 1.5 % of the supply,
    # so a budget without them would not pass
    assert one.energy_budget()["balance_error"] < 0.005
    for name in ("x", "w", "force", "torque", "bond_state", "pair_roll"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)
    assert not np.array_equal(one.torque, free.torque)


def test_the_material_key_and_run_ids(tmp_path):
    """contacts.rolling_friction is read from a material file (absent: 0) and a
    negative one refused; eta 0 keeps the run ids of the materials before it."""
    from dem_size.config import ConfigError
    from dem_size.config.study import RunSpec
    import yaml
    here = load_material(None)
    # a float, as the kernels' warm-up compiles them (an int would compile twice)
    assert type(here.model_parameters().rolling_friction) is float
    assert here.model_parameters().rolling_friction == 0.0
    data = yaml.safe_load(open(here.source))
    data["contacts"].pop("rolling_friction", None)
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump(data))
    data["contacts"]["rolling_friction"] = 0.15
    new = tmp_path / "new.yaml"
    new.write_text(yaml.safe_dump(data))
    m_old, m_new = load_material(old), load_material(new)
    assert m_new.model_parameters().rolling_friction == 0.15
    spec = RunSpec(diameter_mm=50.0, aspect_ratio=2.0, end_friction=0.2, seed=0,
                   transits_to_peak=240)
    assert spec.run_id(m_old) == spec.run_id(here)
    assert "rolling_friction" not in spec.resolved(here)["material"]["contacts"]
    assert spec.resolved(m_new)["material"]["contacts"]["rolling_friction"] == 0.15
    assert spec.run_id(m_new) != spec.run_id(here)
    data["contacts"]["rolling_friction"] = -0.1
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"bad.yaml.*contacts.rolling_friction"):
        load_material(bad)


@pytest.mark.parametrize("eta", [0.0, 0.2])
def test_critical_time_step_counts_the_rolling_spring_of_a_bond_once_broken(eta):
    """A mortar sphere bonded (itz) to an aggregate, with no bending or
    twisting stiffness of the bond (rotational_stiffness_factor 0, as YADE's
    CPM): by hand, K^rot_i = k_r + k_s arm_i^2 with k_r = alpha_c k_n,c Rbar^2
    the rolling spring of the contact the bond becomes (0 without a rolling
    resistance), k_s = max(alpha_itz, alpha_c) max(k_n,bond, k_n,c) and arm_i
    = L0 r_i / (r_i + r_j); K_i = max(k_n,bond, k_n,c); dt_crit the smallest
    of sqrt(m_i / K_i) and sqrt(0.4 m_i r_i^2 / K^rot_i)."""
    alpha_c = 0.35
    prm = params(phases=PHASES, contact_shear_ratio=alpha_c, rolling_friction=eta,
                 rotational_stiffness_factor=0.0)
    r = np.array([R_I, R_J])
    phase = np.array([MORTAR, AGGREGATE], dtype=np.int8)
    l0 = 1.02 * (R_I + R_J)
    x = np.array([[0.0, 0.0, 0.0], (l0 * N).tolist()])
    sim = Simulation(x, r, phase, BondSet.from_pairs(x, r, phase, [0], [1]), prm, threads=1)
    assert sim.pair_j.shape[0] == 0 and len(sim.bonds) == 1
    itz = prm.families[1]
    rb = R_I
    kn = max(itz.modulus * math.pi * rb ** 2 / l0,
             math.pi * rb ** 2 / (R_I / E_M + R_J / E_A))
    kn_c = math.pi * rb ** 2 / (R_I / E_M + R_J / E_A)
    ks = max(itz.shear_ratio, alpha_c) * kn
    kr = alpha_c * kn_c * (R_I * R_J / (R_I + R_J)) ** 2 if eta > 0 else 0.0
    dts = []
    for p, rho in ((0, PHASES[0].density), (1, PHASES[1].density)):
        m = 4.0 / 3.0 * math.pi * r[p] ** 3 * rho
        arm = l0 * r[p] / (R_I + R_J)
        dts += [math.sqrt(m / kn), math.sqrt(0.4 * m * r[p] ** 2 / (kr + ks * arm ** 2))]
    assert sim.dt_crit == pytest.approx(min(dts), rel=1e-12)
    # the mortar sphere's translation governs without the rolling spring, its
    # rotation with it
    assert min(dts) == (dts[1] if eta > 0 else dts[0])
