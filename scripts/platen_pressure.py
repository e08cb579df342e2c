"""How the load of a cylinder is spread over its end faces: a run of a study,
redone with an observer that, at every output interval, sums the normal forces
of the particle-platen contacts (pi r E_phase times the overlap, the core's
platen law) in bands of depth below the mantle, and divides each band's force
by its annulus's area. Printed against the test's stress (the mean reaction
over the nominal area) at fractions of the peak, for each platen: a band below
1 carries less than its share of the load, one above 1 more. The sum of the
bands is checked against the platen reactions that the core reports (its
relative error is printed), so the law here is the core's.

    python scripts/platen_pressure.py studies/size_effect_pass4_d50.yaml d92aa440cabd6565 \
        --results results/pass4

The depth of a band is measured from the mantle at bonding (the largest
distance from the axis of a sphere surface, as `cracks.radial_damage` takes
it); the observer does not touch the integrator, so the run's figures are the
study's (the script prints its peak beside the run file's where that file is
given). The packing comes from the cache (made where missing), as the study's
run takes it. A deficit D_eff [mm], the depth of a layer that carries nothing
with the same missing load, is printed per sample: sum over bands of (1 -
p_band / p_core) times the band's area, over the mantle's circumference
(p_core the mean pressure of the bands at least CORE_DEPTH_MM below the
mantle).
"""

from __future__ import annotations

import math
import time

import numpy as np

from dem_size.experiment.observers import Observer
from dem_size.report.cracks import specimen_mantle
from study_rerun import describe, known_peak, rerun, rerun_parser, study_runs

DEPTH_EDGES_MM = (0.0, 2.5, 5.0, 10.0, 20.0)
FRACTIONS = (0.5, 0.8, 0.95)
CORE_DEPTH_MM = 10.0


def band_edges(mantle: float, depth_edges_mm=DEPTH_EDGES_MM) -> np.ndarray:
    """Radii [m] of the bands' edges, the axis first: the mantle less each
    depth below it, down to the axis (depths beyond the mantle's radius are
    dropped)."""
    depth = np.asarray(depth_edges_mm, float) * 1e-3
    radii = mantle - depth[depth < mantle]
    return np.concatenate([[0.0], radii[::-1]])


def platen_band_forces(x: np.ndarray, radius: np.ndarray, modulus: np.ndarray,
                       side: int, z_platen: float, edges: np.ndarray) -> np.ndarray:
    """(n,) the normal force [N] of one platen's contacts in each band of
    radius (edges (n + 1,) from the axis out; a contact beyond the last edge
    counts in the last band): pi r E times the overlap, side +1 for the bottom
    platen, -1 for the top one (kernels.platen_forces)."""
    z, r = x[:, 2], radius
    delta = (z_platen - (z - r)) if side > 0 else ((z + r) - z_platen)
    on = delta > 0.0
    fn = math.pi * r[on] * modulus[on] * delta[on]
    rho = np.hypot(x[on, 0], x[on, 1])
    band = np.clip(np.searchsorted(edges, rho, side="right") - 1, 0, len(edges) - 2)
    return np.bincount(band, weights=fn, minlength=len(edges) - 1)


def outer_ratio(band_force: np.ndarray, edges: np.ndarray) -> float:
    """The outermost band's pressure over the mean pressure of everything
    inside it (less noisy than D_eff, whose core is a few aggregates wide)."""
    area = np.pi * np.diff(edges ** 2)
    return float((band_force[-1] / area[-1]) / (band_force[:-1].sum() / area[:-1].sum()))


def deficit_depth(band_force: np.ndarray, edges: np.ndarray,
                  core_depth_mm: float = CORE_DEPTH_MM) -> float:
    """D_eff [m]: the depth of an outer layer carrying nothing that misses the
    load the bands miss against the core's pressure p_core (the bands' mean
    within the radius mantle - core_depth_mm): sum of (p_core - p_band) A_band
    / p_core over the mantle's circumference."""
    area = np.pi * np.diff(edges ** 2)
    core = edges[1:] <= edges[-1] - core_depth_mm * 1e-3 + 1e-12
    p_core = band_force[core].sum() / area[core].sum()
    return float(np.sum(p_core * area - band_force) / p_core / (2.0 * np.pi * edges[-1]))


