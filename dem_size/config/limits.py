"""What one file or command may ask for before any work starts.

A study or a command line is a few lines long, but a fine grading, a huge
diameter or a billion replicates would ask for days of work or more memory than
the machine has. `check_run` and `check_study_size` refuse such requests with
the estimate, before a packing is made or a run list is built; ``--no-limits``
(`NO_LIMITS`) lifts them for those who mean it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .material import ConfigError


@dataclass(frozen=True)
class Limits:
    """The largest run and study accepted without ``--no-limits``: about 100
    times the particles of the largest run made so far (the 100 x 200 mm
    calibration cylinder, about 80,000), and 700 times its steps (about 140,000)."""

    particles_per_run: float = 1e7
    steps_per_run: float = 1e8
    runs_per_study: float = 1e5


DEFAULT_LIMITS = Limits()
NO_LIMITS = Limits(math.inf, math.inf, math.inf)
FLAG = "--no-limits"


def check_run(particles: float, steps: float, what: str, where: tuple[str, str],
              limits: Limits = DEFAULT_LIMITS) -> None:
    """Refuse a run of about ``particles`` particles and ``steps`` steps beyond
    the limits; ``what`` describes the run (its size), ``where`` names the file
    and key (or the option) the particles and the steps come from."""
    if not particles <= limits.particles_per_run:
        raise ConfigError(
            f"{where[0]}: {what} would hold about {particles:.3g} particles, more than the "
            f"limit of {limits.particles_per_run:.3g} a run (check the grading's diameters "
            f"are in mm); pass {FLAG} if you mean it")
    if not steps <= limits.steps_per_run:
        raise ConfigError(
            f"{where[1]}: {what} would take about {steps:.3g} steps, more than the limit of "
            f"{limits.steps_per_run:.3g} a run (the transits to the peak, the mortar "
            f"diameters and numerics.dt_safety set it); pass {FLAG} if you mean it")


def check_study_size(runs: int, source: str, limits: Limits = DEFAULT_LIMITS) -> None:
    if not runs <= limits.runs_per_study:
        raise ConfigError(
            f"{source}: the study expands into {runs:.3g} runs (the product of the "
            "diameters, aspect ratios, end frictions and replicates), more than the limit "
            f"of {limits.runs_per_study:.3g}; pass {FLAG} if you mean it")
