"""The cohesive bond law (MODEL.md section 3) on ASYMMETRIC bonds, against
numbers worked out by hand (closed forms, or a few lines of numpy written from
MODEL.md in this file, never the package's own formulas).

Every scene has unequal radii, a bond axis along no coordinate axis, moments
switched on (moment factor beta > 0, rotational_stiffness_factor 1), and both
bond families: mortar-aggregate (itz, either particle the aggregate) and
mortar-mortar (mm, the second particle the smaller, so that Rb = r_j). The
arms d_ci = rho_i d, d_cj = -rho_j d then differ, and a swap of rho_i and rho_j,
a wrong sign, a dropped term or a stiffness off by 1 % changes a number here.
"""

import math

import numpy as np
import pytest

from dem_size.core import AGGREGATE, MORTAR, BondFamily, BondSet, Phase, Simulation, kernels
from helpers import params

# three orthonormal directions, none along a coordinate axis (N x E1 = E2)
N = np.array([0.36, -0.48, 0.8])
E1 = np.array([0.8, 0.6, 0.0])
E2 = np.cross(N, E1)

MM = BondFamily(modulus=30e9, shear_ratio=0.4, tensile_strength=5e6, cohesion=10e6,
                friction_angle_deg=30.0, softening_ratio=1.5, moment_factor=0.7)
ITZ = BondFamily(modulus=20e9, shear_ratio=0.3, tensile_strength=3e6, cohesion=6e6,
                 friction_angle_deg=25.0, softening_ratio=2.0, moment_factor=0.6)
PRM = params(families=(MM, ITZ), rotational_stiffness_factor=1.0,
             phases=(Phase(2400.0, 20e9, 0.5), Phase(2700.0, 50e9, 0.6)))

# (r_i, r_j, phase_i, phase_j, family index)
CASES = {
    "itz_small_mortar_first": (1.0e-3, 1.7e-3, MORTAR, AGGREGATE, 1),
    "itz_aggregate_first": (1.6e-3, 0.9e-3, AGGREGATE, MORTAR, 1),
    "mm_j_smaller": (1.3e-3, 0.8e-3, MORTAR, MORTAR, 0),
}
GAP = 0.07  # |d(0)| = (1 + GAP) (r_i + r_j), inside gamma = 0.5
X_I = np.array([0.31e-3, -0.22e-3, 0.54e-3])


class Bond:
    """The hand-derived constants of one asymmetric bond (MODEL.md section 3)."""

    def __init__(self, case, prm=PRM):
        self.r_i, self.r_j, self.p_i, self.p_j, f = CASES[case]
        self.fam = prm.families[f]
        self.f = f
        self.l0 = (1 + GAP) * (self.r_i + self.r_j)
        self.rho_i = self.r_i / (self.r_i + self.r_j)  # Eq. 2
        self.rho_j = self.r_j / (self.r_i + self.r_j)
        self.rb = min(self.r_i, self.r_j)  # Eq. 3
        self.area = math.pi * self.rb ** 2
        self.i_b = math.pi * self.rb ** 4 / 4.0
        self.j_b = 2.0 * self.i_b
        e, a = self.fam.modulus, self.fam.shear_ratio
        f_rot = prm.rotational_stiffness_factor
        self.kn = e * self.area / self.l0
        self.ks = a * self.kn
        self.kb = f_rot * e * self.i_b / self.l0
        self.kt = f_rot * a * e * self.j_b / self.l0
        self.beta = self.fam.moment_factor
        self.u0 = self.fam.tensile_strength * self.l0 / e  # sigma = E u / L0 = sigma_t
        self.uf = (1.0 + self.fam.softening_ratio) * self.u0
        self.prm = prm

    def sim(self):
        x = np.array([X_I, X_I + self.l0 * N])
        radius = np.array([self.r_i, self.r_j])
        phase = np.array([self.p_i, self.p_j], dtype=np.int8)
        bonds = BondSet.from_pairs(x, radius, phase, [0], [1])
        s = Simulation(x, radius, phase, bonds, self.prm, threads=1)
        assert s.bonds.family[0] == self.f
        return s


