"""The uniaxial compression test of one cylinder (MODEL.md sections 5-7).

The packing is bonded (Eq. 1), the platens approach at a rate set in P-wave
transits of the specimen up to the expected peak, and the test runs until the
stress has fallen below a fraction of the peak after it, or a strain limit.
This module is the test's drive (the platens' speed) and measurements (the
platen gap and reactions, the chord modulus); the loop, the observers and the
stop rules are the protocol's (`dem_size.experiment.protocol`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..core import Platens, Simulation
from ..core.params import ModelParameters, require
from ..specimen.packing import Packing
from .measure import peak_and_modulus, post_peak_slope
from .observers import Observer
from .protocol import LoadingTest, Specimen, TestResult, run_test, speed_factor

# the names callers import from here
__all__ = ["Compression", "Loading", "peak_and_modulus", "post_peak_slope", "run_compression",
           "speed_factor"]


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


class Compression(LoadingTest):
    """Compression between two platens: they approach each other, each at the
    set speed; the strain is the change of their gap over the height, the
    reactions are the platens' (compression positive)."""

    def __init__(self, loading: Loading):
        super().__init__(loading)
        self.elastic_rate_factor = loading.elastic_rate_factor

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
        _, _, modulus = peak_and_modulus(curve["strain"], curve["stress_mpa"])
        return {"modulus_gpa": modulus / 1e3, "bond_compactions": sim.n_compactions}


def run_compression(packing: Packing, params: ModelParameters, loading: Loading,
                    threads: int | None = None, progress: bool = False,
                    diameter: float | None = None, observers: Sequence[Observer] = (),
                    simulation: Callable[..., Simulation] = Simulation) -> TestResult:
    """Bond the packing, compress it to failure, return the curve and summary.
    The stress is the mean platen reaction over pi D^2 / 4, with D the nominal
    diameter when given, else the packing's own (twice the largest distance of a
    particle's surface from the axis). ``observers`` and ``simulation``: see
    `run_test`."""
    return run_test(Compression(loading), packing, params, threads, diameter, progress,
                    observers, simulation)
