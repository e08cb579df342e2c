"""The test protocol: one loop for every test of a bonded cylinder (MODEL.md
sections 5-7).

A test (a `LoadingTest`: compression, tension) says how it drives the ends of
the specimen and what it measures; `run_test` does the rest, for every test
alike::

    bond the packing, make the Simulation, let the test set up its ends,
        fix the strain gauges (`experiment.gauges`) on the particles as they are
    repeat every output interval:
        drive the ends at the set speed times the rate schedule (`speed_factor`)
        sim.run(interval)
        measure (strain, the two end reactions, the gauges) -> a Sample for
            every observer
        stop when an observer says so (the post-peak stop, the strain limit)
    the summary attributes: the common ones and the test's own

The loading rate is set in P-wave transits of the specimen up to an expected
peak strain, so that the same number gives the same quasi-static quality for
every size. Curve sampling, progress, the break log and the stop rules are
observers (`dem_size.experiment.observers`); ``simulation=`` takes the
Simulation class (or any factory with its signature) for benchmarks that swap
it. Nothing here writes files (see `dem_size.store`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..core import Platens, Simulation, create_bonds
from ..core.bonds import strength_factors, surface_factors
from ..config.loading import ADAPTIVE_RATE, FIXED_RATE
from ..core.params import ModelParameters
from ..specimen.packing import Packing
from .gauges import Gauges
from .measure import first_peak, peak_and_modulus, post_peak_slope, reaction_mismatch
from .observers import (BreakRecords, Curve, Observer, PostPeakStop, Progress, Sample,
                        StrainLimit)


@dataclass
class TestResult:
    """What every test returns: the curve (one row per sample), the break
    records, the summary attributes, and the particles at the end of the test
    (see `observers.final_particles`; empty where not recorded)."""

    __test__ = False  # not a pytest test class

    curve: dict[str, np.ndarray]
    breaks: dict[str, np.ndarray]
    attrs: dict
    particles: dict[str, np.ndarray] = field(default_factory=dict)


#: the phases of a test that `PhaseClock` times: making the bonds and the
#: Simulation (and the gauges, the observers), the steps (the settling of held
#: ends included), the samples (measurements, observers, the summary)
PHASES = ("bonding", "loading", "sampling")


class PhaseClock:
    """Seconds spent per phase (`PHASES`): `lap` books the time since the last
    mark to a phase; one time.perf_counter per call, taken per output interval,
    not per step."""

    def __init__(self):
        self.seconds = dict.fromkeys(PHASES, 0.0)
        self.last = time.perf_counter()

    def lap(self, phase: str) -> None:
        now = time.perf_counter()
        self.seconds[phase] += now - self.last
        self.last = now

    def attrs(self) -> dict[str, float]:
        """The run-file attributes: time_<phase>_s."""
        return {f"time_{k}_s": v for k, v in self.seconds.items()}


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


class AdaptiveRate:
    """The adaptive loading rate (``Loading.rate`` 'adaptive'): the platens move
    at ``factor`` times the set speed, and after every output interval the
    factor follows the specimen's unbalanced-force ratio r
    (`Simulation.unbalanced_force_ratio`) against the tolerance:
    factor *= sqrt(tolerance / r), the change held within [LOWER, RAISE] per
    interval (RAISE where r is 0) and the factor within [floor, cap]. It
    starts at the cap: the elastic speed of the fixed rate
    (``elastic_rate_factor`` times the set speed), which it never exceeds, and
    holds it while the start ramp is on (the ratio of a scene whose forces are
    still growing from 0 says nothing of its rate).
    The interval shrinks as the factor grows (`steps`), so that a sample
    falls every fixed platen displacement, as at the set rate, and the rate
    is checked as often where it is fast. The rule reads only the state of
    the simulation: the same inputs give the same rates."""

    #: the most the factor falls and rises in one interval
    LOWER = 0.5
    RAISE = 1.25

    def __init__(self, tolerance: float, floor: float, cap: float):
        if not (0 < tolerance and 0 < floor <= cap):
            raise ValueError(f"adaptive rate: tolerance {tolerance!r} must be > 0 and the "
                             f"floor {floor!r} in (0, cap {cap!r}]")
        self.tolerance, self.floor, self.cap = float(tolerance), float(floor), float(cap)
        self.factor = self.cap
        self.ratios: list[float] = []
        self.factors: list[float] = []

    def steps(self, interval: int) -> int:
        """The steps of the coming interval: the set rate's over the factor."""
        return max(1, int(round(interval / self.factor)))

    def update(self, ratio: float, hold: bool = False) -> float:
        """The factor after an interval that ended at unbalanced-force ratio
        ``ratio`` (recorded with the factor the interval ran at); unchanged
        where ``hold``."""
        self.ratios.append(ratio)
        self.factors.append(self.factor)
        if hold:
            return self.factor
        change = (self.RAISE if ratio <= 0.0 else
                  min(self.RAISE, max(self.LOWER, math.sqrt(self.tolerance / ratio))))
        self.factor = min(self.cap, max(self.floor, self.factor * change))
        return self.factor

    def curve(self) -> dict[str, np.ndarray]:
        """The curve columns it adds: the ratio at each sample and the rate
        factor of the interval before it."""
        return {"unbalanced_force_ratio": np.asarray(self.ratios, dtype=float),
                "rate_factor": np.asarray(self.factors, dtype=float)}


