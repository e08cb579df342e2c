"""Heterogeneous bond strengths (issue 16, section 3): one Weibull factor f per
bond, mean 1, scaling both its tensile strength and its cohesion; modulus 0
keeps every bond at its family's figures, bit for bit."""

import math

import numpy as np
import pytest
import yaml

from dem_size.config.loading import Loading
from dem_size.config.material import DEFAULT_MATERIAL, ConfigError, load_material
from dem_size.core import BondSet, Simulation, create_bonds, kernels
from dem_size.core.bonds import strength_factors
from dem_size.experiment.compression import run_compression
from dem_size.specimen.packing import Packing
from helpers import bond_stiffness, family, lattice, params

R_I, R_J = 1e-3, 1.5e-3  # an asymmetric bond: Rb = r_i, L0 = r_i + r_j
L0 = R_I + R_J


def weibull_cov(m):
    """Coefficient of variation of a Weibull variable of modulus m (closed form)."""
    g1, g2 = math.gamma(1 + 1 / m), math.gamma(1 + 2 / m)
    return math.sqrt(g2 / g1 ** 2 - 1)


@pytest.mark.parametrize("m", [1.5, 5.0, 10.0, 20.0])
def test_factors_have_mean_one_and_the_requested_modulus(m):
    n = 100_000
    f = strength_factors(np.zeros(n, dtype=np.int8), (m, 0.0), seed=3)
    cov = weibull_cov(m)
    # the sample mean's standard error is cov / sqrt(n); 5 of them
    assert abs(f.mean() - 1.0) < 5 * cov / math.sqrt(n)
    assert f.std() / f.mean() == pytest.approx(cov, rel=0.02)
    # the modulus from the log-moments: std(ln f) = pi / (m sqrt(6))
    m_fit = math.pi / (math.sqrt(6) * np.log(f).std())
    assert m_fit == pytest.approx(m, rel=0.02)


def test_factors_follow_the_seed_and_each_familys_modulus():
    fam = np.array([0, 1] * 500, dtype=np.int8)
    a = strength_factors(fam, (5.0, 10.0), seed=1)
    assert np.array_equal(a, strength_factors(fam, (5.0, 10.0), seed=1))
    b = strength_factors(fam, (5.0, 10.0), seed=2)
    assert not np.any(a == b)
    # a family of modulus 0 keeps f = 1 exactly; the other keeps its draws
    c = strength_factors(fam, (5.0, 0.0), seed=1)
    assert np.all(c[fam == 1] == 1.0)
    assert np.array_equal(c[fam == 0], a[fam == 0])
    assert np.all(strength_factors(fam, (0.0, 0.0), seed=1) == 1.0)


def pair(f, prm=None):
    x = np.array([[0.0, 0.0, 0.0], [L0, 0.0, 0.0]])
    radius = np.array([R_I, R_J])
    phase = np.zeros(2, dtype=np.int8)
    bonds = BondSet.from_pairs(x, radius, phase, [0], [1])
    bonds.strength = np.array([f])
    return Simulation(x, radius, phase, bonds, prm or params(), threads=1)


def move(sim, u, s=0.0):
    sim.x[1] = sim.x0[1] + np.array([u, s, 0.0])
    sim.evaluate_forces()


@pytest.mark.parametrize("f", [0.6, 1.7])
def test_a_bond_breaks_in_tension_at_f_sigma_t(f):
    prm = params()
    fam = prm.families[0]
    u_t = f * fam.tensile_strength * L0 / fam.modulus  # sigma = E_b u / L0 = f sigma_t
    for factor, state in ((0.999, kernels.BOND_INTACT), (1.001, kernels.BOND_BROKEN_TENSION)):
        sim = pair(f, prm)
        move(sim, factor * u_t)
        assert sim.bond_state[0] == state
        if state == kernels.BOND_INTACT:
            sigma = -sim.force[1, 0] / (math.pi * R_I ** 2)
            assert sigma == pytest.approx(0.999 * f * fam.tensile_strength, rel=1e-9)


@pytest.mark.parametrize("f", [0.6, 1.7])
def test_a_bond_breaks_in_shear_at_f_c(f):
    prm = params()
    fam = prm.families[0]
    ks = bond_stiffness(prm, R_I, L0)[1]
    s_c = f * fam.cohesion * math.pi * R_I ** 2 / ks  # tau = k_s s / A = f c
    # (1 % margins: shearing by s also tilts n and opens the bond by ~ s^2 / 2 L0,
    # which lowers tau_c by ~ 0.1 % at f = 1.7)
    for factor, state in ((0.99, kernels.BOND_INTACT), (1.01, kernels.BOND_BROKEN_SHEAR)):
        sim = pair(f, prm)
        move(sim, 0.0, factor * s_c)
        assert sim.bond_state[0] == state