def place(sim, d, shift=(0.0, 0.0, 0.0), theta_i=(0, 0, 0), theta_j=(0, 0, 0)):
    """Put the pair at x_i = x_i(0) + shift, x_j = x_i + d, set the rotations
    counted from bond creation, and evaluate the forces."""
    sim.x[0] = sim.x0[0] + np.asarray(shift)
    sim.x[1] = sim.x[0] + np.asarray(d)
    sim.theta[0] = theta_i
    sim.theta[1] = theta_j
    sim.evaluate_forces()


def model_bond(b, d, theta_i, theta_j, damage=0.0):
    """(F_i, F_j, T_i, T_j) of MODEL.md section 3 for the bond ``b`` at the
    relative position d = x_j - x_i and rotations theta_i, theta_j, written
    from the model text alone: dx_ci = dx_i + dtheta_i x d_ci,
    du = dx_cj - dx_ci, u_n = |d| - L0, u_s = du - (du.n) n, th_t = (dth.n) n,
    th_b = dth - th_t; F_j = -(F_n n + F_s), M on j -(M_b + M_t), on i +;
    torques d_ci x F_i and d_cj x F_j."""
    d = np.asarray(d, float)
    theta_i = np.asarray(theta_i, float)
    theta_j = np.asarray(theta_j, float)
    dist = np.linalg.norm(d)
    n = d / dist
    d_ci = d * b.r_i / (b.r_i + b.r_j)
    d_cj = -d * b.r_j / (b.r_i + b.r_j)
    d0 = b.l0 * N
    # translations enter only through x_j - x_i: dx_j - dx_i = d - d(0)
    du = (d - d0) + np.cross(theta_j, d_cj) - np.cross(theta_i, d_ci)
    u_n = dist - b.l0
    u_s = du - np.dot(du, n) * n
    dth = theta_j - theta_i
    th_t = np.dot(dth, n) * n
    th_b = dth - th_t
    g = 1.0 - damage
    f_j = -g * (b.kn * u_n * n + b.ks * u_s)
    m = g * (b.kb * th_b + b.kt * th_t)
    f_i = -f_j
    return f_i, f_j, np.cross(d_ci, f_i) + m, np.cross(d_cj, f_j) - m


def check(sim, expected, rel=1e-9):
    f_i, f_j, t_i, t_j = expected
    fs = max(np.abs(f_i).max(), 1e-300)
    ts = max(np.abs(t_i).max(), np.abs(t_j).max(), 1e-300)
    lever = 3e-3
    np.testing.assert_allclose(sim.force[0], f_i, rtol=rel, atol=rel * max(fs, ts / lever))
    np.testing.assert_allclose(sim.force[1], f_j, rtol=rel, atol=rel * max(fs, ts / lever))
    np.testing.assert_allclose(sim.torque[0], t_i, rtol=rel, atol=rel * max(ts, fs * lever))
    np.testing.assert_allclose(sim.torque[1], t_j, rtol=rel, atol=rel * max(ts, fs * lever))


@pytest.fixture(params=list(CASES))
def bond(request):
    return Bond(request.param)


# --------------------------------------------------------------------------
def test_normal_spring(bond):
    """Bond normal spring, F_n = k_n u_n with k_n = E_b pi Rb^2 / L0 and
    u_n = |d| - L0; the force on j is -F_n n (tension pulls j back to i), on i
    +F_n n; acting along the axis it makes no torque."""
    sim = bond.sim()
    for u in (0.4 * bond.u0, -3.0 * bond.u0):
        place(sim, (bond.l0 + u) * N, shift=-0.3 * u * N)
        assert sim.bond_state[0] == kernels.BOND_INTACT
        f = bond.kn * u
        np.testing.assert_allclose(sim.force[1], -f * N, rtol=1e-9, atol=1e-12 * abs(f))
        np.testing.assert_allclose(sim.force[0], f * N, rtol=1e-9, atol=1e-12 * abs(f))
        assert np.abs(sim.torque).max() <= 1e-12 * abs(f) * bond.l0