def p_wave_speed(sim: Simulation) -> float:
    """An estimate of the P-wave speed of the bonded assembly [m/s]: the median
    over bonds of the chain speed L0 sqrt(k_n / m) with m the mean mass of the
    pair. It depends on the material and grading, not on the specimen size."""
    b = sim.bonds
    if len(b) == 0:
        raise ValueError("the specimen has no bonds")
    kn = sim.bond_normal_stiffness
    m = 0.5 * (sim.mass[b.i] + sim.mass[b.j])
    return float(np.median(b.l0 * np.sqrt(kn / m)))


def nominal_diameter(packing: Packing, diameter: float | None) -> float:
    """The diameter a stress is taken over [m]: the nominal one when given, else
    the packing's own (twice the largest distance of a particle's surface from
    the axis)."""
    if diameter is not None:
        return float(diameter)
    rho = np.hypot(packing.x[:, 0], packing.x[:, 1])
    return 2.0 * float(np.max(rho + packing.radius))


def energy_attrs(budget: dict[str, float]) -> dict[str, float]:
    """The final energy budget as run-file attributes: energy_balance_error
    (|supplied - accounted| / supplied) and energy_<term>_j for every term."""
    out = {"energy_balance_error": budget["balance_error"]}
    out.update({f"energy_{k}": v for k, v in budget.items() if k.endswith("_j")})
    return out


@dataclass(frozen=True)
class Specimen:
    """The cylinder under test: its end planes, height and nominal diameter [m]
    and the area a stress is taken over [m^2]."""

    z_bottom: float
    z_top: float
    diameter: float

    @property
    def height(self) -> float:
        return self.z_top - self.z_bottom

    @property
    def area(self) -> float:
        return math.pi * self.diameter ** 2 / 4.0


class LoadingTest:
    """How a test drives the ends of the specimen and what it measures; the
    protocol (`run_test`) does the rest. ``loading`` is the test's `Loading`."""

    #: the end speed over the set speed until the first break (the response is
    #: elastic up to there); 1 = the set rate throughout
    elastic_rate_factor = 1.0
    #: the sign that makes an extension the test's strain: -1 where shortening
    #: is positive (compression), +1 where lengthening is (tension)
    strain_sign = 1.0

    def __init__(self, loading):
        self.loading = loading

    def platens(self, specimen: Specimen) -> Platens | None:
        """The platens of the scene (None: the Simulation's default, far away)."""
        return None

    def observers(self) -> Sequence[Observer]:
        """The test's own observers (after `start`), after the protocol's."""
        return ()

    def start(self, sim: Simulation, specimen: Specimen, c_p: float) -> None:
        """Set up the ends once the scene is made (grips, settling, tare)."""

    def drive(self, sim: Simulation, speed: float) -> None:
        """Move each end at ``speed`` [m/s] for the coming interval."""
        raise NotImplementedError

    def measure(self, sim: Simulation, specimen: Specimen) -> tuple[float, float, float]:
        """(strain, top reaction, bottom reaction [N]) now, positive in the
        test's sense."""
        raise NotImplementedError

    def attrs(self, sim: Simulation, curve: dict[str, np.ndarray],
              specimen: Specimen) -> dict:
        """The test's own summary attributes (its modulus at least)."""
        raise NotImplementedError


