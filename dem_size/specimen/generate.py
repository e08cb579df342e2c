"""Dense random packings of a cylinder (MODEL.md section 2).

Aggregates are sampled from their Fuller grading up to their share of the solid
volume, mortar particles fill the rest. Version 1 of the generator places them
at random with shrunken radii inside the cylinder, then grows them while
frictionless, damped DEM runs inside a rigid cylindrical wall and two end
planes, until they reach their sizes and the assembly is at rest with small
overlaps. Version 2 places them at their sizes and takes the overlaps out with
FIRE, an energy minimiser (`Simulation.minimize`), inside the same wall and
planes, to the same bounds; it takes about a fifth of version 1's time. The
result depends only on (D, H, grading, seed, generator version), not on the
CPU: powers, cosines and sines are the C library's (`core.libm`), not NumPy's
CPU-dispatched ufuncs, and so are the sphere masses of the packing DEM.

A *cored* specimen (`core_cylinder`) is cut from such a packing grown in a
larger mould, CORING_MARGIN largest aggregates wider on every side and as much
higher at both ends: the particles whose centres lie inside the mantle and
whose spheres lie between the two end planes are kept, so that its mantle and
its end faces cut through the bulk, as a drill and a saw do, instead of lying
against a wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core import BondSet, InstabilityError, ModelParameters, Phase, Platens, Simulation
from ..core.libm import cos_sin, power
from ..core.params import AGGREGATE, MORTAR
from .grading import Grading
from .packing import Packing

# the generators: "1" grows the spheres from 0.45 of their radii in 24 stages
# of the damped DEM, then relaxes them with it; "2" places them at their radii
# and relaxes them with FIRE (`Simulation.minimize`), checked every
# FIRE_CHECK_STEPS steps, its step up to FIRE_DT_MAX_FACTOR times the packing
# DEM's (BENCHMARKS.md, "A packing relaxed by FIRE"). The default, since
# 2026-12-25, is 2: a fifth of the time, and peak stresses within the
# packings' scatter of version 1's, on packings a little different (cores
# 1-2 % denser, with 3 % more aggregate). Every run before was made by 1,
# which a study names with `specimen.generator: 1` (the run ids it had)
GENERATORS = ("1", "2")
GENERATOR_VERSION = "2"
FIRE_GENERATOR = "2"
FIRE_CHECK_STEPS = 100
FIRE_DT_MAX_FACTOR = 2.0
SOLID_FRACTION = 0.64
# how a specimen is made: packed in its mould (cast) or cut from a larger packing
PREPARATIONS = ("cast", "cored")
CAST = "cast"
CORING_VERSION = "1"
# the larger mould of a cored specimen reaches this many largest aggregate
# diameters beyond the specimen on every side (2 d_max wider and higher in all)
CORING_MARGIN = 1.0


def fuller_diameters(rng: np.random.Generator, d_min: float, d_max: float, exponent: float,
                     volume: float) -> np.ndarray:
    """Diameters whose volumes add up to ``volume``, sampled so that the passing
    volume fraction follows Fuller's curve P(d) = (d / d_max)^n between d_min and
    d_max. By volume the density is n d^(n-1); by number it is proportional to
    d^(n-4), sampled by inverting its distribution function."""
    a = exponent - 3.0
    lo, hi = d_min ** a, d_max ** a
    out = []
    total = 0.0
    while total < volume:
        u = rng.random(1024)
        if not d_min < d_max:
            d = np.full(1024, d_min)
        elif a == 0.0:  # n = 3: the number density is 1 / d, log-uniform
            d = d_min * power(d_max / d_min, u)
        else:
            d = power(lo + u * (hi - lo), 1.0 / a)
        v = math.pi / 6.0 * power(d, 3.0)
        cum = total + np.cumsum(v)
        k = int(np.searchsorted(cum, volume))  # first index at or past the target
        if k < len(d):
            # keep the last particle only if that brings the total closer
            keep = k + 1 if cum[k] - volume < volume - (cum[k - 1] if k else total) else k
            out.append(d[:keep])
            break
        out.append(d)
        total = cum[-1]
    return np.concatenate(out) if out else np.zeros(0)


def uniform_diameters(rng: np.random.Generator, d_min: float, d_max: float,
                      volume: float) -> np.ndarray:
    """Diameters uniform in [d_min, d_max] by number, up to ``volume``."""
    out = []
    total = 0.0
    while total < volume:
        d = rng.uniform(d_min, d_max, 1024)
        cum = total + np.cumsum(math.pi / 6.0 * power(d, 3.0))
        k = int(np.searchsorted(cum, volume))
        if k < len(d):
            out.append(d[:k + 1])
            break
        out.append(d)
        total = cum[-1]
    return np.concatenate(out) if out else np.zeros(0)


def _power_integral(p: float, lo: float, hi: float) -> float:
    """The integral of d^p from lo to hi."""
    if abs(p + 1.0) < 1e-12:
        return math.log(hi / lo)
    return (hi ** (p + 1.0) - lo ** (p + 1.0)) / (p + 1.0)


def fuller_mean_cube(d_min: float, d_max: float, exponent: float) -> float:
    """E[d^3] by number of `fuller_diameters`: with the number density
    proportional to d^(n-4) on [d_min, d_max], E[d^3] = int d^(n-1) / int d^(n-4)."""
    if not d_min < d_max:
        return d_min ** 3
    return (_power_integral(exponent - 1.0, d_min, d_max)
            / _power_integral(exponent - 4.0, d_min, d_max))


def uniform_mean_cube(d_min: float, d_max: float) -> float:
    """E[d^3] of `uniform_diameters`: (d_min + d_max)(d_min^2 + d_max^2) / 4."""
    return (d_min + d_max) * (d_min ** 2 + d_max ** 2) / 4.0


def expected_particles(diameter: float, height: float, grading: Grading,
                       solid_fraction: float = SOLID_FRACTION) -> float:
    """The number of particles `pack_cylinder` makes for a cylinder [m], in
    closed form: the aggregates' share of the solid volume over their mean
    volume, plus the mortar's (before the few the relaxation may take out)."""
    solid = solid_fraction * math.pi * diameter ** 2 / 4.0 * height
    v_agg = math.pi / 6.0 * fuller_mean_cube(*grading.aggregate_diameters,
                                             grading.fuller_exponent)
    v_mor = math.pi / 6.0 * uniform_mean_cube(*grading.mortar_diameters)
    share = grading.aggregate_volume_fraction
    return solid * (share / v_agg + (1.0 - share) / v_mor)


