"""Small scenes for the tests, built by hand so that every number can be derived."""

from __future__ import annotations

import math

import numpy as np

from dem_size.core import (AGGREGATE, MORTAR, BondFamily, BondSet, ModelParameters, Phase,
                           Platens, Simulation, create_bonds)

E_MORTAR = 20e9
RHO = 2400.0


def params(**kw) -> ModelParameters:
    """Round-number parameters; families and phases can be replaced by keyword."""
    mm = BondFamily(modulus=30e9, shear_ratio=0.4, tensile_strength=5e6, cohesion=10e6,
                    friction_angle_deg=30.0, softening_ratio=0.0, moment_factor=0.0)
    itz = BondFamily(modulus=20e9, shear_ratio=0.3, tensile_strength=3e6, cohesion=6e6,
                     friction_angle_deg=25.0, softening_ratio=0.0, moment_factor=0.0)
    base = dict(phases=(Phase(RHO, E_MORTAR, 0.5), Phase(2700.0, 50e9, 0.6)),
                families=(mm, itz), gamma=0.5, contact_shear_ratio=0.3, local_damping=0.0,
                dt_safety=0.5, rotational_stiffness_factor=1.0, verlet_skin_ratio=0.3)
    base.update(kw)
    return ModelParameters(**base)


def family(**kw) -> BondFamily:
    base = dict(modulus=30e9, shear_ratio=0.4, tensile_strength=5e6, cohesion=10e6,
                friction_angle_deg=30.0, softening_ratio=0.0, moment_factor=0.0)
    base.update(kw)
    return BondFamily(**base)


def bonded_pair(r_i=1e-3, r_j=1e-3, gap=0.0, prm=None, phases=(MORTAR, MORTAR),
                threads=1) -> Simulation:
    """Two particles on the x axis, bonded, at rest; |d| = r_i + r_j + gap."""
    prm = prm or params()
    x = np.array([[0.0, 0.0, 0.0], [r_i + r_j + gap, 0.0, 0.0]])
    radius = np.array([r_i, r_j])
    phase = np.array(phases, dtype=np.int8)
    bonds = BondSet.from_pairs(x, radius, phase, [0], [1])
    return Simulation(x, radius, phase, bonds, prm, threads=threads)


def lattice(n=(4, 4, 4), r=1e-3, jitter=0.0, seed=0, aggregate_fraction=0.0, spacing=2.1):
    """Simple cubic lattice of spheres of radius r at spacing 2.1 r (so that a
    jitter of up to 0.025 r makes no overlaps; with gamma = 0.5 the face and face
    diagonal neighbours are bonded), with a random fraction of aggregates."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3)
    x = (g * spacing * r + r).astype(float)
    x += rng.uniform(-jitter, jitter, x.shape) * r
    radius = np.full(len(x), r)
    phase = np.where(rng.random(len(x)) < aggregate_fraction, AGGREGATE, MORTAR).astype(np.int8)
    return x, radius, phase


def lattice_sim(n=(4, 4, 4), r=1e-3, prm=None, platens=False, end_friction=0.3,
                strain_rate=0.0, threads=1, **kw) -> Simulation:
    prm = prm or params()
    x, radius, phase = lattice(n, r, **kw)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    pl = None
    if platens:
        zb = float((x[:, 2] - radius).min())
        zt = float((x[:, 2] + radius).max())
        pl = Platens(zb, zt, speed=0.5 * strain_rate * (zt - zb), end_friction=end_friction)
    return Simulation(x, radius, phase, bonds, prm, platens=pl, threads=threads)


def bond_stiffness(prm: ModelParameters, rb: float, l0: float, f: int = 0):
    """(k_n, k_s, k_b, k_t) of MODEL.md section 3, by hand."""
    fam = prm.families[f]
    area = math.pi * rb ** 2
    i_b = math.pi * rb ** 4 / 4.0
    kn = fam.modulus * area / l0
    ks = fam.shear_ratio * kn
    kb = prm.rotational_stiffness_factor * fam.modulus * i_b / l0
    kt = prm.rotational_stiffness_factor * fam.shear_ratio * fam.modulus * 2.0 * i_b / l0
    return kn, ks, kb, kt


def breaking_block(threads=1, chunk_particles=50, platen_rate=100.0, **kw) -> Simulation:
    """A 6 x 6 x 10 lattice of weak bonds with aggregates between frictional
    platens approaching at ``platen_rate`` times the height per second, not yet
    run: at the default rate many bonds break and become contacts in 4000
    steps, over several chunks. ``kw``: further model parameters."""
    weak = family(tensile_strength=0.5e6, cohesion=1.0e6, softening_ratio=1.0, moment_factor=0.5)
    prm = params(families=(weak, weak), local_damping=0.2, **kw)
    x, radius, phase = lattice((6, 6, 10), jitter=0.02, seed=5, aggregate_fraction=0.3)
    bonds = create_bonds(x, radius, phase, prm.gamma)
    zb, zt = float((x[:, 2] - radius).min()), float((x[:, 2] + radius).max())
    return Simulation(x, radius, phase, bonds, prm,
                      platens=Platens(zb, zt, speed=platen_rate * (zt - zb), end_friction=0.4),
                      threads=threads, chunk_particles=chunk_particles)


def assert_packing_is_dense_contained_and_relaxed(pk, report, diameter: float, height: float,
                                                  grading) -> np.ndarray:
    """A packing inside its cylinder [m] (to the 0.5 % of r its walls allow),
    its solid fraction the report's and at least 0.60, every overlap with
    another sphere, recomputed from the particles, at most 0.5 % of the
    smaller radius, the aggregate share near the grading's and every aggregate
    within its sizes. Returns the overlaps (pairs by rows, -1 on the diagonal)."""
    import pytest

    r = pk.radius
    rho = np.hypot(pk.x[:, 0], pk.x[:, 1])
    assert np.all(rho + r <= diameter / 2 + 0.005 * r)
    assert np.all(pk.x[:, 2] - r >= -0.005 * r)
    assert np.all(pk.x[:, 2] + r <= height + 0.005 * r)
    vol = 4 / 3 * math.pi * r ** 3
    fraction = vol.sum() / (math.pi * diameter ** 2 / 4 * height)
    assert fraction == pytest.approx(report.solid_fraction)
    assert fraction >= 0.60
    d = np.linalg.norm(pk.x[:, None] - pk.x[None], axis=-1)
    overlap = (r[:, None] + r[None] - d) / np.minimum(r[:, None], r[None])
    np.fill_diagonal(overlap, -1)
    assert overlap.max() <= 0.005 + 1e-9
    share = vol[pk.phase == AGGREGATE].sum() / vol.sum()
    assert share == pytest.approx(grading.aggregate_volume_fraction, abs=0.06)
    agg = 2 * r[pk.phase == AGGREGATE]
    lo, hi = grading.aggregate_diameters
    assert agg.min() >= lo - 1e-12 and agg.max() <= hi + 1e-12
    return overlap
