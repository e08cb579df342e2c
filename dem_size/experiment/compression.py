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
from .measure import astm_chord, dilation_onset, peak_and_modulus, post_peak_slope
from .observers import Observer
from .protocol import HeldEnds, LoadingTest, Specimen, TestResult, run_test, speed_factor

# the names callers import from here
__all__ = ["Compression", "Loading", "peak_and_modulus", "post_peak_slope", "run_compression",
           "speed_factor"]


class Compression(LoadingTest):
    """Compression between two platens: they approach each other, each at the
    set speed; the strain is the change of their gap over the height, the
    reactions are the platens' (compression positive). The modulus and
    Poisson's ratio are ASTM C469 chords on the gauge strain (the platen
    strain's chord modulus is kept as platen_modulus_gpa)."""

    strain_sign = -1.0  # shortening positive

    def __init__(self, loading: Loading):
        super().__init__(loading)
        self.elastic_rate_factor = loading.elastic_rate_factor
        #: the platen gap the strain counts from [m]; None: the specimen's height
        self.gap0: float | None = None

    def platens(self, specimen: Specimen) -> Platens:
        return Platens(specimen.z_bottom, specimen.z_top, speed=0.0,
                       end_friction=self.loading.end_friction)

    def drive(self, sim: Simulation, speed: float) -> None:
        sim.platen_speed = speed

    def measure(self, sim: Simulation, specimen: Specimen) -> tuple[float, float, float]:
        bottom, top = sim.platen_reactions
        gap0 = specimen.height if self.gap0 is None else self.gap0
        return (gap0 - sim.platen_gap) / specimen.height, top, bottom

    def attrs(self, sim: Simulation, curve: dict[str, np.ndarray],
              specimen: Specimen) -> dict:
        stress = curve["stress_mpa"]
        _, _, platen_modulus = peak_and_modulus(curve["strain"], stress)
        modulus, poisson = astm_chord(curve["gauge_strain"], stress, curve["lateral_strain"])
        onset, _ = dilation_onset(curve["volumetric_strain"], stress)
        return {"modulus_gpa": modulus / 1e3, "platen_modulus_gpa": platen_modulus / 1e3,
                "poisson_ratio": poisson, "dilation_onset_stress_mpa": onset,
                "modulus_definition": "ASTM C469 chord on the gauge strain",
                "bond_compactions": sim.n_compactions, "bond_drops": sim.n_bond_drops,
                "bond_handovers": sim.n_handovers}


class CappedCompression(HeldEnds, Compression):
    """Compression of a capped specimen (a cored one's sawn ends, ASTM C617): a
    thin rigid cap, bonded to each end, is the particles whose surfaces reach
    within ``cap_depth`` [m] of the end face (default the mean particle radius,
    about one layer); each cap moves rigidly at the set speed towards the other
    and does not rotate (`Simulation.hold`), so the ends are held as by
    'fixed' platens whatever the end friction. Strain: the change of the cap
    separation over H; the reactions: the forces on the caps, tared after the
    specimen has settled in the still caps (as in `tension.Tension`)."""

    def __init__(self, loading: Loading, packing: Packing, cap_depth: float | None = None):
        super().__init__(loading, packing, cap_depth, "caps")

    def attrs(self, sim: Simulation, curve: dict[str, np.ndarray],
              specimen: Specimen) -> dict:
        return {**super().attrs(sim, curve, specimen), "capped": 1,
                "n_capped": int(self.bottom.sum() + self.top.sum()), "cap_depth_m": self.depth,
                "tare_stress_mpa": self.tare / specimen.area / 1e6}


def run_compression(packing: Packing, params: ModelParameters, loading: Loading,
                    threads: int | None = None, progress: bool = False,
                    diameter: float | None = None, observers: Sequence[Observer] = (),
                    simulation: Callable[..., Simulation] = Simulation,
                    capped: bool = False, seed: int = 0) -> TestResult:
    """Bond the packing, compress it to failure, return the curve and summary.
    The stress is the mean platen reaction over pi D^2 / 4, with D the nominal
    diameter when given, else the packing's own (twice the largest distance of a
    particle's surface from the axis). ``observers``, ``simulation`` and
    ``seed``: see `run_test`; ``capped``: the ends are capped
    (`CappedCompression`) instead of meeting the platens. A loading with a
    confinement_mpa > 0 runs the triaxial test (`triaxial.Triaxial`)."""
    if loading.confinement_mpa > 0:
        from .triaxial import Triaxial

        if capped:
            raise ValueError("the triaxial test loads the ends by the platens; a capped "
                             "(cored) specimen cannot take it yet: use a cast one")
        test = Triaxial(loading)
    else:
        test = CappedCompression(loading, packing) if capped else Compression(loading)
    return run_test(test, packing, params, threads, diameter, progress, observers, simulation,
                    seed)
