"""Measures of a stress-strain curve: the peak, the moduli, the post-peak slope.

Plain functions of the curve's arrays (stress in any unit, the moduli and
slopes in stress units per unit strain); a test picks those it reports.
"""

from __future__ import annotations

import math

import numpy as np


def first_peak(stress: np.ndarray) -> tuple[int, float]:
    """(index, value) of the first largest sample of a curve."""
    k = int(np.argmax(stress))
    return k, float(stress[k])


def peak_and_modulus(strain: np.ndarray, stress: np.ndarray) -> tuple[float, float, float]:
    """(peak stress, strain at the peak, chord modulus) of a stress-strain curve
    (stress in any unit; the modulus in stress units per unit strain). The chord
    modulus follows ASTM C469: from the point at a strain of 50e-6 to the point
    at 40 % of the peak stress, both interpolated on the ascending branch."""
    strain = np.asarray(strain, float)
    stress = np.asarray(stress, float)
    if strain.shape[0] < 2:
        raise ValueError("a curve needs at least two points")
    k, peak = first_peak(stress)
    peak_strain = float(strain[k])
    up_e, up_s = strain[:k + 1], stress[:k + 1]
    if peak <= 0 or k == 0:
        return peak, peak_strain, math.nan
    s2 = 0.4 * peak
    j = int(np.argmax(up_s >= s2))  # first point at or above 40 %
    if j == 0:
        e2 = float(up_e[0])
    else:
        e2 = float(np.interp(s2, [up_s[j - 1], up_s[j]], [up_e[j - 1], up_e[j]]))
    e1 = 50e-6
    s1 = float(np.interp(e1, up_e, up_s))
    if e2 <= e1:
        return peak, peak_strain, math.nan
    return peak, peak_strain, (s2 - s1) / (e2 - e1)


def secant_modulus(strain: np.ndarray, stress: np.ndarray, fraction: float = 0.4) -> float:
    """Secant modulus from the origin to ``fraction`` of the peak, on the
    ascending branch (stress units per unit strain); NaN without a peak."""
    k = int(np.argmax(stress))
    if k == 0 or stress[k] <= 0:
        return math.nan
    target = fraction * stress[k]
    j = int(np.argmax(stress[:k + 1] >= target))
    e = float(np.interp(target, stress[max(j - 1, 0):j + 1], strain[max(j - 1, 0):j + 1]))
    return target / e if e > 0 else math.nan


POST_PEAK_FRACTION = 0.5  # the post-peak slope is the secant down to this share of the peak


def post_peak_slope(strain: np.ndarray, stress: np.ndarray,
                    fraction: float = POST_PEAK_FRACTION) -> float:
    """The softening branch's secant slope, from the peak to the first point after
    it where the stress has fallen to `fraction` of the peak (interpolated between
    the two samples around it), in stress units per unit strain: negative, and
    the steeper (more negative) the more brittle. NaN where the curve never falls
    that far (a run that stopped at its strain limit)."""
    strain = np.asarray(strain, float)
    stress = np.asarray(stress, float)
    if strain.shape[0] < 2:
        return math.nan
    k, peak = first_peak(stress)
    if not peak > 0:
        return math.nan
    target = fraction * peak
    below = np.nonzero(stress[k:] <= target)[0]
    if below.shape[0] == 0:
        return math.nan
    j = k + int(below[0])
    e = float(np.interp(target, [stress[j], stress[j - 1]], [strain[j], strain[j - 1]]))
    return (target - peak) / (e - float(strain[k]))


def reaction_mismatch(top_n: np.ndarray, bottom_n: np.ndarray, stress_mpa: np.ndarray,
                      area: float) -> float:
    """The largest difference of the two end reactions up to the peak, over the
    peak force (peak stress times ``area`` [m^2]): how far from equilibrium the
    specimen was loaded; NaN without a positive peak."""
    k, peak = first_peak(stress_mpa)
    if not peak > 0:
        return math.nan
    return float(np.max(np.abs(top_n[:k + 1] - bottom_n[:k + 1])) / (peak * 1e6 * area))
