"""The uniaxial compression test of one cylinder (MODEL.md sections 5-7).

The packing is bonded (Eq. 1), the platens approach at a rate set in P-wave
transits of the specimen up to the expected peak, and the test runs until the
stress has fallen below a fraction of the peak after it, or a strain limit.
This module is the test's drive (the platens' speed) and measurements (the
platen gap and reactions, the chord modulus); the loop, the observers and the
stop rules are the protocol's (`dem_size.experiment.protocol`).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..core import Platens, Simulation
from ..config.loading import Loading
from ..core.params import ModelParameters
from ..specimen.packing import Packing
from .measure import peak_and_modulus, post_peak_slope, seated_strain
from .observers import Observer
from .protocol import LoadingTest, Specimen, TestResult, run_test, speed_factor

#: the seating load of a cored specimen's rough sawn ends [MPa]: its strain
#: (and so its modulus and peak strain) is counted from the platen gap at
#: which the mean stress first reaches it (docs/model.md, "Cored specimens")
SEATING_STRESS_MPA = 0.5

# the names callers import from here
__all__ = ["Compression", "Loading", "peak_and_modulus", "post_peak_slope", "run_compression",
           "speed_factor"]


class Compression(LoadingTest):
    """Compression between two platens: they approach each other, each at the
    set speed; the strain is the change of their gap over the height, the
    reactions are the platens' (compression positive). With a seating stress
    [MPa] > 0 the modulus and the peak strain are taken on the strain counted
    from the seating load (`seated_strain`); the curve keeps the platen strain."""

    def __init__(self, loading: Loading, seating_stress_mpa: float = 0.0):
        super().__init__(loading)
        self.elastic_rate_factor = loading.elastic_rate_factor
        self.seating_stress_mpa = seating_stress_mpa

    def platens(self, specimen: Specimen) -> Platens:
        return Platens(specimen.z_bottom, specimen.z_top, speed=0.0,
                       end_friction=self.loading.end_friction)

    def drive(self, sim: Simulation, speed: float) -> None:
        sim.platen_speed = speed

    def measure(self, sim: Simulation, specimen: Specimen) -> tuple[float, float, float]:
        bottom, top = sim.platen_reactions
        return (specimen.height - sim.platen_gap) / specimen.height, top, bottom

    def attrs(self, sim: Simulation, curve: dict[str, np.ndarray],
              specimen: Specimen) -> dict:
        strain, stress = curve["strain"], curve["stress_mpa"]
        seating = {}
        if self.seating_stress_mpa > 0:
            _, _, unseated = peak_and_modulus(strain, stress)
            strain, e_s = seated_strain(strain, stress, self.seating_stress_mpa)
            seating = {"seating_stress_mpa": self.seating_stress_mpa, "seating_strain": e_s,
                       "unseated_modulus_gpa": unseated / 1e3,
                       "peak_strain": peak_and_modulus(strain, stress)[1]}
        _, _, modulus = peak_and_modulus(strain, stress)
        return {"modulus_gpa": modulus / 1e3, "bond_compactions": sim.n_compactions, **seating}


def run_compression(packing: Packing, params: ModelParameters, loading: Loading,
                    threads: int | None = None, progress: bool = False,
                    diameter: float | None = None, observers: Sequence[Observer] = (),
                    simulation: Callable[..., Simulation] = Simulation,
                    seating_stress_mpa: float = 0.0) -> TestResult:
    """Bond the packing, compress it to failure, return the curve and summary.
    The stress is the mean platen reaction over pi D^2 / 4, with D the nominal
    diameter when given, else the packing's own (twice the largest distance of a
    particle's surface from the axis). ``observers`` and ``simulation``: see
    `run_test`; ``seating_stress_mpa``: see `Compression`."""
    return run_test(Compression(loading, seating_stress_mpa), packing, params, threads, diameter,
                    progress, observers, simulation)