def test_shear_spring_and_contact_point_arms(bond):
    """Bond shear spring, F_s = k_s u_s with k_s = alpha k_n, and the torques
    d_ci x F_i, d_cj x F_j of a shear force at the contact point, d_ci = rho_i d,
    d_cj = -rho_j d with rho_i = r_i / (r_i + r_j) (Eq. 2). Turning the bond
    axis by psi without turning the particles (|d| kept at L0) shears it by
    |u_s| = L0 sin(psi) along t = -sin(psi) N + cos(psi) E1 with u_n = 0: then
    F_j = -k_s L0 sin(psi) t and T_i = rho_i k_s L0^2 sin(psi) E2,
    T_j = rho_j k_s L0^2 sin(psi) E2 (unequal, as the radii are)."""
    sim = bond.sim()
    # a shear stress of 40 % of the cohesion: tau = k_s L0 sin(psi) / A = alpha E sin(psi)
    sin_psi = 0.4 * bond.fam.cohesion / (bond.fam.shear_ratio * bond.fam.modulus)
    cos_psi = math.sqrt(1 - sin_psi ** 2)
    m = cos_psi * N + sin_psi * E1
    t = -sin_psi * N + cos_psi * E1
    place(sim, bond.l0 * m, shift=(1e-5, 2e-5, -1e-5))
    assert sim.bond_state[0] == kernels.BOND_INTACT
    fs = bond.ks * bond.l0 * sin_psi
    np.testing.assert_allclose(sim.force[1], -fs * t, rtol=1e-9, atol=1e-9 * fs)
    np.testing.assert_allclose(sim.force[0], fs * t, rtol=1e-9, atol=1e-9 * fs)
    np.testing.assert_allclose(sim.torque[0], bond.rho_i * fs * bond.l0 * E2, rtol=1e-9,
                               atol=1e-9 * fs * bond.l0)
    np.testing.assert_allclose(sim.torque[1], bond.rho_j * fs * bond.l0 * E2, rtol=1e-9,
                               atol=1e-9 * fs * bond.l0)


@pytest.mark.parametrize("which", ["i", "j"])
def test_rotation_moves_the_contact_point_by_dtheta_cross_arm(bond, which):
    """Bond kinematics (Eq. 4), dx_ci = dx_i + dtheta_i x d_ci and
    dx_cj = dx_j + dtheta_j x d_cj: turning one particle by a E1 about its
    centre shears the bond by u_s = a rho L0 E2 (rho_i for i, with the sign of
    -dtheta_i x d_ci; rho_j for j) and bends it by -/+ a E1, so
    F_j = -k_s u_s, M = k_b th_b, T_i = d_ci x F_i + M, T_j = d_cj x F_j - M."""
    sim = bond.sim()
    a = 0.2 * bond.u0 / bond.l0
    if which == "i":
        place(sim, bond.l0 * N, theta_i=a * E1)
        u_s = a * bond.rho_i * bond.l0 * E2  # -(a E1) x (rho_i L0 N) = a rho_i L0 E2
        th_b = -a * E1
    else:
        place(sim, bond.l0 * N, theta_j=a * E1)
        u_s = a * bond.rho_j * bond.l0 * E2  # (a E1) x (-rho_j L0 N)
        th_b = a * E1
    assert sim.bond_state[0] == kernels.BOND_INTACT
    f_j = -bond.ks * u_s
    m = bond.kb * th_b
    d_ci, d_cj = bond.rho_i * bond.l0 * N, -bond.rho_j * bond.l0 * N
    check(sim, (-f_j, f_j, np.cross(d_ci, -f_j) + m, np.cross(d_cj, f_j) - m))


def test_bending_spring(bond):
    """Bond bending spring, M_b = k_b th_b with k_b = E_b I_b / L0,
    I_b = pi Rb^4 / 4: turning i by -rho_j c E1 and j by +rho_i c E1 moves
    neither contact point (rho_i rho_j c - rho_j rho_i c = 0) and bends the bond
    by th_b = c E1: no force, T_i = +k_b c E1, T_j = -k_b c E1. With rho_i and
    rho_j swapped the contact points would move, and a shear force appear."""
    sim = bond.sim()
    c = 0.3 * bond.u0 / (bond.beta * bond.rb)  # sigma = 0.3 sigma_t: no damage
    place(sim, bond.l0 * N, theta_i=-bond.rho_j * c * E1, theta_j=bond.rho_i * c * E1)
    assert sim.bond_state[0] == kernels.BOND_INTACT
    m = bond.kb * c
    np.testing.assert_allclose(sim.torque[0], m * E1, rtol=1e-9, atol=1e-9 * m)
    np.testing.assert_allclose(sim.torque[1], -m * E1, rtol=1e-9, atol=1e-9 * m)
    assert np.abs(sim.force).max() <= 1e-9 * m / bond.l0


