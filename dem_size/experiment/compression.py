"""The uniaxial compression test of one cylinder (MODEL.md sections 5-7).

The packing is bonded (Eq. 1), the platens approach at a rate set in P-wave
transits of the specimen up to the expected peak, and the test runs until the
stress has fallen below a fraction of the peak after it, or a strain limit.
Measurements are taken every `output_interval` steps by observers of the step
loop; nothing here writes files (see `dem_size.store`).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..core import Platens, Simulation, create_bonds, kernels
from ..core.params import FAMILY_NAMES, ModelParameters, require
from ..specimen.packing import Packing


@dataclass(frozen=True)
class Loading:
    """How the platens load the specimen.

    end_friction: particle-platen Coulomb coefficient, or math.inf for `fixed`.
    transits_to_peak: P-wave transits of the specimen (H / c_p) in the time the
        platens take to reach ``expected_peak_strain``; the same number gives the
        same quasi-static quality for every size.
    stop_fraction: the run ends after the peak once the stress is below this
        fraction of the peak; ``strain_limit`` ends it in any case.
    samples_to_peak: measurements up to the expected peak (sets the interval).
    ramp_transits: the platens speed up linearly over this many transits (at most
        a quarter of the time to the peak), so that the start rings no wave.
    elastic_rate_factor: the platens move this many times faster until the first
        bond breaks (the response is elastic up to there), then slow down to the
        set rate over ``ramp_transits`` (benchmarks: BENCHMARKS.md, issue 6).
    """

    end_friction: float = 0.2
    transits_to_peak: float = 240.0
    expected_peak_strain: float = 0.0025
    stop_fraction: float = 0.5
    strain_limit: float = 0.01
    samples_to_peak: int = 200
    ramp_transits: float = 3.0
    elastic_rate_factor: float = 4.0

    def __post_init__(self):
        for name in ("transits_to_peak", "expected_peak_strain", "strain_limit"):
            require(getattr(self, name) > 0, name, getattr(self, name), "> 0")
        require(0 < self.stop_fraction < 1, "stop_fraction", self.stop_fraction, "in (0, 1)")
        require(self.end_friction >= 0, "end_friction", self.end_friction, ">= 0 or 'fixed'")
        require(self.ramp_transits >= 0, "ramp_transits", self.ramp_transits, ">= 0")
        require(self.elastic_rate_factor >= 1, "elastic_rate_factor",
                self.elastic_rate_factor, ">= 1")


def speed_factor(t: float, t_ramp: float, elastic_factor: float, t_first_break: float
                 ) -> float:
    """The platen speed at time t over the set speed: the start ramp (0 to 1 over
    t_ramp) times ``elastic_factor`` until the first break at t_first_break,
    which falls linearly to 1 over t_ramp after it."""
    ramp = min(1.0, t / t_ramp) if t_ramp > 0 else 1.0
    after = t - t_first_break
    if after <= 0:
        return ramp * elastic_factor
    fade = max(0.0, 1.0 - after / t_ramp) if t_ramp > 0 else 0.0
    return ramp * (1.0 + (elastic_factor - 1.0) * fade)


def p_wave_speed(sim: Simulation) -> float:
    """An estimate of the P-wave speed of the bonded assembly [m/s]: the median
    over bonds of the chain speed L0 sqrt(k_n / m) with m the mean mass of the
    pair. It depends on the material and grading, not on the specimen size."""
    b = sim.bonds
    if len(b) == 0:
        raise ValueError("the specimen has no bonds")
    kn = sim.bond_geom[:, kernels.GEOM_KN]
    m = 0.5 * (sim.mass[b.i] + sim.mass[b.j])
    return float(np.median(b.l0 * np.sqrt(kn / m)))


@dataclass
class Curve:
    """The measurements of a run, one row per sample."""

    step: list = field(default_factory=list)
    strain: list = field(default_factory=list)
    stress_mpa: list = field(default_factory=list)
    top_force_n: list = field(default_factory=list)
    bottom_force_n: list = field(default_factory=list)
    broken_bonds: list = field(default_factory=list)  # per family and mode
    kinetic_energy_j: list = field(default_factory=list)
    # the energy budget so far (Simulation.energy_budget, docs/model.md, Energy)
    platen_work_j: list = field(default_factory=list)
    elastic_energy_j: list = field(default_factory=list)
    damping_energy_j: list = field(default_factory=list)
    friction_energy_j: list = field(default_factory=list)
    bond_energy_j: list = field(default_factory=list)  # dissipated by softening and breaks
    energy_balance_error: list = field(default_factory=list)

    def record(self, sim: Simulation, strain: float, stress_mpa: float, top_n: float,
               bottom_n: float) -> dict[str, int]:
        """Append a sample: the measurements given, the broken bonds and the
        energy budget of ``sim`` now. Returns the broken-bond counts."""
        counts = sim.broken_count()
        budget = sim.energy_budget()
        self.step.append(sim.step_count)
        self.strain.append(strain)
        self.stress_mpa.append(stress_mpa)
        self.top_force_n.append(top_n)
        self.bottom_force_n.append(bottom_n)
        self.broken_bonds.append([counts[c] for c in BROKEN_COLUMNS])
        self.kinetic_energy_j.append(budget["kinetic_j"])
        self.platen_work_j.append(budget["platen_work_j"])
        self.elastic_energy_j.append(budget["elastic_j"])
        self.damping_energy_j.append(budget["damping_j"])
        self.friction_energy_j.append(budget["friction_j"])
        self.bond_energy_j.append(budget["bond_dissipation_j"])
        self.energy_balance_error.append(budget["balance_error"])
        return counts

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, dtype=np.int64 if k in ("step", "broken_bonds") else float)
                for k, v in vars(self).items()}


BROKEN_COLUMNS = tuple(f"{f}_{m}" for f in FAMILY_NAMES for m in ("tension", "shear"))


def peak_and_modulus(strain: np.ndarray, stress: np.ndarray) -> tuple[float, float, float]:
    """(peak stress, strain at the peak, chord modulus) of a stress-strain curve
    (stress in any unit; the modulus in stress units per unit strain). The chord
    modulus follows ASTM C469: from the point at a strain of 50e-6 to the point
    at 40 % of the peak stress, both interpolated on the ascending branch."""
    strain = np.asarray(strain, float)
    stress = np.asarray(stress, float)
    if strain.shape[0] < 2:
        raise ValueError("a curve needs at least two points")
    k = int(np.argmax(stress))
    peak, peak_strain = float(stress[k]), float(strain[k])
    up_e, up_s = strain[:k + 1], stress[:k + 1]
    if peak <= 0 or k == 0:
        return peak, peak_strain, math.nan
    s2 = 0.4 * peak
    j = int(np.argmax(up_s >= s2))  # first point at or above 40 %
    if j == 0:
        e2 = float(up_e[0])
    else:
        e2 = float(np.interp(s2, [up_s[j - 1], up_s[j]], [up_e[j - 1], up_e[j]]))
    e1 = 50e-6
    s1 = float(np.interp(e1, up_e, up_s))
    if e2 <= e1:
        return peak, peak_strain, math.nan
    return peak, peak_strain, (s2 - s1) / (e2 - e1)


POST_PEAK_FRACTION = 0.5  # the post-peak slope is the secant down to this share of the peak


def post_peak_slope(strain: np.ndarray, stress: np.ndarray,
                    fraction: float = POST_PEAK_FRACTION) -> float:
    """The softening branch's secant slope, from the peak to the first point after
    it where the stress has fallen to `fraction` of the peak (interpolated between
    the two samples around it), in stress units per unit strain: negative, and
    the steeper (more negative) the more brittle. NaN where the curve never falls
    that far (a run that stopped at its strain limit)."""
    strain = np.asarray(strain, float)
    stress = np.asarray(stress, float)
    if strain.shape[0] < 2:
        return math.nan
    k = int(np.argmax(stress))
    peak = float(stress[k])
    if not peak > 0:
        return math.nan
    target = fraction * peak
    below = np.nonzero(stress[k:] <= target)[0]
    if below.shape[0] == 0:
        return math.nan
    j = k + int(below[0])
    e = float(np.interp(target, [stress[j], stress[j - 1]], [strain[j], strain[j - 1]]))
    return (target - peak) / (e - float(strain[k]))


@dataclass
class CompressionResult:
    """A run's measurements: the curve (one row per sample), the break records,
    the summary attributes, and the particles at the end of the test (see
    `final_particles`; empty where not recorded)."""

    curve: dict[str, np.ndarray]
    breaks: dict[str, np.ndarray]
    attrs: dict
    particles: dict[str, np.ndarray] = field(default_factory=dict)


def nominal_diameter(packing: Packing, diameter: float | None) -> float:
    """The diameter a stress is taken over [m]: the nominal one when given, else
    the packing's own (twice the largest distance of a particle's surface from
    the axis)."""
    if diameter is not None:
        return float(diameter)
    rho = np.hypot(packing.x[:, 0], packing.x[:, 1])
    return 2.0 * float(np.max(rho + packing.radius))


def run_compression(packing: Packing, params: ModelParameters, loading: Loading,
                    threads: int | None = None, progress: bool = False,
                    diameter: float | None = None) -> CompressionResult:
    """Bond the packing, compress it to failure, return the curve and summary.
    The stress is the mean platen reaction over pi D^2 / 4, with D the nominal
    diameter when given, else the packing's own (twice the largest distance of a
    particle's surface from the axis)."""
    t0 = time.perf_counter()
    zb, zt = packing.bounds_z()
    height = zt - zb
    diameter = nominal_diameter(packing, diameter)
    area = math.pi * diameter ** 2 / 4.0
    bonds = create_bonds(packing.x, packing.radius, packing.phase, params.gamma)
    sim = Simulation(packing.x, packing.radius, packing.phase, bonds, params,
                     platens=Platens(zb, zt, speed=0.0, end_friction=loading.end_friction),
                     threads=threads)
    c_p = p_wave_speed(sim)
    t_peak = loading.transits_to_peak * height / c_p
    speed = 0.5 * loading.expected_peak_strain * height / t_peak
    # the platens reach their speed smoothly over the first transits, so that
    # the start sends no stress wave ringing through the specimen
    t_ramp = min(loading.ramp_transits * height / c_p, 0.25 * t_peak)
    steps_to_peak = t_peak / sim.dt
    interval = max(1, int(round(steps_to_peak / loading.samples_to_peak)))
    curve = Curve()
    peak = 0.0
    last_report = time.perf_counter()
    t_first_break = math.inf
    while True:
        t = sim.step_count * sim.dt + 0.5 * interval * sim.dt  # mid-interval
        sim.platen_speed = speed * speed_factor(t, t_ramp, loading.elastic_rate_factor,
                                                t_first_break)
        sim.run(interval)
        bottom, top = sim.platen_reactions
        strain = (height - sim.platen_gap) / height
        stress = 0.5 * (bottom + top) / area / 1e6
        counts = curve.record(sim, strain, stress, top, bottom)
        if math.isinf(t_first_break) and sum(counts.values()):
            t_first_break = sim.step_count * sim.dt
        peak = max(peak, stress)
        if progress and time.perf_counter() - last_report > 2.0:
            last_report = time.perf_counter()
            # a run usually ends near 1.6 times the expected peak strain
            elapsed = last_report - t0
            left = elapsed * max(0.0, 1.6 * loading.expected_peak_strain / max(strain, 1e-12) - 1)
            print(f"\r  step {sim.step_count}  strain {strain:.5f}  stress {stress:7.2f} MPa  "
                  f"broken {sum(counts.values())}  about {left:.0f} s left   ", end="",
                  file=sys.stderr, flush=True)
        # (not before a quarter of the expected peak strain: a stiff particle
        # touching a platen first can ring a spike that is not the peak)
        if peak > 0 and stress < loading.stop_fraction * peak and strain > curve.strain[
                int(np.argmax(curve.stress_mpa))] and (
                    strain >= 0.25 * loading.expected_peak_strain):
            stop = "post-peak"
            break
        if strain >= loading.strain_limit:
            stop = "strain limit"
            break
    if progress:
        print(file=sys.stderr)
    arrays = curve.arrays()
    f_c, eps_c, modulus = peak_and_modulus(arrays["strain"], arrays["stress_mpa"])
    k = int(np.argmax(arrays["stress_mpa"]))
    pre = slice(0, k + 1)
    mismatch = float(np.max(np.abs(arrays["top_force_n"][pre] - arrays["bottom_force_n"][pre]))
                     / (f_c * 1e6 * area)) if f_c > 0 else math.nan
    log = sim.break_log()
    attrs = {
        "peak_stress_mpa": f_c, "peak_strain": eps_c, "modulus_gpa": modulus / 1e3,
        "post_peak_slope_gpa": post_peak_slope(arrays["strain"], arrays["stress_mpa"]) / 1e3,
        "n_particles": sim.n, "n_bonds": len(sim.bonds), "steps": sim.step_count,
        "bond_compactions": sim.n_compactions, "wall_s": time.perf_counter() - t0,
        "dt_s": sim.dt, "diameter_mm": diameter * 1e3,
        "height_mm": height * 1e3, "p_wave_speed_m_s": c_p,
        "platen_speed_m_s": speed, "output_interval_steps": interval,
        "reaction_mismatch_before_peak": mismatch, "stop_reason": stop,
        **energy_attrs(sim.energy_budget()),
    }
    breaks = {"step": log.step, "position_m": log.position, "family": log.family,
              "mode": log.mode}
    return CompressionResult(arrays, breaks, attrs, final_particles(sim, log.bond))


