"""How much of the strength of a study's runs their packings explain: per end
friction at one H/D, a least-squares fit of the peak stress of every done run to

    f = c0 + c_core (s_core - 0.66) + c_rim a_rim [+ c_D ln(D / 75 mm)]

where s_core is the run's core solid fraction (summary.csv's
core_solid_fraction: centres at least d_max / 2 inside the mantle), a_rim the
share of the cross-section within the wall layer of the mantle (1 - (1 - 2 t /
D)^2, t = --layer-mm, the layer of the wall-layer figures), and, with
--diameter-term, a term in the diameter itself. Printed: the coefficients with
their standard errors, the rim's deficit -c_rim / c0 (1: the rim carries
nothing at the peak, 0: as much as the core), the root-mean-square residual,
and per diameter the mean measured strength beside what the fit gives with
the rim taken away and the core at 0.66 (c0 [+ c_D ln(D / 75)]: without the
diameter term, no size effect is left by construction).

    python scripts/strength_vs_packing.py docs/results/size_effect/summary.csv \
        docs/results/size_effect/pass3_summary.csv [--aspect-ratio 2] [--diameter-term]

The runs are merged by run id as scripts/summary_tables.py does.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np

from summary_tables import merged_rows

CORE_REFERENCE = 0.66  # the core solid fraction the fit is centred on
DIAMETER_REFERENCE_MM = 75.0


def rim_share(diameter_mm, layer_mm: float) -> np.ndarray:
    """The share of a circle of diameter D that lies within layer_mm of its edge."""
    d = np.asarray(diameter_mm, float)
    return 1.0 - (1.0 - 2.0 * layer_mm / d) ** 2


@dataclass(frozen=True)
class PackingFit:
    names: tuple[str, ...]
    coef: np.ndarray
    stderr: np.ndarray  # NaN where the fit has no degrees of freedom left
    rms_mpa: float
    n_runs: int

    def value(self, name: str) -> float:
        return float(self.coef[self.names.index(name)])


def fit_packing(stress_mpa, core_solid_fraction, diameter_mm, layer_mm: float = 2.5,
                diameter_term: bool = False) -> PackingFit:
    """The least-squares fit of the module doc to the runs given."""
    f = np.asarray(stress_mpa, float)
    d = np.asarray(diameter_mm, float)
    columns = [np.ones_like(f), np.asarray(core_solid_fraction, float) - CORE_REFERENCE,
               rim_share(d, layer_mm)]
    names = ["c0", "c_core", "c_rim"]
    if diameter_term:
        columns.append(np.log(d / DIAMETER_REFERENCE_MM))
        names.append("c_D")
    x = np.column_stack(columns)
    if np.linalg.matrix_rank(x) < x.shape[1]:
        raise ValueError(f"the runs cannot tell the terms {', '.join(names)} apart (the "
                         f"diameters {sorted(set(d.tolist()))}: a rim share and a diameter "
                         "term need more diameters than terms less one)")
    coef, *_ = np.linalg.lstsq(x, f, rcond=None)
    resid = f - x @ coef
    dof = len(f) - len(names)
    if dof > 0:
        cov = np.linalg.inv(x.T @ x) * float(resid @ resid) / dof
        stderr = np.sqrt(np.diag(cov))
    else:
        stderr = np.full(len(names), math.nan)
    return PackingFit(tuple(names), coef, stderr, float(np.sqrt(np.mean(resid ** 2))), len(f))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("summaries", nargs="+", help="summary.csv files")
    p.add_argument("--aspect-ratio", type=float, default=2.0)
    p.add_argument("--layer-mm", type=float, default=None,
                   help="the wall layer's thickness (default: the runs' wall_layer_mm, "
                        "d_max / 4; 2.5 mm where the summaries lack it)")
    p.add_argument("--diameter-term", action="store_true")
    a = p.parse_args()
    rows = merged_rows(a.summaries)
    done = rows[(rows["status"] == "done") & np.isclose(rows["aspect_ratio"], a.aspect_ratio)
                & (rows["preparation"] == "cast") & (rows["confinement_mpa"] == 0)]
    done = done.dropna(subset=["peak_stress_mpa", "core_solid_fraction"])
    if a.layer_mm is None:
        layers = (done["wall_layer_mm"].dropna().unique() if "wall_layer_mm" in done else [])
        if len(layers) > 1:
            raise SystemExit(f"the runs' wall layers differ ({sorted(layers)} mm): give "
                             "--layer-mm")
        a.layer_mm = float(layers[0]) if len(layers) else 2.5
    print(f"H/D {a.aspect_ratio:g}, cast, wall layer {a.layer_mm:g} mm: "
          f"{len(done)} done runs")
    for mu, g in done.groupby("end_friction", sort=True):
        try:
            fit = fit_packing(g["peak_stress_mpa"], g["core_solid_fraction"], g["diameter_mm"],
                              a.layer_mm, a.diameter_term)
        except ValueError as exc:
            print(f"\nend friction {mu}: {len(g)} runs: no fit: {exc}")
            continue
        terms = ", ".join(f"{n} {c:.3g} ± {s:.2g}" for n, c, s in
                          zip(fit.names, fit.coef, fit.stderr))
        deficit = -fit.value("c_rim") / fit.value("c0")
        print(f"\nend friction {mu}: {fit.n_runs} runs; {terms}")
        print(f"  per 0.01 of core solid fraction {fit.value('c_core') / 100:.2f} MPa; "
              f"rim deficit {deficit:.2f}; rms residual {fit.rms_mpa:.2f} MPa")
        print(f"  {'D mm':>5} {'runs':>4} {'f MPa':>7} {'core sf':>8} {'rim share':>9} "
              f"{'fit: no rim, core 0.66':>22}")
        for dmm, gd in g.groupby("diameter_mm", sort=True):
            bare = fit.value("c0") + (fit.value("c_D") * math.log(dmm / DIAMETER_REFERENCE_MM)
                                      if a.diameter_term else 0.0)
            print(f"  {dmm:5g} {len(gd):4d} {gd['peak_stress_mpa'].mean():7.2f} "
                  f"{gd['core_solid_fraction'].mean():8.4f} "
                  f"{float(rim_share(dmm, a.layer_mm)):9.4f} {bare:22.2f}")


if __name__ == "__main__":
    main()
