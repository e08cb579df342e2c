"""The confined (triaxial) compression test of one cylinder: the lateral
surface held at a radial pressure P by a flexible membrane, then compressed
axially between the platens to failure, as in compression.

**The membrane** is a grid of small cells over the lateral surface between the
platens (`Membrane`, about one smallest particle radius square). Each cell
pushes the particle its inward ray meets first (`kernels.membrane_cells`) with
P times the cell's area at the radius where the ray meets it, along the ray,
towards the axis. The grid is laid again before every output interval, so the
membrane follows the surface as it bulges and the pressure stays P on the
surface as it is then; in between, each force is constant (its work is
counted in the energy budget, `Simulation.set_membrane`). A flexible membrane,
not a rigid cylindrical wall servoed on its radius, because a rigid wall would
hold the surface round and straight: it would forbid the barrelling and the
shear bands that decide the confined strength, and confine the specimen more
where it bulges most.

**The test.** P is applied first: the membrane pressure and the platens' axial
stress rise together from 0 to P over `CONFINE_TRANSITS` P-wave transits of
the specimen (the platens servoed on their reaction, so that the specimen is
under hydrostatic pressure), then are held for `HOLD_TRANSITS`. Then the
platens approach at the loading rate of compression while the membrane keeps
P. The strain counts from the confined state (a laboratory zeroes its gauges
there); the stress is the total axial stress sigma_1 (the mean platen reaction
over pi D^2 / 4), so the peak is f_cc of Richart's f_cc = f_c + k P. The
measured lateral stress of every sample (the membrane's radial force over its
area at that moment, `Membrane.lateral_stress`) is recorded beside it.
"""

from __future__ import annotations

import math

import numpy as np

from ..config.loading import Loading
from ..core import Simulation, kernels
from ..core.libm import cos_sin
from .compression import Compression
from .observers import Observer, Sample
from .protocol import Specimen, TestResult

#: P-wave transits over which the confining pressure rises to P
CONFINE_TRANSITS = 20.0
#: transits it is then held, the platens still servoed, before the axial loading
HOLD_TRANSITS = 10.0
#: the platens' servo closes an axial stress error in about this many transits
SERVO_TRANSITS = 4.0
#: membrane updates per transit during the confinement
UPDATES_PER_TRANSIT = 4.0
#: the triaxial test stops once the stress has fallen below this fraction of the
#: peak after it (a confined specimen softens slowly), or at TRIAXIAL_STRAIN_LIMIT
TRIAXIAL_STOP_FRACTION = 0.8
TRIAXIAL_STRAIN_LIMIT = 0.02


def triaxial_loading(confinement_mpa: float, **kw) -> Loading:
    """A Loading for the triaxial test at ``confinement_mpa``: its slower-softening
    stop rule (`TRIAXIAL_STOP_FRACTION`, `TRIAXIAL_STRAIN_LIMIT`) unless given."""
    kw.setdefault("stop_fraction", TRIAXIAL_STOP_FRACTION)
    kw.setdefault("strain_limit", TRIAXIAL_STRAIN_LIMIT)
    return Loading(confinement_mpa=confinement_mpa, **kw)


class Membrane:
    """The membrane's cells (see the module docstring) and the forces they put on
    the particles. ``cell`` [m] is the target edge of a cell; ``radius`` [m]
    the specimen's radius, which sets how many cells go round it."""

    def __init__(self, cell: float, radius: float, height: float):
        if not (cell > 0 and radius > 0 and height > 0):
            raise ValueError("a membrane needs a cell size, radius and height > 0")
        self.n_theta = max(8, int(round(2.0 * math.pi * radius / cell)))
        self.n_z = max(2, int(round(height / cell)))
        self.d_theta = 2.0 * math.pi / self.n_theta
        a = (np.arange(self.n_theta) + 0.5) * self.d_theta - math.pi
        # the inward direction of each cell's ray, cell a + n_theta b
        cos_a, sin_a = cos_sin(a)
        self.inward = np.tile(np.stack([-cos_a, -sin_a, np.zeros_like(a)], axis=1),
                              (self.n_z, 1))
        self.owner = np.zeros(0, dtype=np.int64)
        self.reach = np.zeros(0)
        self.inward_held = np.zeros((0, 3))
        self.n_owned = 0
        self.cell_force = np.zeros(0)
        self.x_owner = np.zeros((0, 3))
        self.dz = 0.0

    def update(self, sim: Simulation, pressure: float) -> None:
        """Lay the cells on the surface between the platens as it is now and push
        the particles with ``pressure`` [Pa] (`Simulation.set_membrane`)."""
        z_lo, z_hi = sim.platen_z_bottom, sim.platen_z_top
        self.dz = (z_hi - z_lo) / self.n_z
        owner, reach = kernels.membrane_cells(sim.x, sim.radius, self.n_theta, z_lo,
                                              self.dz, self.n_z)
        held = owner >= 0
        self.owner, self.reach = owner[held], reach[held]
        self.inward_held = self.inward[held]
        self.n_owned = int(held.sum())
        self.cell_force = pressure * self.reach * self.d_theta * self.dz
        self.x_owner = sim.x[self.owner]
        particles, row = np.unique(self.owner, return_inverse=True)
        force = np.zeros((particles.shape[0], 3))
        np.add.at(force, row, self.cell_force[:, None] * self.inward_held)
        sim.set_membrane(particles, force)

    def lateral_stress(self, sim: Simulation) -> float:
        """The mean radial stress the membrane puts on the specimen now [Pa]: its
        cells' forces over its area now (each owned cell's radius moved with its
        particle since `update`, the height with the platens; a cell whose ray
        met no particle pushes nothing but counts its share of the area)."""
        if not self.n_owned:
            return 0.0
        moved = np.sum((sim.x[self.owner] - self.x_owner) * -self.inward_held, axis=1)
        dz = sim.platen_gap / self.n_z
        owned_area = float(np.sum((self.reach + moved) * self.d_theta * dz))
        area = owned_area * self.n_theta * self.n_z / self.n_owned
        return float(self.cell_force.sum()) / area


