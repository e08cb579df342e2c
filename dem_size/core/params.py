"""Model parameters of the DEM core, in SI units (MODEL.md sections 1, 3-6).

These are the numbers the kernels need, already resolved; the material files a
person writes (with units in their key names) are turned into these by
`dem_size.config`. Defaults are a first estimate of a normal-strength concrete.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import kernels

MORTAR = 0
AGGREGATE = 1
PHASE_NAMES = ("mortar", "aggregate")

FAMILY_MM = 0  # mortar-mortar bonds
FAMILY_ITZ = 1  # mortar-aggregate bonds: the interfacial transition zone
FAMILY_NAMES = ("mm", "itz")


def require(ok: bool, key: str, value, rule: str) -> None:
    if not ok:
        raise ValueError(f"{key} must be {rule}, got {value!r}")


@dataclass(frozen=True)
class Phase:
    """A particle phase: density [kg/m^3], contact modulus E [Pa] (used in series
    for particle-particle contacts, alone against a rigid platen), and
    particle-particle friction coefficient [-]."""

    density: float
    contact_modulus: float
    friction: float

    def __post_init__(self):
        require(self.density > 0, "density", self.density, "> 0")
        require(self.contact_modulus > 0, "contact_modulus", self.contact_modulus, "> 0")
        require(self.friction >= 0, "friction", self.friction, ">= 0")


@dataclass(frozen=True)
class BondFamily:
    """Parameters of one bond family (MODEL.md section 3).

    modulus: bond modulus E_b [Pa], k_n = E_b A / L0.
    shear_ratio: alpha = k_s / k_n [-] (also scales the twisting stiffness).
    tensile_strength: sigma_t [Pa], onset of tension softening.
    cohesion: c [Pa] and friction_angle_deg: phi [deg] of the Mohr-Coulomb shear
        strength tau_c = max(0, c - (F_n / A) tan(phi)).
    softening_ratio: opening at full damage / onset opening - 1 (0 = brittle).
    moment_factor: beta in [0, 1], weight of the moments in sigma and tau.
    strength_weibull_modulus: m of the bonds' strength scatter: each bond's
        sigma_t and c are both times one factor f = W / Gamma(1 + 1/m), W ~
        Weibull(m), so E[f] = 1 (`bonds.strength_factors`); 0 (the default):
        every bond as strong as the family's figures. m in (0, 1] is refused
        (a scatter wider than the exponential's).
    """

    modulus: float
    shear_ratio: float
    tensile_strength: float
    cohesion: float
    friction_angle_deg: float
    softening_ratio: float
    moment_factor: float = 1.0
    strength_weibull_modulus: float = 0.0

    def __post_init__(self):
        require(self.modulus > 0, "modulus", self.modulus, "> 0")
        require(self.shear_ratio > 0, "shear_ratio", self.shear_ratio, "> 0")
        require(self.tensile_strength > 0, "tensile_strength", self.tensile_strength, "> 0")
        require(self.cohesion > 0, "cohesion", self.cohesion, "> 0")
        require(0 <= self.friction_angle_deg < 90, "friction_angle_deg",
                 self.friction_angle_deg, "in [0, 90)")
        require(self.softening_ratio >= 0, "softening_ratio", self.softening_ratio, ">= 0")
        require(0 <= self.moment_factor <= 1, "moment_factor", self.moment_factor, "in [0, 1]")
        require(self.strength_weibull_modulus == 0 or self.strength_weibull_modulus > 1,
                "strength_weibull_modulus", self.strength_weibull_modulus, "0 (uniform) or > 1")

    def row(self) -> np.ndarray:
        r = np.empty(kernels.N_FAMILY_COLUMNS)
        r[kernels.FAM_MODULUS] = self.modulus
        r[kernels.FAM_SHEAR_RATIO] = self.shear_ratio
        r[kernels.FAM_TENSILE_STRENGTH] = self.tensile_strength
        r[kernels.FAM_COHESION] = self.cohesion
        r[kernels.FAM_TAN_FRICTION] = math.tan(math.radians(self.friction_angle_deg))
        r[kernels.FAM_SOFTENING_RATIO] = self.softening_ratio
        r[kernels.FAM_MOMENT_FACTOR] = self.moment_factor
        r[kernels.FAM_TENSILE_STRAIN] = self.tensile_strength / self.modulus
        r[kernels.FAM_COHESION_STRAIN] = self.cohesion / self.modulus
        return r


def _default_phases() -> tuple[Phase, Phase]:
    # configs/concrete.yaml, the calibrated default concrete (docs/calibration.md)
    return (Phase(density=2200.0, contact_modulus=21.49e9, friction=0.5),
            Phase(density=2700.0, contact_modulus=51.62e9, friction=0.5))


def _default_families() -> tuple[BondFamily, BondFamily]:
    # configs/concrete.yaml (issue 18's calibration, docs/calibration.md)
    return (BondFamily(modulus=25.81e9, shear_ratio=0.18, tensile_strength=6.4e6,
                       cohesion=20.5e6, friction_angle_deg=0.0, softening_ratio=1.0,
                       moment_factor=0.0),
            BondFamily(modulus=21.49e9, shear_ratio=0.18, tensile_strength=3.1e6,
                       cohesion=9.505e6, friction_angle_deg=0.0, softening_ratio=1.0,
                       moment_factor=0.0))


@dataclass(frozen=True)
class ModelParameters:
    """Everything the DEM core needs besides the particles.

    phases: indexed by MORTAR / AGGREGATE. families: indexed by FAMILY_MM /
    FAMILY_ITZ. gamma: bond distance factor of Eq. 1. contact_shear_ratio:
    k_t / k_n of contacts (particle and platen). local_damping: alpha_d of the
    local non-viscous damping. dt_safety: dt = dt_safety * dt_crit.
    rotational_stiffness_factor: scales k_b and k_t (0 = no bending/twisting
    springs, as in YADE's CPM). verlet_skin_ratio: Verlet skin as a fraction of
    the smallest radius. strength_correlation_length: [m] of the field that
    draws the bonds' Weibull strength factors (`bonds.strength_factors`); 0
    (the default): each bond's factor independent of its neighbours'.
    unbalanced_force_tolerance: the unbalanced-force
    ratio (`Simulation.unbalanced_force_ratio`) that the adaptive loading rate
    holds the specimen to (`experiment.protocol.AdaptiveRate`); the fixed rate
    does not read it. rolling_friction: eta of the particle contacts' rolling and
    twisting resistance (`kernels._rolling_moment`: springs k_t Rbar^2 capped at
    eta Rbar F_n, on candidate contacts and broken bonds, not on platens); 0 (the
    default): none. surface_compensation: the bonds of the spheres that the
    specimen's mantle deprives of neighbours are stiffened and strengthened in
    proportion (`bonds.surface_factors`, applied by the test protocol, which
    knows the mantle); False (the default): every bond is its family's.
    """

    phases: tuple[Phase, Phase] = field(default_factory=_default_phases)
    families: tuple[BondFamily, BondFamily] = field(default_factory=_default_families)
    gamma: float = 0.5
    contact_shear_ratio: float = 0.3
    local_damping: float = 0.4
    dt_safety: float = 1.0
    rotational_stiffness_factor: float = 2.0
    verlet_skin_ratio: float = 0.3
    strength_correlation_length: float = 0.0
    unbalanced_force_tolerance: float = 0.01
    rolling_friction: float = 0.0
    surface_compensation: bool = False

    def __post_init__(self):
        if len(self.phases) != 2 or len(self.families) != 2:
            raise ValueError("the model has two phases (mortar, aggregate) and two bond "
                             "families (mm, itz)")
        require(self.gamma > 0, "gamma", self.gamma, "> 0 (Eq. 1)")
        require(self.contact_shear_ratio >= 0, "contact_shear_ratio",
                 self.contact_shear_ratio, ">= 0")
        require(0 <= self.local_damping < 1, "local_damping", self.local_damping, "in [0, 1)")
        require(self.dt_safety > 0, "dt_safety", self.dt_safety, "> 0")
        require(self.rotational_stiffness_factor >= 0, "rotational_stiffness_factor",
                 self.rotational_stiffness_factor, ">= 0")
        require(self.strength_correlation_length >= 0, "strength_correlation_length",
                self.strength_correlation_length, ">= 0")
        require(self.verlet_skin_ratio > 0, "verlet_skin_ratio", self.verlet_skin_ratio, "> 0")
        require(0 < self.unbalanced_force_tolerance < 1, "unbalanced_force_tolerance",
                self.unbalanced_force_tolerance, "in (0, 1)")
        require(self.rolling_friction >= 0, "rolling_friction", self.rolling_friction, ">= 0")

    def family_table(self) -> np.ndarray:
        return np.ascontiguousarray(np.vstack([f.row() for f in self.families]))

    def phase_modulus(self) -> np.ndarray:
        return np.array([p.contact_modulus for p in self.phases])

    def phase_friction(self) -> np.ndarray:
        return np.array([p.friction for p in self.phases])

    def phase_density(self) -> np.ndarray:
        return np.array([p.density for p in self.phases])