def test_twisting_spring(bond):
    """Bond twisting spring, M_t = k_t th_t with k_t = alpha E_b J_b / L0,
    J_b = 2 I_b: turning i by -t1 N and j by +t2 N (about the axis) moves no
    contact point: no force, T_i = k_t (t1 + t2) N, T_j = -k_t (t1 + t2) N."""
    sim = bond.sim()
    t1, t2 = 0.1 * bond.u0 / bond.rb, 0.25 * bond.u0 / bond.rb
    place(sim, bond.l0 * N, theta_i=-t1 * N, theta_j=t2 * N)
    assert sim.bond_state[0] == kernels.BOND_INTACT
    m = bond.kt * (t1 + t2)
    np.testing.assert_allclose(sim.torque[0], m * N, rtol=1e-9, atol=1e-9 * m)
    np.testing.assert_allclose(sim.torque[1], -m * N, rtol=1e-9, atol=1e-9 * m)
    assert np.abs(sim.force).max() <= 1e-9 * m / bond.l0


def test_general_motion_against_the_model_text(bond):
    """The whole elastic bond law (Eqs. 2-6 and MODEL.md section 3) for random
    small translations and rotations of both particles, against `model_bond`
    (numpy written from MODEL.md): every component of F_i, F_j, T_i, T_j."""
    rng = np.random.default_rng(11)
    sim = bond.sim()
    for _ in range(5):
        amp = 0.15 * bond.u0
        d = bond.l0 * N + amp * rng.normal(size=3)
        th_i = amp / bond.l0 * rng.normal(size=3)
        th_j = amp / bond.l0 * rng.normal(size=3)
        place(sim, d, shift=1e-4 * rng.normal(size=3), theta_i=th_i, theta_j=th_j)
        assert sim.bond_state[0] == kernels.BOND_INTACT
        check(sim, model_bond(bond, d, th_i, th_j))


# strength ------------------------------------------------------------------
def equivalent_opening(bond, u_n, c):
    """sigma L0 / E_b for opening u_n and pure bending th_b = c:
    sigma = F_n / A + beta |M_b| Rb / I_b = E u_n / L0 + beta E c Rb / L0."""
    sigma = bond.kn * u_n / bond.area + bond.beta * bond.kb * c * bond.rb / bond.i_b
    return sigma * bond.l0 / bond.fam.modulus


def pure_bending(bond, c):
    return dict(theta_i=-bond.rho_j * c * E1, theta_j=bond.rho_i * c * E1)


@pytest.mark.parametrize("bend_share", [0.45, 0.55])
def test_tensile_stress_counts_the_bending_moment(bond, bend_share):
    """Tensile stress sigma = F_n / A + beta |M_b| Rb / I_b against sigma_t:
    an opening of half the onset plus a bending moment worth 45 % of sigma_t
    stays undamaged; worth 55 % it softens, to the damage of the linear law at
    the equivalent opening kappa = sigma L0 / E_b (D = 1 - u0 (uf - kappa) /
    (kappa (uf - u0))), which scales the force and the moment alike."""
    sim = bond.sim()
    u = 0.5 * bond.u0
    c = bend_share * bond.u0 / (bond.beta * bond.rb)  # beta E c Rb / L0 = share sigma_t
    place(sim, (bond.l0 + u) * N, **pure_bending(bond, c))
    kappa = equivalent_opening(bond, u, c)
    assert kappa == pytest.approx((0.5 + bend_share) * bond.u0, rel=1e-12)
    damage = 0.0 if kappa <= bond.u0 else (
        1 - bond.u0 * (bond.uf - kappa) / (kappa * (bond.uf - bond.u0)))
    assert (damage > 0.0) == (bend_share > 0.5)
    assert sim.bond_state[0] == kernels.BOND_INTACT
    g = 1.0 - damage
    np.testing.assert_allclose(sim.force[1], -g * bond.kn * u * N, rtol=1e-9)
    np.testing.assert_allclose(sim.torque[1], -g * bond.kb * c * E1, rtol=1e-9,
                               atol=1e-9 * bond.kb * c)


