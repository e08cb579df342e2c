"""Contacts, platens, local damping and the critical time step (MODEL.md
sections 4-6) on ASYMMETRIC scenes, against numbers worked out by hand (closed
forms or a few lines of numpy written from MODEL.md here, never the package's
own formulas): unequal radii, both phases, contact normals along no
coordinate axis, spins as well as velocities."""

import math

import numpy as np
import pytest

from dem_size.core import (AGGREGATE, MORTAR, BondFamily, BondSet, ModelParameters, Phase,
                           Platens, Simulation)
from helpers import params

E_M, E_A = 20e9, 50e9  # contact moduli of mortar and aggregate [Pa]
RHO_M, RHO_A = 2400.0, 2700.0
MU_M, MU_A = 0.5, 0.6
PHASES = (Phase(RHO_M, E_M, MU_M), Phase(RHO_A, E_A, MU_A))
MODULUS = {MORTAR: E_M, AGGREGATE: E_A}
DENSITY = {MORTAR: RHO_M, AGGREGATE: RHO_A}
FRICTION = {MORTAR: MU_M, AGGREGATE: MU_A}

N = np.array([0.36, -0.48, 0.8])
E1 = np.array([0.8, 0.6, 0.0])
E2 = np.cross(N, E1)

CONTACTS = {
    "mortar_aggregate": (1.0e-3, 1.6e-3, MORTAR, AGGREGATE),
    "aggregate_mortar": (1.5e-3, 0.9e-3, AGGREGATE, MORTAR),
    "aggregate_aggregate": (1.2e-3, 1.7e-3, AGGREGATE, AGGREGATE),
}


def mass(r, phase):
    return 4.0 / 3.0 * math.pi * r ** 3 * DENSITY[phase]


def contact_pair(case, delta, prm):
    r_i, r_j, p_i, p_j = CONTACTS[case]
    x_i = np.array([0.2e-3, 0.1e-3, -0.3e-3])
    x = np.array([x_i, x_i + (r_i + r_j - delta) * N])
    sim = Simulation(x, np.array([r_i, r_j]), np.array([p_i, p_j], dtype=np.int8),
                     BondSet.empty(), prm, threads=1)
    assert sim.pair_j.tolist() == [1]
    return sim


def contact_kn(r_i, r_j, p_i, p_j):
    """k_n = pi Rb^2 / (r_i / E_i + r_j / E_j), Rb = min(r_i, r_j)."""
    return math.pi * min(r_i, r_j) ** 2 / (r_i / MODULUS[p_i] + r_j / MODULUS[p_j])


@pytest.mark.parametrize("case", list(CONTACTS))
def test_contact_normal_spring_of_two_phases(case):
    """Contact normal spring, F = k_n delta along n, k_n = pi Rb^2 /
    (r_i / E_i + r_j / E_j) (moduli in series), delta = r_i + r_j - |d|: j is
    pushed along +n, i along -n; a normal force makes no torque."""
    r_i, r_j, p_i, p_j = CONTACTS[case]
    delta = 1.3e-6
    sim = contact_pair(case, delta, params(phases=PHASES))
    f = contact_kn(r_i, r_j, p_i, p_j) * delta
    np.testing.assert_allclose(sim.force[1], f * N, rtol=1e-9, atol=1e-12 * f)
    np.testing.assert_allclose(sim.force[0], -f * N, rtol=1e-9, atol=1e-12 * f)
    assert np.abs(sim.torque).max() <= 1e-12 * f * r_i