def energy_attrs(budget: dict[str, float]) -> dict[str, float]:
    """The final energy budget as run-file attributes: energy_balance_error
    (|supplied - accounted| / supplied) and energy_<term>_j for every term."""
    out = {"energy_balance_error": budget["balance_error"]}
    out.update({f"energy_{k}": v for k, v in budget.items() if k.endswith("_j")})
    return out


def final_particles(sim: Simulation, broken: np.ndarray) -> dict[str, np.ndarray]:
    """The particles at the end of a test, for the crack pattern and the VTK
    export: x0_m and x_m (N, 3) positions at bond creation and now [m],
    radius_m (N,), phase (N,) int8, damage (N,) from `particle_damage`, and
    broken_bond_ends (K, 2) int64, the two particles of each broken bond in the
    order of the break records (``broken``: their bond indices)."""
    ends = np.stack([sim.bonds.i[broken], sim.bonds.j[broken]], axis=1).astype(np.int64)
    return {"x0_m": sim.x0.copy(), "x_m": sim.x.copy(), "radius_m": sim.radius.copy(),
            "phase": sim.phase.copy(), "damage": particle_damage(sim),
            "broken_bond_ends": ends.reshape(-1, 2)}


def particle_damage(sim: Simulation) -> np.ndarray:
    """(N,) the mean damage of each particle's bonds, in [0, 1]: a broken bond
    counts 1, an intact one its softening damage D = 1 - u0 (uf - kappa) /
    (kappa (uf - u0)) (docs/model.md, Bonds); 0 for a particle without bonds."""
    b = sim.bonds
    u0 = sim.bond_geom[:, kernels.GEOM_U0]
    uf = (1.0 + sim.family[b.family, kernels.FAM_SOFTENING_RATIO]) * u0
    kappa = sim.bond_kappa
    softening = (kappa > u0) & (uf > u0)
    d = np.zeros(len(b))
    k, a, f = kappa[softening], u0[softening], uf[softening]
    d[softening] = np.clip(1.0 - a * (f - k) / (k * (f - a)), 0.0, 1.0)
    d[sim.bond_state != kernels.BOND_INTACT] = 1.0
    total = np.bincount(b.i, d, minlength=sim.n) + np.bincount(b.j, d, minlength=sim.n)
    count = np.bincount(b.i, minlength=sim.n) + np.bincount(b.j, minlength=sim.n)
    return np.divide(total, count, out=np.zeros(sim.n), where=count > 0)