@dataclass(frozen=True)
class PackingReport:
    """How good a packing is: solid fraction, overlaps relative to the smaller
    radius (mean over contacts, and largest), the kinetic energy left when the
    growth stopped (the packing itself is at rest), and the DEM steps it took."""

    n_particles: int
    solid_fraction: float
    aggregate_volume_fraction: float
    mean_overlap_ratio: float
    max_overlap_ratio: float
    kinetic_energy_j: float
    steps: int


# The packing DEM uses its own fixed, frictionless phases, so that a packing
# depends on nothing but the geometry, the grading and the seed.
PACKING_PHASES = (Phase(2400.0, 10e9, 0.0), Phase(2400.0, 10e9, 0.0))
PACKING_DT_SAFETY = 0.5
# The packing DEM's neighbour list reaches this fraction of the smallest radius
# beyond contact, and its neighbour search PACKING_SEARCH_SKIN_RATIO: each
# rebuild takes the list from the search's wider list until a particle has
# moved half the difference (`Simulation` search_skin_ratio), so that its
# particles, which move fast, are searched for every ~7 rebuilds, not at every
# one (a search costs 10-14 rebuilds taken from the wider list). Neither
# changes a number: every pair in contact is in every list, a pair out of
# contact adds an exact zero, the list is the one a search would make, and the
# time step counts the candidates of the core's skin
# (`Simulation.critical_time_step`). Until 2026-12-25 the list reached 1.0
# r_min and was searched at every rebuild (BENCHMARKS.md, "Packing generation
# against the run" and its "The list taken from a wider one").
PACKING_LIST_SKIN_RATIO = 0.3
PACKING_SEARCH_SKIN_RATIO = 3.0
# Frictionless and unbonded, the packing DEM's forces all lie along contact
# normals: its steps skip the rotations, which cannot move a particle
# (`Simulation` translation_only; the same positions bit for bit).
PACKING_TRANSLATION_ONLY = True