def shear_and_twist(bond, shear_share, twist_share, u_n=0.0):
    """A pair turned about E2 by psi (shear |u_s| = L0 sin(psi), u_n as given)
    and j twisted about the turned axis by t, with |F_s| / A = shear_share c
    and beta |M_t| Rb / J_b = twist_share c."""
    fam = bond.fam
    sin_psi = shear_share * fam.cohesion / (fam.shear_ratio * fam.modulus)
    m = math.sqrt(1 - sin_psi ** 2) * N + sin_psi * E1
    t = twist_share * fam.cohesion * bond.j_b / (bond.beta * bond.kt * bond.rb)
    return dict(d=(bond.l0 + u_n) * m, theta_j=t * m)


@pytest.mark.parametrize("shear_share, twist_share, broken", [
    (0.3, 0.0, False),
    (0.0, 0.95, False),
    (0.3, 0.697, False),  # tau = 0.997 c
    (0.3, 0.703, True),  # tau = 1.003 c
])
def test_shear_strength_counts_the_twisting_moment(bond, shear_share, twist_share, broken):
    """Shear stress tau = |F_s| / A + beta |M_t| Rb / J_b, J_b = 2 I_b, against
    tau_c = c at u_n = 0: neither term alone breaks the bond, their sum does
    once it reaches c (0.3 c of shear force + 0.703 c of twist), and not at
    0.997 c. Dropping the twist term, or either term off by 1 %, flips a case."""
    sim = bond.sim()
    place(sim, **shear_and_twist(bond, shear_share, twist_share))
    want = kernels.BOND_BROKEN_SHEAR if broken else kernels.BOND_INTACT
    assert sim.bond_state[0] == want
    if broken:
        log = sim.break_log()
        assert log.mode.tolist() == [kernels.BOND_BROKEN_SHEAR]
        assert log.family.tolist() == [bond.f]


@pytest.mark.parametrize("share, broken", [(0.997, False), (1.003, True)])
def test_shear_strength_rises_with_compression(bond, share, broken):
    """Mohr-Coulomb, tau_c = max(0, c - (F_n / A) tan(phi)): under a compression
    F_n / A = -2 c the strength is c (1 + 2 tan(phi)); a shear stress of
    0.997 tau_c holds, 1.003 tau_c breaks the bond (tau from the twisting moment
    and the shear force together)."""
    fam = bond.fam
    u_n = -2.0 * fam.cohesion * bond.l0 / fam.modulus  # F_n / A = E u_n / L0 = -2 c
    tau_c = fam.cohesion * (1 + 2 * math.tan(math.radians(fam.friction_angle_deg)))
    assert tau_c > 1.8 * fam.cohesion
    sim = bond.sim()
    total = share * tau_c / fam.cohesion
    place(sim, **shear_and_twist(bond, 0.5 * total, 0.5 * total, u_n=u_n))
    # the compression itself: F_n = k_n u_n
    if not broken:
        n = sim.x[1] - sim.x[0]
        n /= np.linalg.norm(n)
        assert np.dot(sim.force[1], n) == pytest.approx(-bond.kn * u_n, rel=1e-9)
    assert sim.bond_state[0] == (kernels.BOND_BROKEN_SHEAR if broken else kernels.BOND_INTACT)


@pytest.mark.parametrize("sigma_mpa, shear_share, broken", [
    (0.5, 0.497, False), (0.5, 0.503, True), (2.0, 0.01, True)])
def test_shear_strength_falls_with_tension(sigma_mpa, shear_share, broken):
    """tau_c = max(0, c - (F_n / A) tan(phi)) under tension: a family with
    c = 1 MPa, phi = 45 deg and sigma_t = 5 MPa, opened to F_n / A = 0.5 MPa
    (undamaged), holds 0.497 c of shear stress and breaks at 0.503 c
    (tau_c = 0.5 c); opened to 2 MPa (tau_c = max(0, -c) = 0) a shear of
    0.01 c breaks it."""
    weak = BondFamily(modulus=20e9, shear_ratio=0.3, tensile_strength=5e6, cohesion=1e6,
                      friction_angle_deg=45.0, softening_ratio=1.0, moment_factor=0.6)
    prm = params(families=(MM, weak), rotational_stiffness_factor=1.0,
                 phases=PRM.phases)
    bond = Bond("itz_small_mortar_first", prm)
    u_n = sigma_mpa * 1e6 * bond.l0 / weak.modulus  # F_n / A = E u_n / L0
    sim = bond.sim()
    place(sim, **shear_and_twist(bond, shear_share, 0.0, u_n=u_n))
    assert sim.bond_state[0] == (kernels.BOND_BROKEN_SHEAR if broken else kernels.BOND_INTACT)
    if not broken:
        n = sim.x[1] - sim.x[0]
        n /= np.linalg.norm(n)
        assert -np.dot(sim.force[1], n) == pytest.approx(bond.kn * u_n, rel=1e-9)


