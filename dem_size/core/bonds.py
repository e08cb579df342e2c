"""Creation of the cohesive bonds (seed Eqs. 1-3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels
from .params import AGGREGATE, FAMILY_ITZ, FAMILY_MM, MORTAR


@dataclass
class BondSet:
    """The bonds of a specimen, sorted by (i, j) with i < j.

    i, j: (B,) int64 particle indices. l0: (B,) initial length |d_ij(0)| [m].
    rb: (B,) bond radius min(r_i, r_j) [m] (Eq. 3). family: (B,) int8,
    FAMILY_MM or FAMILY_ITZ. strength: (B,) each bond's strength factor f
    (`strength_factors`), None: 1 for every bond.
    """

    i: np.ndarray
    j: np.ndarray
    l0: np.ndarray
    rb: np.ndarray
    family: np.ndarray
    strength: np.ndarray | None = None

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


# salt of the strength draw, so that its stream is not the packing's own
STRENGTH_SALT = 0x5EED_B0ED


def strength_factors(family: np.ndarray, moduli: tuple[float, ...], seed: int) -> np.ndarray:
    """(B,) the strength factor f of each bond: f = lambda W, W ~ Weibull(m) of
    its family's modulus m = moduli[family], lambda = 1 / Gamma(1 + 1/m) so that
    E[f] = 1; the bond's tensile strength and cohesion are both f times its
    family's. Deterministic: one uniform number u per bond, in bond order, from a
    Generator seeded with (seed, STRENGTH_SALT), W = (-ln(1 - u))^(1/m). A family
    of modulus 0 has f = 1 exactly (and draws nothing when no family scatters)."""
    family = np.asarray(family)
    f = np.ones(family.shape[0])
    if not any(m > 0 for m in moduli):
        return f
    u = np.random.default_rng([int(seed), STRENGTH_SALT]).random(family.shape[0])
    for fam, m in enumerate(moduli):
        if m > 0:
            sel = family == fam
            f[sel] = (-np.log1p(-u[sel])) ** (1.0 / m) / math.gamma(1.0 + 1.0 / m)
    return f


def bond_csr(n: int, bonds: BondSet) -> np.ndarray:
    """bond_start (n + 1,): the bonds whose first particle is p are
    bond_start[p]:bond_start[p + 1] (bonds are sorted by i)."""
    bond_start = np.zeros(n + 1, dtype=np.int64)
    np.add.at(bond_start, bonds.i + 1, 1)
    return np.cumsum(bond_start)