@pytest.mark.parametrize("case", list(CONTACTS))
def test_contact_tangential_spring_coulomb_cap_and_arms(case):
    """Contact tangential spring k_t = alpha_c k_n on the accumulated
    tangential displacement of the contact points, capped at mu |F_n| with mu
    the smaller friction of the two phases. The contact points move with
    v + w x d_c, d_ci = rho_i d, d_cj = -rho_j d (rho_i = r_i / (r_i + r_j)),
    so with velocities and spins held the spring grows by the tangential part
    of dv = (v_j + w_j x d_cj) - (v_i + w_i x d_ci) times dt each step, until
    it slips; the forces act at the contact points: T_i = d_ci x F_i,
    T_j = d_cj x F_j."""
    r_i, r_j, p_i, p_j = CONTACTS[case]
    prm = params(phases=PHASES, contact_shear_ratio=0.35)
    delta = 1e-6
    sim = contact_pair(case, delta, prm)
    kn = contact_kn(r_i, r_j, p_i, p_j)
    kt = 0.35 * kn
    mu = min(FRICTION[p_i], FRICTION[p_j])
    d = (r_i + r_j - delta) * N
    d_ci, d_cj = d * r_i / (r_i + r_j), -d * r_j / (r_i + r_j)
    v_i, v_j = 0.05 * N + 0.1 * E2, 0.25 * E1 - 0.03 * N
    w_i, w_j = 150.0 * E2 - 40.0 * N, 90.0 * E1 + 60.0 * E2
    dv = (v_j + np.cross(w_j, d_cj)) - (v_i + np.cross(w_i, d_ci))
    dv_t = dv - np.dot(dv, N) * N
    steps = int(1.8 * mu * kn * delta / (kt * np.linalg.norm(dv_t) * sim.dt))
    for k in range(1, steps + 1):
        sim.v[:] = [v_i, v_j]
        sim.w[:] = [w_i, w_j]
        sim.evaluate_forces()
        spring = k * sim.dt * dv_t
        ft = kt * np.linalg.norm(spring)
        if ft > mu * kn * delta:  # sliding: the spring is cut back to the Coulomb limit
            spring *= mu * kn * delta / ft
        f_j = kn * delta * N - kt * spring
        scale = kn * delta
        np.testing.assert_allclose(sim.force[1], f_j, rtol=1e-9, atol=1e-9 * scale)
        np.testing.assert_allclose(sim.force[0], -f_j, rtol=1e-9, atol=1e-9 * scale)
        np.testing.assert_allclose(sim.torque[0], np.cross(d_ci, -f_j), rtol=1e-9,
                                   atol=1e-9 * scale * r_i)
        np.testing.assert_allclose(sim.torque[1], np.cross(d_cj, f_j), rtol=1e-9,
                                   atol=1e-9 * scale * r_i)
    assert ft > 1.5 * mu * kn * delta  # it did slide


@pytest.mark.parametrize("case", list(CONTACTS))
def test_a_contact_that_parts_forgets_its_spring(case):
    """A candidate out of reach (|d| >= r_i + r_j) carries no force, and its
    tangential spring goes back to zero: touching again, it starts from no
    spring. Three steps of tangential motion at dv_t build k_t 3 dt dv_t; the
    spheres part by 1 um (still a candidate, within the skin): no force, no
    spring; back at an overlap delta, at rest: F_j = k_n delta n exactly."""
    r_i, r_j, p_i, p_j = CONTACTS[case]
    prm = params(phases=PHASES, contact_shear_ratio=0.35)
    delta = 1e-6
    sim = contact_pair(case, delta, prm)
    kn = contact_kn(r_i, r_j, p_i, p_j)
    x_i = sim.x[0].copy()
    dv_t = 0.02 * E1
    for _ in range(3):
        sim.v[:] = [np.zeros(3), dv_t]
        sim.evaluate_forces()
    np.testing.assert_allclose(sim.pair_us[0], 3 * sim.dt * dv_t, rtol=1e-12,
                               atol=1e-12 * sim.dt * 0.02)
    sim.x[1] = x_i + (r_i + r_j + 1e-6) * N
    sim.v[:] = 0.0
    sim.evaluate_forces()
    assert sim.pair_j.tolist() == [1]
    assert np.all(sim.force == 0.0) and np.all(sim.torque == 0.0)
    assert np.all(sim.pair_us[0] == 0.0)
    sim.x[1] = x_i + (r_i + r_j - delta) * N
    sim.evaluate_forces()
    np.testing.assert_allclose(sim.force[1], kn * delta * N, rtol=1e-9, atol=1e-12 * kn * delta)
    np.testing.assert_allclose(sim.force[0], -kn * delta * N, rtol=1e-9,
                               atol=1e-12 * kn * delta)