class LateralStress(Observer):
    """Records the membrane's lateral stress with every sample
    (curve dataset ``lateral_stress_mpa``)."""

    def __init__(self, membrane: Membrane):
        self.membrane = membrane
        self.values: list[float] = []

    def observe(self, sim: Simulation, sample: Sample) -> None:
        self.values.append(self.membrane.lateral_stress(sim) / 1e6)

    def finish(self, sim: Simulation, result: TestResult) -> None:
        result.curve["lateral_stress_mpa"] = np.asarray(self.values, dtype=float)


class Triaxial(Compression):
    """Compression between the platens under a confining pressure
    ``loading.confinement_mpa`` (see the module docstring): `start` applies
    it and sets the gap the strain counts from (the confined state), `drive`
    keeps the membrane on the surface."""

    def __init__(self, loading: Loading, cell: float | None = None):
        super().__init__(loading)
        if not loading.confinement_mpa > 0:
            raise ValueError("the triaxial test needs a confinement_mpa > 0 (0 is the "
                             "uniaxial compression test)")
        self.pressure = loading.confinement_mpa * 1e6
        self.cell = cell
        self.membrane: Membrane | None = None
        self.lateral = None

    def observers(self) -> list[Observer]:
        return [self.lateral]

    def start(self, sim: Simulation, specimen: Specimen, c_p: float) -> None:
        cell = float(sim.radius.min()) if self.cell is None else self.cell
        self.membrane = Membrane(cell, 0.5 * specimen.diameter, specimen.height)
        self.lateral = LateralStress(self.membrane)
        transit = specimen.height / c_p
        interval = max(1, int(round(transit / UPDATES_PER_TRANSIT / sim.dt)))
        # the servo's gain from the bar modulus rho c_p^2 of the specimen: each
        # platen moves at (target - stress) H / (2 E tau)
        bulk_density = float(sim.mass.sum()) / (specimen.area * specimen.height)
        modulus = bulk_density * c_p * c_p
        gain = specimen.height / (2.0 * modulus * SERVO_TRANSITS * transit)
        # and never faster than compression's platens before the first break, so
        # that a platen cannot run into particles faster than the specimen answers
        loading = self.loading
        v_max = (loading.elastic_rate_factor * 0.5 * loading.expected_peak_strain
                 * specimen.height / (loading.transits_to_peak * transit))
        t_ramp, t_end = CONFINE_TRANSITS * transit, (CONFINE_TRANSITS + HOLD_TRANSITS) * transit
        t0 = sim.step_count * sim.dt
        t = 0.0
        while t < t_end:
            target = self.pressure * min(1.0, (t + 0.5 * interval * sim.dt) / t_ramp)
            self.membrane.update(sim, target)
            bottom, top = sim.platen_reactions
            axial = 0.5 * (bottom + top) / specimen.area
            sim.platen_speed = min(v_max, max(-v_max, gain * (target - axial)))
            sim.run(interval)
            t = sim.step_count * sim.dt - t0
        sim.platen_speed = 0.0
        self.membrane.update(sim, self.pressure)
        self.gap0 = sim.platen_gap  # the strain counts from the confined state
        bottom, top = sim.platen_reactions
        self.confined_axial = 0.5 * (bottom + top) / specimen.area
        self.confined_strain = (specimen.height - self.gap0) / specimen.height
        self.confinement_steps = sim.step_count

    def drive(self, sim: Simulation, speed: float) -> None:
        self.membrane.update(sim, self.pressure)
        super().drive(sim, speed)

    def attrs(self, sim: Simulation, curve: dict[str, np.ndarray],
              specimen: Specimen) -> dict:
        stress = curve["stress_mpa"]
        peak = int(np.argmax(stress))
        lateral = np.asarray(self.lateral.values[:peak + 1])
        p = self.pressure / 1e6
        return {**super().attrs(sim, curve, specimen), "test": "triaxial",
                "confinement_mpa": p,
                "lateral_stress_error_to_peak": float(np.max(np.abs(lateral - p)) / p),
                "confined_axial_stress_mpa": self.confined_axial / 1e6,
                "confined_platen_strain": self.confined_strain,
                "confinement_steps": self.confinement_steps,
                "membrane_cells": self.membrane.n_theta * self.membrane.n_z}
