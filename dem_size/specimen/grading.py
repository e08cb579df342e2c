"""The grading a packing is made from: the specimen's own input record, as
`core.params.ModelParameters` is the core's (`config` builds both from a
material file)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Grading:
    """Particle sizes of a specimen [m] and the aggregate share of the solid."""

    aggregate_diameters: tuple[float, float]
    fuller_exponent: float
    aggregate_volume_fraction: float
    mortar_diameters: tuple[float, float]
