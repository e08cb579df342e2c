"""Creation of the cohesive bonds (seed Eqs. 1-3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels
from .libm import cos, log1p, power
from .params import AGGREGATE, FAMILY_ITZ, FAMILY_MM, MORTAR


@dataclass
class BondSet:
    """The bonds of a specimen, sorted by (i, j) with i < j.

    i, j: (B,) int64 particle indices. l0: (B,) initial length |d_ij(0)| [m].
    rb: (B,) bond radius min(r_i, r_j) [m] (Eq. 3). family: (B,) int8,
    FAMILY_MM or FAMILY_ITZ. strength: (B,) each bond's strength factor f
    (`strength_factors`), None: 1 for every bond. stiffness: (B,) each bond's
    stiffness factor s (`surface_factors`): its springs, and with its onset and
    shear openings unchanged its strength as a force, are s times its family's;
    None: 1 for every bond.
    """

    i: np.ndarray
    j: np.ndarray
    l0: np.ndarray
    rb: np.ndarray
    family: np.ndarray
    strength: np.ndarray | None = None
    stiffness: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.i.shape[0])

    @classmethod
    def empty(cls) -> "BondSet":
        z = np.zeros(0, dtype=np.int64)
        return cls(z, z.copy(), np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int8))

    @classmethod
    def from_pairs(cls, x: np.ndarray, radius: np.ndarray, phase: np.ndarray,
                   i: np.ndarray, j: np.ndarray) -> "BondSet":
        """Bonds for explicit pairs (sorted here; i < j is enforced)."""
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        order = np.lexsort((hi, lo))
        lo, hi = lo[order], hi[order]
        d = x[hi] - x[lo]
        # the same arithmetic as the kernels, so that u_n is 0 at creation (to an ulp)
        l0 = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
        rb = np.minimum(radius[lo], radius[hi])
        both_mortar = (phase[lo] == MORTAR) & (phase[hi] == MORTAR)
        family = np.where(both_mortar, FAMILY_MM, FAMILY_ITZ).astype(np.int8)
        return cls(lo, hi, l0, rb, family)


def create_bonds(x: np.ndarray, radius: np.ndarray, phase: np.ndarray, gamma: float) -> BondSet:
    """Bond every pair with |d_ij| / (r_i + r_j) <= 1 + gamma (Eq. 1) of which at
    least one particle is mortar; aggregate-aggregate pairs are never bonded.
    Mortar-mortar pairs form the ``mm`` family, mortar-aggregate pairs the ``itz``."""
    if not gamma > 0.0:
        raise ValueError(f"gamma must be > 0 (Eq. 1), got {gamma}")
    x = np.ascontiguousarray(x, dtype=np.float64)
    radius = np.ascontiguousarray(radius, dtype=np.float64)
    none = np.zeros(x.shape[0] + 1, dtype=np.int64)
    start, partner = kernels.neighbour_pairs(x, radius, 1.0 + gamma, 0.0, none,
                                             np.zeros(0, dtype=np.int64))
    first = np.repeat(np.arange(x.shape[0], dtype=np.int64), np.diff(start))
    keep = (phase[first] == MORTAR) | (phase[partner] == MORTAR)
    assert not np.any((phase[first] == AGGREGATE) & (phase[partner] == AGGREGATE) & keep)
    return BondSet.from_pairs(x, radius, phase, first[keep], partner[keep])


# salts of the strength draws, so that their streams are not the packing's own
STRENGTH_SALT = 0x5EED_B0ED
FIELD_SALT = 0xF1E1_D5EE
#: cosine modes of the correlated strength field (`correlated_normals`)
FIELD_MODES = 256


def correlated_normals(points: np.ndarray, length: float, seed: int,
                       modes: int = FIELD_MODES) -> np.ndarray:
    """(P,) a stationary Gaussian random field g at ``points`` (P, 3) [m], of mean
    0, variance 1 and covariance E[g(x) g(x + r)] = exp(-|r|^2 / (2 length^2))
    (0.61 at one correlation length, 0.14 at two), by the spectral method: g(x) =
    sqrt(2 / M) sum_k cos(k . x + phi_k) over M = ``modes`` wave vectors k drawn
    from N(0, I / length^2) and phases phi_k uniform in [0, 2 pi), so that
    E[cos(k . r)] = exp(-|r|^2 / (2 length^2)). The field lives in the packing's
    own coordinates: two specimens of one seed see one field. Its one-point
    distribution is a sum of M cosines, Gaussian to O(1 / M) in its moments."""
    rng = np.random.default_rng([int(seed), FIELD_SALT])
    k = rng.normal(size=(modes, 3)) / length
    phi = rng.uniform(0.0, 2.0 * math.pi, size=modes)
    points = np.asarray(points, dtype=np.float64)
    g = np.empty(points.shape[0])
    chunk = 16_384  # (chunk, modes) doubles at a time: 32 MiB
    for a in range(0, points.shape[0], chunk):
        p = points[a:a + chunk]
        # k . x as three products and two sums, not a matrix product: BLAS picks
        # its kernel (and its rounding) by the CPU; the cosines are the C library's
        phase = p[:, 0:1] * k[:, 0] + p[:, 1:2] * k[:, 1] + p[:, 2:3] * k[:, 2] + phi
        g[a:a + chunk] = cos(phase).sum(axis=1)
    return g * math.sqrt(2.0 / modes)


def strength_factors(family: np.ndarray, moduli: tuple[float, ...], seed: int,
                     points: np.ndarray | None = None,
                     correlation_length: float = 0.0) -> np.ndarray:
    """(B,) the strength factor f of each bond: f = lambda W, W ~ Weibull(m) of
    its family's modulus m = moduli[family], lambda = 1 / Gamma(1 + 1/m) so that
    E[f] = 1; the bond's tensile strength and cohesion are both f times its
    family's. W = (-ln(1 - u))^(1/m) from one number u in (0, 1) per bond.

    With ``correlation_length`` 0 the u are independent: uniform numbers in bond
    order from a Generator seeded with (seed, STRENGTH_SALT). With a length > 0
    they are spatially correlated: u = Phi(g) of the Gaussian field g of
    `correlated_normals` at each bond's ``points`` row (its midpoint), so that
    bonds closer than the length are alike and the weak bonds come in weak
    regions of about that size (the field of a specimen is a function of its
    seed alone). Deterministic either way. A family of modulus 0 has f = 1
    exactly (and nothing is drawn when no family scatters)."""
    family = np.asarray(family)
    f = np.ones(family.shape[0])
    if not any(m > 0 for m in moduli):
        return f
    if correlation_length > 0:
        if points is None or len(points) != family.shape[0]:
            raise ValueError("a correlated strength field needs one point per bond")
        g = correlated_normals(points, correlation_length, seed)
        # Phi(g) = erfc(-g / sqrt 2) / 2, kept inside (0, 1) so that W is finite
        u = 0.5 * np.frompyfunc(math.erfc, 1, 1)(-g / math.sqrt(2.0)).astype(np.float64)
        u = np.clip(u, 1e-300, 1.0 - 2.0 ** -53)
    else:
        u = np.random.default_rng([int(seed), STRENGTH_SALT]).random(family.shape[0])
    for fam, m in enumerate(moduli):
        if m > 0:
            sel = family == fam
            f[sel] = power(-log1p(-u[sel]), 1.0 / m) / math.gamma(1.0 + 1.0 / m)
    return f


#: the largest factor `surface_factors` gives a sphere's bonds
SURFACE_FACTOR_MAX = 3.0
#: radius classes per phase of the core's bond counts (`surface_factors`)
SURFACE_RADIUS_CLASSES = 8
#: width of the depth bins of the surface layer, in each sphere's radius (`surface_factors`)
SURFACE_DEPTH_BIN = 0.5


def bonds_per_particle(n: int, bonds: BondSet) -> np.ndarray:
    """(n,) the number of bonds each particle has (both ends counted)."""
    return np.bincount(bonds.i, minlength=n) + np.bincount(bonds.j, minlength=n)


def surface_sphere_factors(counts: np.ndarray, radius: np.ndarray, phase: np.ndarray,
                           depth: np.ndarray, gamma: float) -> np.ndarray:
    """(N,) the factor s_i of each sphere of a surface-compensated bond set
    (`surface_factors`), from its bond count ``counts`` (N,), radius, phase and
    the depth of its centre below the free surface [m].

    A sphere i can lack bonds because of the surface only where a partner of
    the largest radius r_max could have sat beyond it: depth_i < (1 + gamma)
    r_i + gamma r_max (the farthest bonded centre, (1 + gamma)(r_i + r_j)
    away, lies at least r_j inside); the others are the core. Each phase's
    spheres are split into SURFACE_RADIUS_CLASSES classes of radius (at the
    quantiles of its core's radii), and n_ref of a class is the mean bond
    count of its core spheres (of the phase's whole core where a class has
    none). The surface spheres of a class are binned by their depth in their
    own radii (bins of SURFACE_DEPTH_BIN), and each bin's spheres get s_i =
    n_ref / mean(n) of the bin, kept within [1 / SURFACE_FACTOR_MAX,
    SURFACE_FACTOR_MAX]: the layer's mean deficit (or surplus, where a wall
    orders a denser second layer) at that depth is made up, and the spread of
    the counts within it is kept as the core's is (a per-sphere n_ref / n_i
    would raise the spheres that lack bonds by chance too, and clipping at 1
    would bias the bins that lack nothing). Core spheres have s_i = 1, as has
    every sphere of a phase with no core sphere."""
    radius = np.asarray(radius, dtype=np.float64)
    n = radius.shape[0]
    counts = np.asarray(counts, dtype=np.float64)
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != (n,) or counts.shape != (n,) or not np.all(np.isfinite(depth)):
        raise ValueError("surface factors need one bond count and one finite depth "
                         "per particle")
    s = np.ones(n)
    if n == 0:
        return s
    surface = depth < (1.0 + gamma) * radius + gamma * float(radius.max())
    layer = np.floor(np.maximum(depth, 0.0) / (SURFACE_DEPTH_BIN * radius)).astype(np.int64)
    q = np.linspace(0.0, 1.0, SURFACE_RADIUS_CLASSES + 1)[1:-1]
    for ph in np.unique(phase):
        mine = phase == ph
        core = mine & ~surface
        out = mine & surface
        if not np.any(core) or not np.any(out):
            continue
        edges = np.unique(np.quantile(radius[core], q))
        cls = np.searchsorted(edges, radius, side="right")
        total = np.bincount(cls[core], weights=counts[core], minlength=edges.size + 1)
        members = np.bincount(cls[core], minlength=edges.size + 1)
        n_ref = np.where(members > 0, total / np.maximum(members, 1), counts[core].mean())
        # one bin per (class, depth bin) of the surface spheres
        cell = cls[out] * (int(layer[out].max()) + 1) + layer[out]
        _, which = np.unique(cell, return_inverse=True)
        mean = (np.bincount(which, weights=counts[out]) / np.bincount(which))[which]
        s[out] = np.clip(n_ref[cls[out]] / np.maximum(mean, 1e-300),
                         1.0 / SURFACE_FACTOR_MAX, SURFACE_FACTOR_MAX)
    return s


def surface_factors(bonds: BondSet, radius: np.ndarray, phase: np.ndarray,
                    depth: np.ndarray, gamma: float) -> np.ndarray:
    """(B,) the stiffness factors of a surface-compensated bond set: the bonds
    of the spheres that lost neighbours to a free surface made stiffer, and
    with their openings kept stronger as forces, in proportion to the bonds
    their depth lacks on average, so that the surface layer is as stiff and
    strong as the core (docs/model.md, "Surface compensation"). A bond's
    factor is (s_i + s_j) / 2 of its spheres' `surface_sphere_factors`;
    ``depth`` (N,) is each centre's depth below the free surface [m].
    Deterministic."""
    radius = np.asarray(radius, dtype=np.float64)
    s = surface_sphere_factors(bonds_per_particle(radius.shape[0], bonds), radius,
                               phase, depth, gamma)
    return 0.5 * (s[bonds.i] + s[bonds.j])


def bond_csr(n: int, bonds: BondSet) -> np.ndarray:
    """bond_start (n + 1,): the bonds whose first particle is p are
    bond_start[p]:bond_start[p + 1] (bonds are sorted by i)."""
    bond_start = np.zeros(n + 1, dtype=np.int64)
    np.add.at(bond_start, bonds.i + 1, 1)
    return np.cumsum(bond_start)
