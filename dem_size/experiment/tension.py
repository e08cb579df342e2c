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
import time

import numpy as np

from ..core import Simulation, create_bonds
from ..core.params import ModelParameters
from ..specimen.packing import Packing
from .compression import (CompressionResult, Curve, Loading, energy_attrs, final_particles,
                          nominal_diameter, p_wave_speed, peak_and_modulus,
                          post_peak_slope, speed_factor)

# concrete fails in tension at about f_t / E ~ 1e-4
TENSION_EXPECTED_PEAK_STRAIN = 1.5e-4


def tension_loading(**kw) -> Loading:
    """A Loading for the tension test (its expected peak strain, no platen
    friction: the grips hold the ends)."""
    kw.setdefault("expected_peak_strain", TENSION_EXPECTED_PEAK_STRAIN)
    kw.setdefault("strain_limit", 20 * kw["expected_peak_strain"])
    return Loading(**kw)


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


def run_tension(packing: Packing, params: ModelParameters, loading: Loading | None = None,
                threads: int | None = None, diameter: float | None = None,
                grip_depth: float | None = None) -> CompressionResult:
    """Bond the packing, pull it apart by its end grips until it fails; return
    the curve (tension positive) and the summary. ``grip_depth`` [m]: how far
    from each end face a particle's surface may reach and still be held
    (default: the mean particle radius, about one layer of particles)."""
    loading = loading or tension_loading()
    t0 = time.perf_counter()
    zb, zt = packing.bounds_z()
    height = zt - zb
    diameter = nominal_diameter(packing, diameter)
    area = math.pi * diameter ** 2 / 4.0
    grip = float(np.mean(packing.radius)) if grip_depth is None else float(grip_depth)
    z, r = packing.x[:, 2], packing.radius
    bottom = z - r < zb + grip
    top = (z + r > zt - grip) & ~bottom
    if not bottom.any() or not top.any() or (bottom | top).all():
        raise ValueError(f"the grips of {grip:.3g} m leave no particle between them, or hold "
                         "none: the specimen is too short for its particles")
    bonds = create_bonds(packing.x, packing.radius, packing.phase, params.gamma)
    sim = Simulation(packing.x, packing.radius, packing.phase, bonds, params, threads=threads)
    c_p = p_wave_speed(sim)
    t_peak = loading.transits_to_peak * height / c_p
    speed = 0.5 * loading.expected_peak_strain * height / t_peak  # each grip moves half
    t_ramp = min(loading.ramp_transits * height / c_p, 0.25 * t_peak)
    interval = max(1, int(round(t_peak / sim.dt / loading.samples_to_peak)))
    sim.hold(bottom, (0.0, 0.0, 0.0))
    sim.hold(top, (0.0, 0.0, 0.0))
    # the packing's aggregate-aggregate overlaps (no bond holds such a pair)
    # press on the grips: let that settle with the grips still, then tare the
    # reactions, as a testing machine zeroes its load cell
    sim.run(max(1, int(round(loading.ramp_transits * height / c_p / sim.dt))))
    tare = 0.5 * (-float(sim.force[top, 2].sum()) + float(sim.force[bottom, 2].sum()))
    z_top0, z_bottom0 = float(sim.x[top, 2][0]), float(sim.x[bottom, 2][0])
    step0 = sim.step_count
    curve = Curve()
    peak = 0.0
    stop = "strain limit"
    while True:
        t = (sim.step_count - step0) * sim.dt + 0.5 * interval * sim.dt
        v = speed * speed_factor(t, t_ramp, 1.0, math.inf)
        sim.hold(bottom, (0.0, 0.0, -v))
        sim.hold(top, (0.0, 0.0, v))
        sim.run(interval)
        elongation = (float(sim.x[top, 2][0]) - z_top0) - (float(sim.x[bottom, 2][0]) - z_bottom0)
        strain = elongation / height
        # the specimen pulls the top grip down and the bottom one up
        f_top = -float(sim.force[top, 2].sum()) - tare
        f_bottom = float(sim.force[bottom, 2].sum()) - tare
        stress = 0.5 * (f_top + f_bottom) / area / 1e6
        curve.record(sim, strain, stress, f_top, f_bottom)
        peak = max(peak, stress)
        k = int(np.argmax(curve.stress_mpa))
        if (peak > 0 and stress < loading.stop_fraction * peak and strain > curve.strain[k]
                and strain >= 0.25 * loading.expected_peak_strain):
            stop = "post-peak"
            break
        if strain >= loading.strain_limit:
            break
    arrays = curve.arrays()
    f_t, eps_t, _ = peak_and_modulus(arrays["strain"], arrays["stress_mpa"])
    modulus = secant_modulus(arrays["strain"], arrays["stress_mpa"])
    k = int(np.argmax(arrays["stress_mpa"]))
    mismatch = float(np.max(np.abs(arrays["top_force_n"][:k + 1] - arrays["bottom_force_n"][
        :k + 1])) / (f_t * 1e6 * area)) if f_t > 0 else math.nan
    log = sim.break_log()
    attrs = {
        "test": "tension", "peak_stress_mpa": f_t, "peak_strain": eps_t,
        "modulus_gpa": modulus / 1e3, "modulus_definition": "secant to 40 % of the peak",
        "post_peak_slope_gpa": post_peak_slope(arrays["strain"], arrays["stress_mpa"]) / 1e3,
        "n_particles": sim.n, "n_bonds": len(sim.bonds), "n_held": int(bottom.sum() + top.sum()),
        "grip_depth_m": grip, "steps": sim.step_count, "wall_s": time.perf_counter() - t0,
        "dt_s": sim.dt, "diameter_mm": diameter * 1e3, "height_mm": height * 1e3,
        "p_wave_speed_m_s": c_p, "platen_speed_m_s": speed, "output_interval_steps": interval,
        "stop_reason": stop, "reaction_mismatch_before_peak": mismatch,
        "tare_stress_mpa": tare / area / 1e6,
        **energy_attrs(sim.energy_budget()),
    }
    breaks = {"step": log.step, "position_m": log.position, "family": log.family,
              "mode": log.mode}
    return CompressionResult(arrays, breaks, attrs, final_particles(sim, log.bond))