def test_compaction_carries_each_bonds_factor():
    """Three particles in a row, a weak and a strong bond: the weak one breaks and
    leaves the loop; the strong one keeps its factor (intact at 1.4 sigma_t of
    its own opening, broken at 1.6 with f = 1.5)."""
    prm = params()
    fam = prm.families[0]
    r = 1e-3
    x = np.array([[0.0, 0, 0], [2 * r, 0, 0], [4 * r, 0, 0]])
    radius = np.full(3, r)
    phase = np.zeros(3, dtype=np.int8)
    bonds = BondSet.from_pairs(x, radius, phase, [0, 1], [1, 2])
    bonds.strength = np.array([0.5, 1.5])
    sim = Simulation(x, radius, phase, bonds, prm, threads=1)
    u_t = fam.tensile_strength * 2 * r / fam.modulus
    sim.x[0] = sim.x0[0] - [0.6 * u_t, 0, 0]
    sim.evaluate_forces()
    assert sim.bond_state.tolist() == [kernels.BOND_BROKEN_TENSION, kernels.BOND_INTACT]
    sim.rebuild()
    assert sim.n_compactions == 1 and sim._live.tolist() == [1]
    assert sim._live_strength.tolist() == [1.5]
    sim.x[2] = sim.x0[2] + [1.4 * u_t, 0, 0]
    sim.evaluate_forces()
    assert sim.bond_state[1] == kernels.BOND_INTACT
    sim.x[2] = sim.x0[2] + [1.6 * u_t, 0, 0]
    sim.evaluate_forces()
    assert sim.bond_state[1] == kernels.BOND_BROKEN_TENSION


def test_modulus_zero_gives_bit_identical_results():
    """Factors of exactly 1 (what modulus 0 draws) against no factors at all,
    on a small jittered lattice loaded past its first breaks."""
    x, radius, phase = lattice((3, 3, 3), jitter=0.02, seed=4, aggregate_fraction=0.3)
    bonds = [BondSet.from_pairs(x, radius, phase, *p) for p in [_pairs(x, radius)] * 2]
    bonds[1].strength = strength_factors(bonds[1].family, (0.0, 0.0), seed=7)
    assert np.all(bonds[1].strength == 1.0)
    sims = [Simulation(x, radius, phase, b, params(), threads=1) for b in bonds]
    for sim in sims:
        c = sim.x.mean(axis=0)
        sim.x[:] = c + (sim.x - c) * [1.0 + 4e-4, 1.0, 1.0]  # stretched along x
        sim.evaluate_forces()
        sim.reset_energy_reference()
        sim.run(200)
    a, b = sims
    assert a.broken_count() == b.broken_count()
    assert sum(a.broken_count().values()) > 0
    for name in ("x", "v", "theta", "w", "force", "torque", "bond_kappa", "bond_state"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def _pairs(x, radius):
    b = create_bonds(x, radius, np.zeros(len(x), dtype=np.int8), 0.5)
    return b.i, b.j


def material_file(path, fam, value):
    """The default material with one family's strength_weibull_modulus set."""
    data = yaml.safe_load(DEFAULT_MATERIAL.read_text())
    data["bonds"][fam]["strength_weibull_modulus"] = value
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_weibull_modulus_goes_from_the_material_file_to_the_families(tmp_path):
    assert [f.strength_weibull_modulus for f in load_material().model_parameters().families] \
        == [0, 0]
    prm = load_material(material_file(tmp_path / "m.yaml", "itz", 5)).model_parameters()
    assert [f.strength_weibull_modulus for f in prm.families] == [0, 5]


@pytest.mark.parametrize("value", [0.5, 1, -2])
def test_bad_weibull_moduli_are_refused(tmp_path, value):
    p = material_file(tmp_path / "bad.yaml", "mm", value)
    with pytest.raises(ConfigError) as err:
        load_material(p)
    assert "bad.yaml" in str(err.value)
    assert "bonds.mm.strength_weibull_modulus" in str(err.value)
    with pytest.raises(ValueError, match="strength_weibull_modulus"):
        family(strength_weibull_modulus=value)


class _Stop(Exception):
    pass


def test_a_run_bonds_its_packing_with_factors_drawn_from_its_seed():
    """run_compression hands the Simulation the bonds with the factors of
    strength_factors(family, moduli, seed) (stopped there: no steps run)."""
    x, radius, phase = lattice((3, 3, 3), jitter=0.02, seed=4, aggregate_fraction=0.3)
    prm = params(families=(family(strength_weibull_modulus=5.0), family()))
    seen = []

    def simulation(x, radius, phase, bonds, params, **kw):
        seen.append(bonds)
        raise _Stop

    for seed in (1, 1, 2):
        with pytest.raises(_Stop):
            run_compression(Packing(x, radius, phase), prm, Loading(), seed=seed,
                            simulation=simulation)
    a, b, c = seen
    assert np.array_equal(a.strength, strength_factors(a.family, (5.0, 0.0), 1))
    assert np.array_equal(a.strength, b.strength) and not np.array_equal(a.strength, c.strength)
    assert np.all(a.strength[a.family == 1] == 1.0) and np.all(a.strength[a.family == 0] != 1.0)


def test_a_material_file_from_before_the_key_means_uniform_strength(tmp_path):
    """A material file written before strength_weibull_modulus existed is read
    with 0 (uniform, its old behaviour) and resolves like one that says 0."""
    import yaml

    from dem_size.config.material import DEFAULT_MATERIAL, load_material

    data = yaml.safe_load(DEFAULT_MATERIAL.read_text())
    for family in ("mm", "itz"):
        del data["bonds"][family]["strength_weibull_modulus"]
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump(data))
    mat = load_material(old)
    assert mat.data["bonds"]["mm"]["strength_weibull_modulus"] == 0
    assert mat.data["bonds"]["itz"]["strength_weibull_modulus"] == 0
    assert mat.data == load_material().data