def pack_cylinder(diameter: float, height: float, grading: Grading, seed: int,
                  solid_fraction: float = SOLID_FRACTION, **options
                  ) -> tuple[Packing, PackingReport]:
    """A dense random packing of a cylinder of the given diameter and height [m]
    (axis z, ends at z = 0 and z = H), deterministic for a seed (`_pack`, whose
    ``options`` these are). The packing DEM has its own phases and time step: an
    instability in it says so, never that the material's dt_safety is to blame."""
    try:
        return _pack(diameter, height, grading, seed, solid_fraction, **options)
    except InstabilityError as exc:
        reason = str(exc).split(" The time step is too large")[0]
        raise InstabilityError(
            f"the packing generator failed on a D {diameter * 1e3:g} mm x H {height * 1e3:g} "
            f"mm cylinder (seed {seed}): {reason} The packing DEM has its own time step "
            f"(dt_safety {PACKING_DT_SAFETY:g}, whatever the material's numerics.dt_safety): "
            f"check the grading ({grading})") from None


def coring_mould(diameter: float, height: float, grading: Grading) -> tuple[float, float, float]:
    """(mould diameter, mould height, margin) [m] of the packing a cored
    specimen is cut from: CORING_MARGIN largest aggregates beyond it all round."""
    margin = CORING_MARGIN * grading.aggregate_diameters[1]
    return diameter + 2.0 * margin, height + 2.0 * margin, margin


def core_cylinder(diameter: float, height: float, grading: Grading, seed: int,
                  solid_fraction: float = SOLID_FRACTION, **options
                  ) -> tuple[Packing, PackingReport]:
    """A cylinder of the given diameter and height [m] cored from a packing of
    the larger mould (`coring_mould`, made by `pack_cylinder` with the same seed),
    shifted so that the cuts are at z = 0 and z = H: the particles whose centres
    lie within the radius (the drill: the spheres it cuts reach up to a radius
    beyond the mantle) and whose spheres lie wholly between the two end planes
    (the saw, the end faces ground flat). The report is the cored specimen's,
    its solid fraction over the nominal cylinder, its steps the mould's."""
    mould_d, mould_h, margin = coring_mould(diameter, height, grading)
    big, big_report = pack_cylinder(mould_d, mould_h, grading, seed, solid_fraction, **options)
    x = big.x - np.array([0.0, 0.0, margin])
    # drilled: the centre inside the mantle; sawn and ground flat: the whole
    # sphere between the two end planes (a sphere cannot be cut, and one left
    # standing proud of the face would meet the platen alone)
    inside = ((np.hypot(x[:, 0], x[:, 1]) < diameter / 2.0)
              & (x[:, 2] - big.radius >= 0.0) & (x[:, 2] + big.radius <= height))
    packing = Packing(np.ascontiguousarray(x[inside]), big.radius[inside].copy(),
                      big.phase[inside].copy()).sorted_spatially()
    volumes = 4.0 / 3.0 * math.pi * power(packing.radius, 3.0)
    report = PackingReport(
        n_particles=len(packing),
        solid_fraction=float(volumes.sum() / (math.pi * diameter ** 2 / 4.0 * height)),
        aggregate_volume_fraction=float(volumes[packing.phase == AGGREGATE].sum()
                                        / volumes.sum()),
        mean_overlap_ratio=big_report.mean_overlap_ratio,
        max_overlap_ratio=big_report.max_overlap_ratio,
        kinetic_energy_j=big_report.kinetic_energy_j, steps=big_report.steps)
    return packing, report