class HeldEnds:
    """Ends held by rigid layers instead of platens (a mixin before a
    `LoadingTest`): the particles within ``depth`` [m] of each end face move
    rigidly along z at the set speed, apart where `strain_sign` is +1 (the
    tension test's glued grips) and together where it is -1 (the caps of a
    cored specimen). They are still while the specimen settles against them,
    then the reactions are tared, as a testing machine zeroes its load cell
    (the packing's aggregate-aggregate overlaps, which no bond holds, press on
    them). Strain: the change of the layers' separation over H."""

    def __init__(self, loading, packing: Packing, depth: float | None, what: str):
        super().__init__(loading)
        zb, zt = packing.bounds_z()
        self.depth = float(np.mean(packing.radius)) if depth is None else float(depth)
        z, r = packing.x[:, 2], packing.radius
        self.bottom = z - r < zb + self.depth
        self.top = (z + r > zt - self.depth) & ~self.bottom
        if not self.bottom.any() or not self.top.any() or (self.bottom | self.top).all():
            raise ValueError(f"the {what} of {self.depth:.3g} m leave no particle between "
                             "them, or hold none: the specimen is too short for its particles")

    def platens(self, specimen: Specimen) -> Platens | None:
        return None  # the held layers load the specimen

    def start(self, sim: Simulation, specimen: Specimen, c_p: float) -> None:
        sim.hold(self.bottom, (0.0, 0.0, 0.0))
        sim.hold(self.top, (0.0, 0.0, 0.0))
        sim.run(max(1, int(round(self.loading.ramp_transits * specimen.height / c_p / sim.dt))))
        s = self.strain_sign
        self.tare = 0.5 * (-s * float(sim.force[self.top, 2].sum())
                           + s * float(sim.force[self.bottom, 2].sum()))
        self.z_top0 = float(sim.x[self.top, 2][0])
        self.z_bottom0 = float(sim.x[self.bottom, 2][0])

    def drive(self, sim: Simulation, speed: float) -> None:
        sim.hold(self.bottom, (0.0, 0.0, -self.strain_sign * speed))
        sim.hold(self.top, (0.0, 0.0, self.strain_sign * speed))

    def measure(self, sim: Simulation, specimen: Specimen) -> tuple[float, float, float]:
        s = self.strain_sign
        extension = ((float(sim.x[self.top, 2][0]) - self.z_top0)
                     - (float(sim.x[self.bottom, 2][0]) - self.z_bottom0))
        # the specimen pulls (tension) or pushes (compression) each layer back
        f_top = -s * float(sim.force[self.top, 2].sum()) - self.tare
        f_bottom = s * float(sim.force[self.bottom, 2].sum()) - self.tare
        return s * extension / specimen.height, f_top, f_bottom


@dataclass(frozen=True)
class Schedule:
    """The loading rate of a test, set in P-wave transits (see the module
    docstring): the end speed [m/s] (each end moves half the expected peak
    strain's displacement in ``transits_to_peak`` transits), the start ramp [s]
    and the output interval [steps]."""

    p_wave_speed: float
    speed: float
    t_ramp: float
    interval: int

    @classmethod
    def of(cls, loading, sim: Simulation, height: float) -> Schedule:
        c_p = p_wave_speed(sim)
        t_peak = loading.transits_to_peak * height / c_p
        speed = 0.5 * loading.expected_peak_strain * height / t_peak  # each end moves half
        # the ends reach their speed smoothly over the first transits, so that
        # the start sends no stress wave ringing through the specimen
        t_ramp = min(loading.ramp_transits * height / c_p, 0.25 * t_peak)
        return cls(c_p, speed, t_ramp,
                   max(1, int(round(t_peak / sim.dt / loading.samples_to_peak))))