# --- the correlated strength field (issue 18: bond-strength heterogeneity with a
# correlation length, so that weak bonds come in weak regions)

def test_correlated_field_has_unit_variance_and_the_gaussian_covariance():
    """Over many seeds, g at two points a distance r apart has the covariance
    exp(-r^2 / (2 l^2)) by hand: 1 at r = 0, e^-0.5 = 0.607 at r = l, e^-4.5 =
    0.011 at r = 3 l. 100 point pairs per seed, spread 1 m apart (100 l) so that
    they are independent samples; 400 seeds. The estimates' standard errors are
    about sqrt((1 + rho^2) / 40,000) < 0.006; the margins are 0.03."""
    from dem_size.core.bonds import correlated_normals

    length = 0.01
    rng = np.random.default_rng(0)
    base = rng.uniform(0.0, 10.0, size=(100, 3))  # [m]
    direction = rng.normal(size=(100, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    for r, rho in ((0.0, 1.0), (length, math.exp(-0.5)), (3 * length, math.exp(-4.5))):
        prod, var = [], []
        for seed in range(400):
            g = correlated_normals(np.vstack([base, base + r * direction]), length, seed)
            prod.append(g[:100] * g[100:])
            var.append(g[:100] ** 2)
        assert np.mean(var) == pytest.approx(1.0, abs=0.03)
        assert np.mean(prod) == pytest.approx(rho, abs=0.03)


def test_correlated_factors_keep_the_weibull_law_and_are_alike_nearby():
    """Bonds at one point share one factor; over a domain of many correlation
    lengths the factors keep mean 1 and the Weibull scatter of their modulus
    (the marginal of u = Phi(g) is uniform); neighbours 1/10 of a length apart
    are nearly equal, whereas independent draws are not."""
    m, length = 5.0, 0.01
    rng = np.random.default_rng(1)
    pts = rng.uniform(0.0, 2.0, size=(60_000, 3))  # 200 lengths a side
    fam = np.zeros(pts.shape[0], dtype=np.int8)
    f = strength_factors(fam, (m, 0.0), seed=7, points=pts, correlation_length=length)
    assert f.mean() == pytest.approx(1.0, abs=0.02)
    assert f.std() / f.mean() == pytest.approx(weibull_cov(m), rel=0.05)
    assert np.array_equal(f, strength_factors(fam, (m, 0.0), 7, pts, length))
    twin = strength_factors(np.zeros(2, dtype=np.int8), (m, 0.0), 7,
                            np.array([pts[0], pts[0]]), length)
    assert twin[0] == twin[1] == f[0]
    near = strength_factors(fam[:2000], (m, 0.0), 7, pts[:2000] + [0.1 * length, 0, 0],
                            length)
    assert np.corrcoef(f[:2000], near)[0, 1] > 0.97
    indep = strength_factors(fam, (m, 0.0), seed=7)
    assert abs(np.corrcoef(indep[:2000], near)[0, 1]) < 0.1
    with pytest.raises(ValueError, match="one point per bond"):
        strength_factors(fam, (m, 0.0), 7, None, length)


def test_correlation_length_key_is_checked_and_keeps_earlier_run_ids(tmp_path):
    from dem_size.config.study import RunSpec

    m = load_material(None, {"bonds.strength_correlation_length_mm": 10})
    assert m.model_parameters().strength_correlation_length == pytest.approx(0.01)
    assert load_material().model_parameters().strength_correlation_length == 0.0
    data = yaml.safe_load(DEFAULT_MATERIAL.read_text())
    data["bonds"]["strength_correlation_length_mm"] = -1
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_material(p)
    assert "bad.yaml" in str(err.value)
    assert "bonds.strength_correlation_length_mm" in str(err.value)
    # a run with the default 0 has the id it had before the key (pinned in
    # test_cored); a length > 0 is a new run
    run = RunSpec(30.0, 2.0, 0.2, 0, 240.0)
    assert run.run_id(m) != run.run_id(load_material())