def platen_pair(prm, end_friction, delta_bottom, delta_top, height=0.02):
    """An aggregate (r 1.6 mm) on the bottom platen at z = 0 and a mortar
    sphere (r 1.1 mm) under the top platen at z = height, far apart."""
    r_a, r_m = 1.6e-3, 1.1e-3
    x = np.array([[0.4e-3, -0.2e-3, r_a - delta_bottom],
                  [-0.3e-3, 0.5e-3, height - r_m + delta_top]])
    sim = Simulation(x, np.array([r_a, r_m]), np.array([AGGREGATE, MORTAR], dtype=np.int8),
                     BondSet.empty(), prm,
                     platens=Platens(0.0, height, speed=0.0, end_friction=end_friction),
                     threads=1)
    assert sim.bottom_candidates.tolist() == [0] and sim.top_candidates.tolist() == [1]
    return sim, (r_a, r_m)


def test_platen_normal_tangential_spring_and_end_friction():
    """Particle-platen contact: normal stiffness pi r E_i (rigid platen, the
    particle's own phase), reaction k_n delta, tangential spring alpha_c k_n
    on the slip of the contact point v + w x (0, 0, -/+ r), capped at
    mu_end |F_n|, and the torque (0, 0, -/+ r) x F_t; for the bottom platen
    (aggregate) and the top one (mortar) at once."""
    prm = params(phases=PHASES, contact_shear_ratio=0.25)
    mu_end = 0.45
    deltas = (1.0e-6, 1.5e-6)
    sim, radii = platen_pair(prm, mu_end, *deltas)
    phases = (AGGREGATE, MORTAR)
    kn = np.array([math.pi * r * MODULUS[p] for r, p in zip(radii, phases)])
    kt = 0.25 * kn
    side = np.array([1.0, -1.0])  # the platen's normal, into the specimen
    arm = np.array([[0, 0, -radii[0]], [0, 0, radii[1]]])
    v = np.array([[0.3, -0.1, 0.0], [-0.2, 0.25, 0.0]])
    w = np.array([[80.0, 120.0, 500.0], [-150.0, 40.0, -300.0]])
    slip = (v + np.cross(w, arm))[:, :2]
    fn = kn * np.array(deltas)
    assert sim.platen_reactions == (pytest.approx(fn[0], rel=1e-9),
                                    pytest.approx(fn[1], rel=1e-9))
    steps = int(2.0 * mu_end * 0.25 ** -1 * max(deltas) / (np.abs(slip).min() * sim.dt))
    for k in range(1, steps + 1):
        sim.v[:] = v
        sim.w[:] = w
        sim.evaluate_forces()
        for p in range(2):
            spring = k * sim.dt * slip[p]
            ft = kt[p] * np.linalg.norm(spring)
            if ft > mu_end * fn[p]:
                spring *= mu_end * fn[p] / ft
            f = np.array([-kt[p] * spring[0], -kt[p] * spring[1], side[p] * fn[p]])
            np.testing.assert_allclose(sim.force[p], f, rtol=1e-9, atol=1e-12 * fn[p])
            t = np.cross(arm[p], [f[0], f[1], 0.0])
            np.testing.assert_allclose(sim.torque[p], t, rtol=1e-9,
                                       atol=1e-12 * fn[p] * radii[p])
    assert np.all(kt * np.linalg.norm(steps * sim.dt * slip, axis=1) > 1.5 * mu_end * fn)