def mantle_depth(x: np.ndarray, diameter: float) -> np.ndarray:
    """(N,) the depth of each centre below the mantle of a cylinder of
    ``diameter`` [m] about the z axis [m]."""
    return 0.5 * diameter - np.hypot(x[:, 0], x[:, 1])


def specimen_bonds(packing: Packing, params: ModelParameters, specimen: Specimen,
                   seed: int = 0):
    """The bonds of a specimen (Eq. 1), with their strength factors
    (`bonds.strength_factors`, drawn from ``seed`` when a family scatters) and,
    where params.surface_compensation is on, the stiffness factors of the
    spheres its mantle deprives of neighbours (`bonds.surface_factors`; the end
    faces are left as they are: the platens load them in series, and the H/D
    factors are those of their layer)."""
    bonds = create_bonds(packing.x, packing.radius, packing.phase, params.gamma)
    bonds.strength = strength_factors(
        bonds.family, tuple(f.strength_weibull_modulus for f in params.families), seed,
        points=(0.5 * (packing.x[bonds.i] + packing.x[bonds.j])
                if params.strength_correlation_length > 0 else None),
        correlation_length=params.strength_correlation_length)
    if params.surface_compensation:
        bonds.stiffness = surface_factors(bonds, packing.radius, packing.phase,
                                          mantle_depth(packing.x, specimen.diameter),
                                          params.gamma)
    return bonds


