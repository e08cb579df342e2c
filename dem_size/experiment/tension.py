"""The direct tension test: the particles at the two ends of a cylinder are held
by the platens (glued grips) and pulled apart under displacement control.

The grips are the particles within `grip_depth` of each end face; they move
rigidly with their platen and do not rotate (`Simulation.hold`), and the
reaction of each platen is the sum of the forces on its grip, tared after the
specimen has settled in the still grips (the packing is slightly pre-stressed
by overlaps that no bond holds). Stress = mean of
the two reactions / (pi D^2 / 4), tension positive; strain = change of the grip
separation / H. As in compression, the loading rate is set in P-wave transits
up to an expected peak strain, with a smooth start, and the run ends once the
stress has fallen below ``stop_fraction`` of the peak.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from ..config.loading import Loading
from ..core import Simulation
from ..core.params import ModelParameters
from ..specimen.packing import Packing
from .measure import secant_modulus
from .observers import Observer
from .protocol import HeldEnds, LoadingTest, Specimen, TestResult, run_test

__all__ = ["TENSION_EXPECTED_PEAK_STRAIN", "Tension", "run_tension", "secant_modulus",
           "tension_loading"]

# concrete fails in tension at about f_t / E ~ 1e-4
TENSION_EXPECTED_PEAK_STRAIN = 1.5e-4


def tension_loading(**kw) -> Loading:
    """A Loading for the tension test (its expected peak strain, no platen
    friction: the grips hold the ends)."""
    kw.setdefault("expected_peak_strain", TENSION_EXPECTED_PEAK_STRAIN)
    kw.setdefault("strain_limit", 20 * kw["expected_peak_strain"])
    return Loading(**kw)


class Tension(HeldEnds, LoadingTest):
    """Direct tension by glued grips: the particles within ``grip_depth`` [m] of
    each end face (default: the mean particle radius, about one layer) move
    rigidly apart, each grip at the set speed, from the start of loading on
    (the elastic rate factor is not used). Strain: the change of the grip
    separation over H; the reactions: the forces on the grips, tared after the
    specimen has settled in the still grips. The modulus is the secant on the
    gauge strain (the grips' one is platen_modulus_gpa); Poisson's ratio and
    the dilation onset are compression figures, unmeasured here."""

    def __init__(self, loading: Loading, packing: Packing, grip_depth: float | None = None):
        super().__init__(loading, packing, grip_depth, "grips")

    def attrs(self, sim: Simulation, curve: dict[str, np.ndarray],
              specimen: Specimen) -> dict:
        stress = curve["stress_mpa"]
        return {"test": "tension",
                "modulus_gpa": secant_modulus(curve["gauge_strain"], stress) / 1e3,
                "platen_modulus_gpa": secant_modulus(curve["strain"], stress) / 1e3,
                "modulus_definition": "secant to 40 % of the peak on the gauge strain",
                "poisson_ratio": math.nan, "dilation_onset_stress_mpa": math.nan,
                "n_held": int(self.bottom.sum() + self.top.sum()), "grip_depth_m": self.depth,
                "tare_stress_mpa": self.tare / specimen.area / 1e6}


def run_tension(packing: Packing, params: ModelParameters, loading: Loading | None = None,
                threads: int | None = None, diameter: float | None = None,
                grip_depth: float | None = None, progress: bool = False,
                observers: Sequence[Observer] = (),
                simulation: Callable[..., Simulation] = Simulation,
                seed: int = 0) -> TestResult:
    """Bond the packing, pull it apart by its end grips until it fails; return
    the curve (tension positive) and the summary. ``grip_depth`` [m]: how far
    from each end face a particle's surface may reach and still be held
    (default: the mean particle radius, about one layer of particles);
    ``observers``, ``simulation`` and ``seed``: see `run_test`."""
    test = Tension(loading or tension_loading(), packing, grip_depth)
    return run_test(test, packing, params, threads, diameter, progress, observers, simulation,
                    seed)