def test_local_damping_of_forces_and_torques():
    """Local non-viscous damping, F_d = F - alpha_d |F| sign(v) per component,
    and the same for the torques (with v the mid-step velocity estimate
    v + dt F / (2 m), which has the sign of v here): one leapfrog step of an
    aggregate on a frictional platen, spinning, with a tangential spring
    already stretched. By hand: the drift x1 = x + dt v, the platen force
    pi r E_a delta(x1) and the tangential spring s0 + (v + w x (0, 0, -r)) dt,
    the torque (0, 0, -r) x F_t, then v += dt F_d / m, w += dt T_d / I with
    m = 4/3 pi r^3 rho, I = 2/5 m r^2."""
    alpha_d = 0.3
    prm = params(phases=PHASES, contact_shear_ratio=0.3, local_damping=alpha_d)
    r, delta = 1.6e-3, 1e-6
    x = np.array([[0.1e-3, 0.2e-3, r - delta]])
    sim = Simulation(x, np.array([r]), np.array([AGGREGATE], dtype=np.int8), BondSet.empty(),
                     prm, platens=Platens(0.0, 0.02, end_friction=0.5), threads=1)
    s0 = np.array([2.0e-7, -1.5e-7])
    sim.platen_us[0] = s0
    sim.set_velocity(np.array([[0.5, -0.4, -0.01]]), np.array([[-300.0, 200.0, 50.0]]))
    v, w, x0 = sim.v[0].copy(), sim.w[0].copy(), sim.x[0].copy()
    dt = sim.dt
    m = mass(r, AGGREGATE)
    inertia = 0.4 * m * r ** 2
    kn = math.pi * r * E_A
    kt = 0.3 * kn
    x1 = x0 + dt * v
    fz = kn * (r - x1[2])
    arm = np.array([0.0, 0.0, -r])
    s = s0 + (v + np.cross(w, arm))[:2] * dt
    assert kt * np.linalg.norm(s) < 0.5 * fz  # below the Coulomb limit
    force = np.array([-kt * s[0], -kt * s[1], fz])
    torque = np.cross(arm, [force[0], force[1], 0.0])
    assert np.all(np.abs(force) > 0) and np.all(np.abs(torque[:2]) > 0)
    v_est = v + 0.5 * dt * force / m
    w_est = w + 0.5 * dt * torque / inertia
    assert np.all(np.sign(v_est) == np.sign(v)) and np.all(np.sign(w_est[:2]) == np.sign(w[:2]))
    f_d = force - alpha_d * np.abs(force) * np.sign(v)
    t_d = torque - alpha_d * np.abs(torque) * np.sign(w)
    t_d[2] = 0.0  # no torque about z: nothing to damp
    sim.run(1)
    np.testing.assert_allclose(sim.x[0], x1, rtol=1e-14)
    np.testing.assert_allclose(sim.force[0], f_d, rtol=1e-9)
    np.testing.assert_allclose(sim.torque[0], t_d, rtol=1e-9, atol=1e-12 * np.abs(t_d).max())
    np.testing.assert_allclose(sim.v[0], v + dt * f_d / m, rtol=1e-12)
    np.testing.assert_allclose(sim.w[0], w + dt * t_d / inertia, rtol=1e-12)
    # the damping took (F - F_d) . (v_old + v_new) dt / 2, and the same for the spin
    lost = 0.5 * dt * (np.dot(force - f_d, 2 * v + dt * f_d / m)
                       + np.dot(torque - t_d, 2 * w + dt * t_d / inertia))
    assert sim.energy_budget()["damping_j"] == pytest.approx(lost, rel=1e-9)


# --------------------------------------------------------------------------
def test_default_time_step_is_one_over_the_angular_frequency():
    """Critical time step, dt_crit = sqrt(m / K) with K the sum of the normal
    stiffnesses on the particle, at the default dt_safety 1: a mortar sphere
    squeezed between two frictionless platens is an oscillator of
    K = 2 pi r E_m, omega = sqrt(K / m). Leapfrog at omega dt = 1 has the
    step matrix M = [[1, dt], [-omega^2 dt, 1 - omega^2 dt^2]] with trace 1 and
    determinant 1, so M^2 - M + I = 0 and M^3 = -I: three steps turn the
    displacement and the velocity over exactly, six bring them back. A time
    step off by 1 % misses that by 3 % of the amplitude."""
    default = ModelParameters().dt_safety
    assert default == 1.0
    prm = params(phases=PHASES, dt_safety=default, local_damping=0.0)
    r, squeeze, offset = 1.2e-3, 2e-6, 0.7e-6
    height = 2 * r - 2 * squeeze
    zc = 0.5 * height
    x = np.array([[0.0, 0.0, zc + offset]])
    sim = Simulation(x, np.array([r]), np.array([MORTAR], dtype=np.int8), BondSet.empty(), prm,
                     platens=Platens(0.0, height, end_friction=0.0), threads=1)
    m = mass(r, MORTAR)
    k = 2 * math.pi * r * E_M
    assert sim.dt == pytest.approx(math.sqrt(m / k), rel=1e-12)
    z0, v0 = sim.x[0, 2] - zc, sim.v[0, 2]
    sim.run(3)
    assert sim.x[0, 2] - zc == pytest.approx(-z0, rel=1e-8)
    assert sim.v[0, 2] == pytest.approx(-v0, rel=1e-8)
    sim.run(3)
    assert sim.x[0, 2] - zc == pytest.approx(z0, rel=1e-8)
    assert sim.v[0, 2] == pytest.approx(v0, rel=1e-8)