class PlatenPressure(Observer):
    """Samples each platen's band forces (module doc)."""

    def __init__(self, depth_edges_mm=DEPTH_EDGES_MM):
        self.depth_edges_mm = depth_edges_mm
        self.rows: list[tuple] = []

    def start(self, sim):
        self.edges = band_edges(specimen_mantle(sim.x0, sim.radius), self.depth_edges_mm)
        self.modulus = np.asarray(sim.phase_modulus)[sim.phase]

    def observe(self, sim, sample):
        bottom = platen_band_forces(sim.x, sim.radius, self.modulus, 1, sim.platen_z_bottom,
                                    self.edges)
        top = platen_band_forces(sim.x, sim.radius, self.modulus, -1, sim.platen_z_top,
                                 self.edges)
        self.rows.append((sample.step, sample.strain, sample.stress_mpa, bottom, top,
                          sim.platen_reactions))
        return None


def at_fractions(stress: np.ndarray) -> list[tuple[str, int]]:
    """Sample indices: the first at or above each fraction of the peak before
    it, the peak, the first at or below 0.8 of it after it."""
    k = int(np.argmax(stress))
    out = [(f"{f:.2f} before", int(np.flatnonzero(stress[:k + 1] >= f * stress[k])[0]))
           for f in FRACTIONS]
    out.append(("peak", k))
    after = np.flatnonzero(stress[k:] <= 0.8 * stress[k])
    if len(after):
        out.append(("0.80 after", k + int(after[0])))
    return out


def main() -> None:
    p = rerun_parser(__doc__)
    a = p.parse_args()
    study, specs = study_runs(a.study, a.run_ids)
    for rid, spec in zip(a.run_ids, specs):
        obs = PlatenPressure()
        t0 = time.perf_counter()
        result = rerun(study, spec, [obs], a.threads, a.cache_dir)
        peak, known, d = result.attrs["peak_stress_mpa"], known_peak(a.results, rid), spec.diameter_mm * 1e-3
        edges = obs.edges
        area = np.pi * np.diff(edges ** 2)
        nominal = np.pi * d * d / 4.0
        depth_mm = (edges[-1] - edges[:-1]) * 1e3
        labels = [f"{depth_mm[i + 1] if i + 1 < len(depth_mm) else 0:.1f}-{depth_mm[i]:.1f}"
                  for i in range(len(area))][::-1]
        print(f"run {rid}: {describe(spec)}: peak {peak:.6f} MPa{known}; "
              f"mantle {edges[-1] * 2e3:.2f} mm; {time.perf_counter() - t0:.0f} s")
        print("  band pressure / the test's stress, by depth below the mantle [mm]; the "
              "outermost band's over the rest's; D_eff [mm]; sum of bands against the "
              "core's reaction")
        print(f"  {'where':>12} {'MPa':>6} {'platen':>6} "
              + " ".join(f"{s:>9}" for s in labels) + f" {'outer':>6} {'D_eff':>6} {'rel err':>8}")
        stress = np.array([r[2] for r in obs.rows])
        for label, k in at_fractions(stress):
            step, strain, s_mpa, bottom, top, reactions = obs.rows[k]
            for name, forces, reaction in (("bottom", bottom, reactions[0]),
                                           ("top", top, reactions[1])):
                mean = 0.5 * (reactions[0] + reactions[1]) / nominal
                ratio = (forces / area) / mean
                err = (forces.sum() - reaction) / reaction if reaction else math.nan
                print(f"  {label if name == 'bottom' else '':>12} {s_mpa:6.2f} {name:>6} "
                      + " ".join(f"{v:9.3f}" for v in ratio[::-1])
                      + f" {outer_ratio(forces, edges):6.3f}"
                      f" {deficit_depth(forces, edges) * 1e3:6.2f} {err:8.1e}")


if __name__ == "__main__":
    main()