def make_packing(diameter: float, height: float, grading: Grading, seed: int,
                 preparation: str = CAST, **options) -> tuple[Packing, PackingReport]:
    """The specimen of a preparation: `pack_cylinder` (cast) or `core_cylinder`."""
    if preparation not in PREPARATIONS:
        raise ValueError(f"preparation must be one of {', '.join(PREPARATIONS)}, "
                         f"got {preparation!r}")
    make = pack_cylinder if preparation == CAST else core_cylinder
    return make(diameter, height, grading, seed, **options)


def _pack(diameter: float, height: float, grading: Grading, seed: int,
          solid_fraction: float = SOLID_FRACTION,
          growth_stages: int = 24, steps_per_stage: int = 300,
          relax_steps: int = 6000, max_removals: int = 20, threads: int | None = None,
          generator: str = GENERATOR_VERSION) -> tuple[Packing, PackingReport]:
    if generator not in GENERATORS:
        raise ValueError(f"generator must be one of {', '.join(GENERATORS)}, got {generator!r}")
    fire = generator == FIRE_GENERATOR
    rng = np.random.default_rng(seed)
    cylinder = math.pi * diameter ** 2 / 4.0 * height
    solid = solid_fraction * cylinder
    d_agg = fuller_diameters(rng, *grading.aggregate_diameters, grading.fuller_exponent,
                             grading.aggregate_volume_fraction * solid)
    d_mor = uniform_diameters(rng, *grading.mortar_diameters,
                              solid - math.pi / 6.0 * float(np.sum(power(d_agg, 3.0))))
    radius = 0.5 * np.concatenate([d_agg, d_mor])
    phase = np.concatenate([np.full(len(d_agg), AGGREGATE), np.full(len(d_mor), MORTAR)]
                           ).astype(np.int8)
    # random centres inside the cylinder, large particles first so that they fit;
    # version 2 places them at their sizes, its minimiser needs no growth
    start = 1.0 if fire else 0.45
    r0 = start * radius
    rho = np.sqrt(rng.random(len(radius))) * (diameter / 2.0 - r0)
    ang = rng.random(len(radius)) * 2.0 * math.pi
    z = r0 + rng.random(len(radius)) * (height - 2.0 * r0)
    cos, sin = cos_sin(ang)
    x = np.column_stack([rho * cos, rho * sin, z])

    if not (diameter > 0 and height > 0):
        raise ValueError(f"diameter and height must be > 0, got {diameter}, {height}")
    prm = ModelParameters(phases=PACKING_PHASES, contact_shear_ratio=0.0, local_damping=0.7,
                          dt_safety=PACKING_DT_SAFETY)
    sim = Simulation(x, r0, phase, BondSet.empty(), prm,
                     platens=Platens(0.0, height, 0.0, 0.0, wall_radius=diameter / 2.0),
                     threads=threads, list_skin_ratio=PACKING_LIST_SKIN_RATIO,
                     translation_only=PACKING_TRANSLATION_ONLY,
                     search_skin_ratio=PACKING_SEARCH_SKIN_RATIO)
    if not fire:
        scales = start * power(1.0 / start, np.arange(1, growth_stages + 1) / growth_stages)
        current = start
        for s in scales:
            sim.scale_radii(s / current)
            current = s
            sim.run(steps_per_stage)
        sim.radius[:] = radius  # remove the round-off of the growth factors
        sim.scale_radii(1.0)
    # relax (version 1: the damped DEM; 2: FIRE, checked more often, as it
    # converges in fewer steps); where the grading cannot fit (a jammed corner,
    # a narrow cylinder), take out the mortar particles that overlap most, a few
    # at a time, and relax again
    check = FIRE_CHECK_STEPS if fire else 500
    steps = 0
    for _ in range(max_removals + 1):
        done, last = 0, math.inf
        while done < relax_steps:
            if fire:
                sim.minimize(check, dt_max_factor=FIRE_DT_MAX_FACTOR)
            else:
                sim.run(check)
            done += check
            if _relaxed(sim, diameter, height):
                break
            if done % 500:
                continue
            mean = overlap_ratios(sim)[0]
            if mean > 0.98 * last:  # jammed: relaxing longer will not help
                break
            last = mean
        steps += sim.step_count
        if _relaxed(sim, diameter, height):
            break
        worst = per_particle_overlap(sim)
        worst[phase != MORTAR] = 0.0
        drop = np.argsort(worst)[::-1][:max(1, int(0.01 * len(radius)))]
        drop = drop[worst[drop] > 5e-3]
        if drop.shape[0] == 0:
            break
        keep = np.setdiff1d(np.arange(len(radius)), drop)
        radius, phase = radius[keep], phase[keep]
        sim = Simulation(sim.x[keep], radius.copy(), phase, BondSet.empty(), prm,
                         platens=Platens(0.0, height, 0.0, 0.0, wall_radius=diameter / 2.0),
                         threads=threads, list_skin_ratio=PACKING_LIST_SKIN_RATIO,
                         translation_only=PACKING_TRANSLATION_ONLY,
                         search_skin_ratio=PACKING_SEARCH_SKIN_RATIO)
    mean, worst = overlap_ratios(sim)
    residual_ke = sim.kinetic_energy()
    # frictionless rattlers keep drifting (local damping acts on forces, and a
    # free particle feels none): the packing is a geometry, handed over at rest
    volumes = 4.0 / 3.0 * math.pi * power(radius, 3.0)
    report = PackingReport(
        n_particles=sim.n, solid_fraction=float(volumes.sum() / cylinder),
        aggregate_volume_fraction=float(volumes[phase == AGGREGATE].sum() / volumes.sum()),
        mean_overlap_ratio=mean, max_overlap_ratio=worst,
        kinetic_energy_j=residual_ke, steps=steps)
    return Packing(sim.x.copy(), radius.copy(), phase.copy()).sorted_spatially(), report