@pytest.mark.parametrize("itz_shear_ratio, contact_shear_ratio, governs", [
    (0.3, 0.2, "translation"), (0.9, 0.6, "rotation")])
def test_critical_time_step_of_an_asymmetric_scene(itz_shear_ratio, contact_shear_ratio,
                                                    governs):
    """dt_crit = min_i min(sqrt(m_i / K_i), sqrt(I_i / K_i^rot)) derived by hand
    for three spheres: mortar 0 (r 1.3 mm) bonded (itz, stiffer than the
    contact it would become) to aggregate 1 (r 0.9 mm, on the bottom platen),
    which touches aggregate 2 (r 1.1 mm), along oblique directions.
    K_i sums the normal stiffnesses acting on i: the bond's k_n = E_b pi Rb^2
    / L0, the contact's pi Rb^2 / (r_i / E_i + r_j / E_j) and the platen's
    pi r E_i. The rotational analogue K_i^rot sums, per bond, the larger of
    k_b = E_b I_b / L0 and k_t = alpha E_b J_b / L0 plus k_s arm_i^2
    (arm_i = rho_i L0); per contact alpha_c k_n r_i^2; for the platen
    alpha_c pi r E_i r^2. With these parameters particle 1 governs, by
    translation or by rotation as given."""
    e_itz = 60e9
    itz = BondFamily(modulus=e_itz, shear_ratio=itz_shear_ratio, tensile_strength=3e6,
                     cohesion=6e6, friction_angle_deg=25.0, softening_ratio=1.0,
                     moment_factor=0.5)
    prm = params(phases=PHASES, families=(params().families[0], itz),
                 contact_shear_ratio=contact_shear_ratio, rotational_stiffness_factor=1.0)
    r = np.array([1.3e-3, 0.9e-3, 1.1e-3])
    phase = np.array([MORTAR, AGGREGATE, AGGREGATE], dtype=np.int8)
    u = np.array([0.48, 0.6, 0.64])
    w = np.array([-0.8, 0.0, 0.6])
    l0 = 1.05 * (r[0] + r[1])
    x1 = np.array([0.0, 0.0, r[1] - 1e-6])
    x = np.array([x1 + l0 * u, x1, x1 + (r[1] + r[2] - 1e-6) * w])
    bonds = BondSet.from_pairs(x, r, phase, [0], [1])
    sim = Simulation(x, r, phase, bonds, prm, platens=Platens(0.0, 0.05), threads=1)
    assert sim.bottom_candidates.tolist() == [1]
    assert sim.pair_i.tolist() == [1] and sim.pair_j.tolist() == [2]
    # by hand
    rb = r[1]
    kn_bond = e_itz * math.pi * rb ** 2 / l0
    assert kn_bond > math.pi * rb ** 2 / (r[0] / E_M + r[1] / E_A)  # the bond is the stiffer
    kb = e_itz * (math.pi * rb ** 4 / 4) / l0
    kt = itz_shear_ratio * e_itz * (math.pi * rb ** 4 / 2) / l0
    ks = itz_shear_ratio * kn_bond
    kn_12 = math.pi * r[1] ** 2 / (r[1] / E_A + r[2] / E_A)
    kn_platen = math.pi * r[1] * E_A
    arm0, arm1 = l0 * r[0] / (r[0] + r[1]), l0 * r[1] / (r[0] + r[1])
    k_trans = [kn_bond, kn_bond + kn_12 + kn_platen, kn_12]
    k_rot = [max(kb, kt) + ks * arm0 ** 2,
             max(kb, kt) + ks * arm1 ** 2 + contact_shear_ratio * (kn_12 + kn_platen) * r[1] ** 2,
             contact_shear_ratio * kn_12 * r[2] ** 2]
    m = [mass(r[p], phase[p]) for p in range(3)]
    dt_t = [math.sqrt(m[p] / k_trans[p]) for p in range(3)]
    dt_r = [math.sqrt(0.4 * m[p] * r[p] ** 2 / k_rot[p]) for p in range(3)]
    expected = min(dt_t + dt_r)
    assert expected == (dt_t[1] if governs == "translation" else dt_r[1])
    assert sim.dt_crit == pytest.approx(expected, rel=1e-12)
    assert sim.dt == pytest.approx(prm.dt_safety * expected, rel=1e-12)