# tension softening ---------------------------------------------------------
def test_linear_softening_onset_and_full_damage(bond):
    """Tension softening: undamaged up to the onset u0 = (sigma_t / E_b) L0,
    then F = k_n u0 (uf - u) / (uf - u0), reaching 0 at
    uf = (1 + softening_ratio) u0, where the bond breaks in tension."""
    sim = bond.sim()
    for u in (0.999 * bond.u0, 1.3 * bond.u0, 0.5 * (bond.u0 + bond.uf), 0.999 * bond.uf):
        place(sim, (bond.l0 + u) * N)
        assert sim.bond_state[0] == kernels.BOND_INTACT
        f = bond.kn * u if u <= bond.u0 else bond.kn * bond.u0 * (bond.uf - u) / (
            bond.uf - bond.u0)
        np.testing.assert_allclose(sim.force[1], -f * N, rtol=1e-9, atol=1e-12 * bond.kn * bond.u0)
    place(sim, (bond.l0 + 1.001 * bond.uf) * N)
    assert sim.bond_state[0] == kernels.BOND_BROKEN_TENSION
    assert np.all(sim.force == 0.0)  # gone, and the pair is apart: no contact
    assert sim.break_log().mode.tolist() == [kernels.BOND_BROKEN_TENSION]


def test_damage_is_irreversible_and_scales_every_spring(bond):
    """Damage never decreases: pulled to kappa = 1.6 u0 (damage
    D = 1 - u0 (uf - kappa) / (kappa (uf - u0))), the bond unloads and reloads
    on the secant (1 - D) k_n, in compression too, and its moments are
    (1 - D) k_b th_b and (1 - D) k_t th_t; its shear strength is (1 - D) alpha
    k_n |u_s| / A against c. Only a larger opening damages it further."""
    sim = bond.sim()
    kappa = 1.6 * bond.u0
    place(sim, (bond.l0 + kappa) * N)
    damage = 1 - bond.u0 * (bond.uf - kappa) / (kappa * (bond.uf - bond.u0))
    g = 1 - damage
    assert -np.dot(sim.force[1], N) == pytest.approx(g * bond.kn * kappa, rel=1e-9)
    for u in (0.3 * bond.u0, 1.2 * bond.u0, -2.0 * bond.u0, 0.0):
        # bent and twisted as well, below kappa in equivalent opening
        c = 0.2 * bond.u0 / (bond.beta * bond.rb)
        tw = 0.1 * bond.u0 / bond.rb
        th_i = -bond.rho_j * c * E1
        th_j = bond.rho_i * c * E1 + tw * N
        place(sim, (bond.l0 + u) * N, theta_i=th_i, theta_j=th_j)
        assert sim.bond_state[0] == kernels.BOND_INTACT
        check(sim, model_bond(bond, (bond.l0 + u) * N, th_i, th_j, damage=damage))
    # the damaged bond's shear strength: (1 - D) alpha E sin(psi) against c
    for share, state in ((0.99, kernels.BOND_INTACT), (1.01, kernels.BOND_BROKEN_SHEAR)):
        s = bond.sim()
        place(s, (bond.l0 + kappa) * N)
        sin_psi = share * bond.fam.cohesion / (g * bond.fam.shear_ratio * bond.fam.modulus)
        place(s, bond.l0 * (math.sqrt(1 - sin_psi ** 2) * N + sin_psi * E1))
        assert s.bond_state[0] == state
    # further opening damages further
    kappa2 = 2.0 * bond.u0
    place(sim, (bond.l0 + kappa2) * N)
    assert -np.dot(sim.force[1], N) == pytest.approx(
        bond.kn * bond.u0 * (bond.uf - kappa2) / (bond.uf - bond.u0), rel=1e-9)
