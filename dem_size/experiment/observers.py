"""Observers of the test loop (HOOMD's writers): each sees every sample of a
test and may stop it; none touches the integrator.

An observer's `start` is called once the specimen is set up, `observe` after
every output interval with the `Sample` just taken (a non-empty string
returned stops the test and names why), and `finish` at the end with the
`TestResult` it may add to. A benchmark or a test plugs in its own observer
(``observers=`` of `run_test`) instead of patching the loop.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..core import Simulation
from ..core.params import FAMILY_NAMES

if TYPE_CHECKING:
    from .protocol import TestResult

BROKEN_COLUMNS = tuple(f"{f}_{m}" for f in FAMILY_NAMES for m in ("tension", "shear"))


@dataclass(frozen=True)
class Sample:
    """One measurement of a test: the strain (of the ends: the platen gap or the
    grips), the stress (mean of the two end reactions over the nominal area,
    positive in the test's sense) and the two reactions, with the broken bonds
    per `BROKEN_COLUMNS` name; and the gauges' strains (`experiment.gauges`) in
    the test's sense: the axial one on the gauge length and the lateral one at
    mid-height (an expansion is negative in compression)."""

    step: int
    strain: float
    stress_mpa: float
    top_force_n: float
    bottom_force_n: float
    broken: dict[str, int]
    gauge_strain: float = math.nan
    lateral_strain: float = math.nan


class Observer:
    """Does nothing; subclasses override what they need."""

    def start(self, sim: Simulation) -> None:
        pass

    def observe(self, sim: Simulation, sample: Sample) -> str | None:
        return None

    def finish(self, sim: Simulation, result: TestResult) -> None:
        pass


@dataclass
class Curve(Observer):
    """The measurements of a run, one row per sample: the sample, the volumetric
    strain gauge_strain + 2 lateral_strain (in the test's sense: a shrinking
    volume is positive in compression), and the energy budget so far
    (Simulation.energy_budget, docs/model.md, Energy)."""

    step: list = field(default_factory=list)
    strain: list = field(default_factory=list)
    gauge_strain: list = field(default_factory=list)
    lateral_strain: list = field(default_factory=list)
    volumetric_strain: list = field(default_factory=list)
    stress_mpa: list = field(default_factory=list)
    top_force_n: list = field(default_factory=list)
    bottom_force_n: list = field(default_factory=list)
    broken_bonds: list = field(default_factory=list)  # per family and mode
    kinetic_energy_j: list = field(default_factory=list)
    platen_work_j: list = field(default_factory=list)
    elastic_energy_j: list = field(default_factory=list)
    damping_energy_j: list = field(default_factory=list)
    friction_energy_j: list = field(default_factory=list)
    bond_energy_j: list = field(default_factory=list)  # dissipated by softening and breaks
    energy_balance_error: list = field(default_factory=list)

    # the budget's term behind each energy column
    ENERGY = {"kinetic_energy_j": "kinetic_j", "platen_work_j": "platen_work_j",
              "elastic_energy_j": "elastic_j", "damping_energy_j": "damping_j",
              "friction_energy_j": "friction_j", "bond_energy_j": "bond_dissipation_j",
              "energy_balance_error": "balance_error"}

    def observe(self, sim: Simulation, sample: Sample) -> None:
        for name in ("step", "strain", "gauge_strain", "lateral_strain", "stress_mpa",
                     "top_force_n", "bottom_force_n"):
            getattr(self, name).append(getattr(sample, name))
        self.volumetric_strain.append(sample.gauge_strain + 2.0 * sample.lateral_strain)
        self.broken_bonds.append([sample.broken[c] for c in BROKEN_COLUMNS])
        budget = sim.energy_budget()
        for name, term in self.ENERGY.items():
            getattr(self, name).append(budget[term])

    def finish(self, sim: Simulation, result: TestResult) -> None:
        result.curve = self.arrays()

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, dtype=np.int64 if k in ("step", "broken_bonds") else float)
                for k, v in vars(self).items()}


class PostPeakStop(Observer):
    """Stops the test once the stress has fallen below ``stop_fraction`` of the
    peak after it; not before ``min_strain`` (a stiff particle touching a platen
    first can ring a spike that is not the peak)."""

    def __init__(self, stop_fraction: float, min_strain: float):
        self.stop_fraction, self.min_strain = stop_fraction, min_strain
        self.peak, self.peak_strain = -math.inf, math.nan  # the first largest sample

    def observe(self, sim: Simulation, sample: Sample) -> str | None:
        if sample.stress_mpa > self.peak:
            self.peak, self.peak_strain = sample.stress_mpa, sample.strain
        if (self.peak > 0 and sample.stress_mpa < self.stop_fraction * self.peak
                and sample.strain > self.peak_strain and sample.strain >= self.min_strain):
            return "post-peak"
        return None


class StrainLimit(Observer):
    """Stops the test at a strain."""

    def __init__(self, strain_limit: float):
        self.strain_limit = strain_limit

    def observe(self, sim: Simulation, sample: Sample) -> str | None:
        return "strain limit" if sample.strain >= self.strain_limit else None


class Progress(Observer):
    """A progress line on stderr every ``every_s`` seconds, with the time left
    estimated from the strain (a run usually ends near 1.6 times the expected
    peak strain)."""

    def __init__(self, expected_peak_strain: float, t0: float | None = None,
                 every_s: float = 2.0):
        self.expected_peak_strain, self.every_s = expected_peak_strain, every_s
        self.t0 = self.last = time.perf_counter() if t0 is None else t0

    def start(self, sim: Simulation) -> None:
        self.last = time.perf_counter()

    def observe(self, sim: Simulation, sample: Sample) -> None:
        if time.perf_counter() - self.last <= self.every_s:
            return
        self.last = time.perf_counter()
        elapsed = self.last - self.t0
        left = elapsed * max(0.0, 1.6 * self.expected_peak_strain / max(sample.strain, 1e-12) - 1)
        print(f"\r  step {sample.step}  strain {sample.strain:.5f}  stress "
              f"{sample.stress_mpa:7.2f} MPa  broken {sum(sample.broken.values())}  about "
              f"{left:.0f} s left   ", end="", file=sys.stderr, flush=True)

    def finish(self, sim: Simulation, result: TestResult) -> None:
        print(file=sys.stderr)


class BreakRecords(Observer):
    """At the end: the break records (step, position, family, mode and bond
    index of every break, in order) and the particles (`final_particles`)."""

    def finish(self, sim: Simulation, result: TestResult) -> None:
        log = sim.break_log()
        result.breaks = {"step": log.step, "position_m": log.position, "family": log.family,
                         "mode": log.mode, "bond": log.bond}
        result.particles = final_particles(sim, log.bond)


def final_particles(sim: Simulation, broken: np.ndarray) -> dict[str, np.ndarray]:
    """The particles at the end of a test, for the crack pattern and the VTK
    export: x0_m and x_m (N, 3) positions at bond creation and now [m],
    radius_m (N,), phase (N,) int8, damage (N,) from `particle_damage`, and
    broken_bond_ends (K, 2) int64, the two particles of each broken bond in the
    order of the break records (``broken``: their bond indices), and
    bond_x0_m (M, 3) float32, the contact point of every bond at creation, in
    bond order (the break records' ``bond`` indexes it): what the damage map
    counts its cells' bonds from."""
    ends = np.stack([sim.bonds.i[broken], sim.bonds.j[broken]], axis=1).astype(np.int64)
    return {"x0_m": sim.x0.copy(), "x_m": sim.x.copy(), "radius_m": sim.radius.copy(),
            "phase": sim.phase.copy(), "damage": particle_damage(sim),
            "broken_bond_ends": ends.reshape(-1, 2), "bond_x0_m": bond_points(sim)}


def bond_points(sim: Simulation) -> np.ndarray:
    """(M, 3) float32 the contact point of every bond at creation [m]: on the
    line of centres, at r_i / (r_i + r_j) of the way from i to j (as the break
    records place theirs, `kernels.collect_breaks`)."""
    i, j = sim.bonds.i, sim.bonds.j
    rho = (sim.radius[i] / (sim.radius[i] + sim.radius[j]))[:, None]
    return (sim.x0[i] + rho * (sim.x0[j] - sim.x0[i])).astype(np.float32).reshape(-1, 3)


def particle_damage(sim: Simulation) -> np.ndarray:
    """(N,) the mean damage of each particle's bonds, in [0, 1]: a broken bond
    counts 1, an intact one its softening damage D = 1 - u0 (uf - kappa) /
    (kappa (uf - u0)) (docs/model.md, Bonds); 0 for a particle without bonds."""
    b = sim.bonds
    d = sim.bond_damage()
    total = np.bincount(b.i, d, minlength=sim.n) + np.bincount(b.j, d, minlength=sim.n)
    count = np.bincount(b.i, minlength=sim.n) + np.bincount(b.j, minlength=sim.n)
    return np.divide(total, count, out=np.zeros(sim.n), where=count > 0)