def run_test(test: LoadingTest, packing: Packing, params: ModelParameters,
             threads: int | None = None, diameter: float | None = None,
             progress: bool = False, observers: Sequence[Observer] = (),
             simulation: Callable[..., Simulation] = Simulation,
             seed: int = 0) -> TestResult:
    """Bond the packing and run ``test`` on it to failure; returns the curve,
    break records and summary. The stress is the mean of the two end reactions
    over pi D^2 / 4, with D the nominal diameter when given, else the packing's
    own. ``observers`` see every sample after the protocol's own (curve, stop
    rules, break records; progress when asked); ``simulation`` makes the
    Simulation (a subclass, for a benchmark that swaps part of it); ``seed``
    (the packing's) draws the bonds' strength factors when a family's
    strength_weibull_modulus is not 0 (`bonds.strength_factors`; correlated
    over the bonds' midpoints when params.strength_correlation_length > 0)."""
    t0 = time.perf_counter()
    clock = PhaseClock()
    loading = test.loading
    zb, zt = packing.bounds_z()
    specimen = Specimen(zb, zt, nominal_diameter(packing, diameter))
    bonds = specimen_bonds(packing, params, specimen, seed)
    sim = simulation(packing.x, packing.radius, packing.phase, bonds, params,
                     platens=test.platens(specimen), threads=threads)
    rate = Schedule.of(loading, sim, specimen.height)
    clock.lap("bonding")
    test.start(sim, specimen, rate.p_wave_speed)
    clock.lap("loading")
    gauges = Gauges.place(sim.x, sim.radius, zb, zt, loading.gauge_length_ratio)
    watch = [Curve(), PostPeakStop(loading.stop_fraction, 0.25 * loading.expected_peak_strain),
             StrainLimit(loading.strain_limit), BreakRecords(), *test.observers(), *observers]
    if progress:
        watch.append(Progress(loading.expected_peak_strain, t0))
    for obs in watch:
        obs.start(sim)
    clock.lap("bonding")
    step0 = sim.step_count
    t_first_break = math.inf
    adaptive = (AdaptiveRate(params.unbalanced_force_tolerance, loading.min_rate_factor,
                             max(1.0, test.elastic_rate_factor))
                if getattr(loading, "rate", FIXED_RATE) == ADAPTIVE_RATE else None)
    stop = None
    while stop is None:
        if adaptive is None:
            t = (sim.step_count - step0) * sim.dt + 0.5 * rate.interval * sim.dt  # mid-interval
            test.drive(sim, rate.speed * speed_factor(t, rate.t_ramp, test.elastic_rate_factor,
                                                      t_first_break))
            sim.run(rate.interval)
        else:
            steps = adaptive.steps(rate.interval)
            t = (sim.step_count - step0) * sim.dt + 0.5 * steps * sim.dt
            ramp = min(1.0, t / rate.t_ramp) if rate.t_ramp > 0 else 1.0
            ramping = ramp < 1.0
            test.drive(sim, rate.speed * ramp * adaptive.factor)
            sim.run(steps)
        clock.lap("loading")
        strain, top, bottom = test.measure(sim, specimen)
        broken = sim.broken_count()
        sample = Sample(sim.step_count, strain, 0.5 * (bottom + top) / specimen.area / 1e6,
                        top, bottom, broken,
                        gauge_strain=test.strain_sign * gauges.axial_extension(sim.x),
                        lateral_strain=test.strain_sign * gauges.lateral_extension(sim.x))
        if math.isinf(t_first_break) and sum(broken.values()):
            t_first_break = (sim.step_count - step0) * sim.dt
        reasons = [obs.observe(sim, sample) for obs in watch]
        stop = next((r for r in reasons if r), None)
        if adaptive is not None:
            adaptive.update(sim.unbalanced_force_ratio(), hold=ramping)
        clock.lap("sampling")
    result = TestResult({}, {}, {})
    for obs in watch:
        obs.finish(sim, result)
    if adaptive is not None:
        result.curve.update(adaptive.curve())
    result.attrs = {**summary(sim, result.curve, specimen, rate), **gauge_attrs(gauges),
                    "stop_reason": stop,
                    **test.attrs(sim, result.curve, specimen),
                    "wall_s": time.perf_counter() - t0, **energy_attrs(sim.energy_budget())}
    clock.lap("sampling")
    result.attrs.update(clock.attrs())
    if adaptive is not None:
        result.attrs.update({"loading_rate": ADAPTIVE_RATE,
                             "unbalanced_force_tolerance": adaptive.tolerance,
                             "min_rate_factor": adaptive.floor,
                             "max_rate_factor": adaptive.cap})
    return result


def summary(sim: Simulation, curve: dict[str, np.ndarray], specimen: Specimen,
            rate: Schedule) -> dict:
    """The summary attributes every test has (a test adds its modulus and its own)."""
    strain, stress = curve["strain"], curve["stress_mpa"]
    peak, peak_strain, _ = peak_and_modulus(strain, stress)
    return {
        "peak_stress_mpa": peak, "peak_strain": peak_strain,
        "peak_gauge_strain": float(curve["gauge_strain"][first_peak(stress)[0]]),
        "post_peak_slope_gpa": post_peak_slope(strain, stress) / 1e3,
        "n_particles": sim.n, "n_bonds": len(sim.bonds), "steps": sim.step_count,
        "dt_s": sim.dt, "diameter_mm": specimen.diameter * 1e3,
        "height_mm": specimen.height * 1e3, "p_wave_speed_m_s": rate.p_wave_speed,
        "platen_speed_m_s": rate.speed, "output_interval_steps": rate.interval,
        "reaction_mismatch_before_peak": reaction_mismatch(
            curve["top_force_n"], curve["bottom_force_n"], stress, specimen.area)}


def gauge_attrs(gauges: Gauges) -> dict:
    """Where the gauges sit: the gauge length, the radius of the lateral gauge
    [mm] and the particles each reads."""
    return {"gauge_length_mm": gauges.length * 1e3,
            "lateral_gauge_radius_mm": gauges.radius0 * 1e3,
            "gauge_particles": min(len(gauges.bottom), len(gauges.top)),
            "lateral_gauge_particles": len(gauges.lateral)}