def _relaxed(sim: Simulation, diameter: float, height: float) -> bool:
    mean, worst = overlap_ratios(sim)
    return mean < 1e-3 and worst < 5e-3 and boundary_overlap_ratio(sim, diameter, height) < 5e-3


def per_particle_overlap(sim: Simulation) -> np.ndarray:
    """Each particle's largest overlap / its radius, with particles and boundaries."""
    r = sim.radius
    rho = np.hypot(sim.x[:, 0], sim.x[:, 1])
    out = np.maximum.reduce([rho + r - sim.wall_radius, r - sim.x[:, 2],
                             sim.x[:, 2] + r - sim.platen_z_top]) / r
    i, j = sim.pair_i, sim.pair_j
    if i.shape[0]:
        delta = r[i] + r[j] - np.linalg.norm(sim.x[j] - sim.x[i], axis=1)
        np.maximum.at(out, i, delta / r[i])
        np.maximum.at(out, j, delta / r[j])
    return out


def boundary_overlap_ratio(sim: Simulation, diameter: float, height: float) -> float:
    """Largest overlap of a particle with the wall or an end plane / its radius."""
    r = sim.radius
    rho = np.hypot(sim.x[:, 0], sim.x[:, 1])
    out = np.maximum.reduce([rho + r - diameter / 2.0, r - sim.x[:, 2], sim.x[:, 2] + r - height])
    return float(np.max(out / r))


def overlap_ratios(sim: Simulation) -> tuple[float, float]:
    """(mean, largest) overlap / smaller radius over the touching pairs."""
    i, j = sim.pair_i, sim.pair_j
    if i.shape[0] == 0:
        return 0.0, 0.0
    d = np.linalg.norm(sim.x[j] - sim.x[i], axis=1)
    delta = sim.radius[i] + sim.radius[j] - d
    touching = delta > 0
    if not touching.any():
        return 0.0, 0.0
    ratio = delta[touching] / np.minimum(sim.radius[i], sim.radius[j])[touching]
    return float(ratio.mean()), float(ratio.max())
