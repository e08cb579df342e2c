"""How a test loads the specimen (`Loading`), and the end friction in its two
spellings: the coefficient the core takes (a number, math.inf for no slip) and
the setting files and tables show (a number, or 'fixed').
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.params import require

FIXED = "fixed"  # the end friction of platens the particles cannot slip on
#: the loading rates (`Loading.rate`): the platens at the rate set in P-wave
#: transits (with its elastic speed-up), or at a rate that adapts to how far the
#: specimen is from equilibrium (`experiment.protocol.AdaptiveRate`)
FIXED_RATE = "fixed"
ADAPTIVE_RATE = "adaptive"
RATES = (FIXED_RATE, ADAPTIVE_RATE)


def parse_end_friction(value, default: float | None = None) -> float:
    """An end friction as a study file, an option, a run file or a table gives
    it (a number >= 0, or 'fixed') as the coefficient the core takes: math.inf
    for 'fixed'. Anything else raises ValueError, or gives ``default`` when one
    is given."""
    text = str(value).strip().lower()
    try:
        number = math.inf if text == FIXED else float(text)
    except ValueError:
        number = math.nan
    if not (number >= 0 and (math.isfinite(number) or text == FIXED)):
        if default is not None:
            return default
        from .strict_yaml import quote

        raise ValueError(f"must be a number >= 0 or '{FIXED}', got {quote(value)}")
    return number


def end_friction_setting(mu: float) -> float | str:
    """A coefficient as a study file sets it and a run file records it: the
    number, or 'fixed' for math.inf."""
    return FIXED if math.isinf(mu) else mu


def end_friction_label(value) -> str:
    """An end friction (a coefficient, a setting or a label) as every table shows
    it: '0', '0.2', ..., or 'fixed'; '' for None, and unknown text as it is."""
    if value is None:
        return ""
    text = str(value).strip().lower()
    if text in (FIXED, "inf"):
        return FIXED
    try:
        number = float(text)
    except ValueError:
        return text
    return FIXED if math.isinf(number) else f"{number:g}"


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
    gauge_length_ratio: the axial strain gauge spans this share of the height,
        centred on mid-height (`experiment.gauges`; 0.5: the middle half).
    confinement_mpa: the lateral pressure of the triaxial test (a membrane,
        `experiment.triaxial`); 0 = uniaxial compression.
    rate: 'fixed' (the rate above, with its elastic speed-up) or 'adaptive':
        after the start ramp the platens move at a factor of the set speed that
        each output interval raises where the specimen's unbalanced-force ratio
        is under the material's ``numerics.unbalanced_force_tolerance`` and
        lowers where it is over (`experiment.protocol.AdaptiveRate`), between
        ``min_rate_factor`` and ``elastic_rate_factor``.
    min_rate_factor: the adaptive rate's floor, a factor of the set speed.
    """

    end_friction: float = 0.2
    transits_to_peak: float = 240.0
    expected_peak_strain: float = 0.0025
    stop_fraction: float = 0.5
    strain_limit: float = 0.01
    samples_to_peak: int = 200
    ramp_transits: float = 3.0
    elastic_rate_factor: float = 4.0
    gauge_length_ratio: float = 0.5
    confinement_mpa: float = 0.0
    rate: str = FIXED_RATE
    min_rate_factor: float = 0.5

    def __post_init__(self):
        for name in ("transits_to_peak", "expected_peak_strain", "strain_limit"):
            require(getattr(self, name) > 0, name, getattr(self, name), "> 0")
        require(0 < self.stop_fraction < 1, "stop_fraction", self.stop_fraction, "in (0, 1)")
        require(self.end_friction >= 0, "end_friction", self.end_friction, ">= 0 or 'fixed'")
        require(self.ramp_transits >= 0, "ramp_transits", self.ramp_transits, ">= 0")
        require(self.elastic_rate_factor >= 1, "elastic_rate_factor",
                self.elastic_rate_factor, ">= 1")
        require(0 < self.gauge_length_ratio <= 1, "gauge_length_ratio",
                self.gauge_length_ratio, "in (0, 1] (a share of the height)")
        require(self.confinement_mpa >= 0 and math.isfinite(self.confinement_mpa),
                "confinement_mpa", self.confinement_mpa, ">= 0 (MPa)")
        require(self.rate in RATES, "rate", self.rate, " or ".join(f"'{r}'" for r in RATES))
        require(0 < self.min_rate_factor <= self.elastic_rate_factor, "min_rate_factor",
                self.min_rate_factor, "in (0, elastic_rate_factor]")
