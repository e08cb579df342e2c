"""How the ends of a cylinder move sideways while it is compressed: a run of a
study, redone with an observer that samples, at every output interval, the
lateral slip of the specimen's top tenth against its bottom tenth
(`cracks.end_slip`: each layer's translation at the axis since bonding, its
lateral expansion fitted out) and the bow of its middle tenth against the mean
of the two ends. The observer
does not touch the integrator, so the run's figures are the study's (the
script prints its peak beside the run file's where that file is given).

    python scripts/end_slip.py studies/size_effect_pass4_d50.yaml 0608fa86702783b6 \
        --results results/pass4 --csv end_slip_0608.csv

It prints the stress, strain, slip and bow at fractions of the peak before and
after it. The packing comes from the cache (made where missing), as the
study's run takes it.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from dem_size.batch.execute import capped, run_loading
from dem_size.config.study import load_study
from dem_size.experiment.compression import run_compression
from dem_size.experiment.observers import Observer
from dem_size.report import cracks
from dem_size.specimen.cache import cached_packing
from dem_size.store.runfile import read_attrs

FRACTIONS = (0.5, 0.8, 0.9, 0.95, 1.0)


class EndSlip(Observer):
    """Samples the ends' lateral slip and the middle's bow [m] (module doc):
    `cracks.end_slip` of the particles now, and the `cracks.layer_translation`
    of the middle END_LAYER of the height against the mean of the two ends'."""

    def __init__(self):
        self.rows: list[tuple[int, float, float, float, float]] = []

    def observe(self, sim, sample):
        x0, x = sim.x0, sim.x
        rel = cracks.height_fraction(x0, sim.radius)
        low = cracks.layer_translation(x0, x, rel < cracks.END_LAYER)
        high = cracks.layer_translation(x0, x, rel > 1.0 - cracks.END_LAYER)
        mid = cracks.layer_translation(x0, x, np.abs(rel - 0.5) < 0.5 * cracks.END_LAYER)
        self.rows.append((sample.step, sample.strain, sample.stress_mpa,
                          float(np.linalg.norm(high - low)),
                          float(np.linalg.norm(mid - 0.5 * (high + low)))))
        return None


def at_fractions(rows: list[tuple]) -> list[tuple[str, tuple]]:
    """The first sample at or above each fraction of the peak before it, the
    peak, and the first at or below each fraction after it."""
    stress = np.array([r[2] for r in rows])
    k = int(np.argmax(stress))
    out = []
    for f in FRACTIONS[:-1]:
        i = int(np.flatnonzero(stress[:k + 1] >= f * stress[k])[0])
        out.append((f"{f:.2f} before", rows[i]))
    out.append(("peak", rows[k]))
    for f in reversed(FRACTIONS[:-1]):
        after = np.flatnonzero(stress[k:] <= f * stress[k])
        if len(after):
            out.append((f"{f:.2f} after", rows[k + int(after[0])]))
    out.append(("end", rows[-1]))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study")
    p.add_argument("run_ids", nargs="+")
    p.add_argument("--results", help="the study's results folder, to compare the peak with")
    p.add_argument("--csv", help="write every sample (one file per run: the run id is appended)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--cache-dir", help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache)")
    a = p.parse_args()
    study = load_study(a.study)
    runs = {spec.run_id(study.material): spec for spec in study.runs}
    for rid in a.run_ids:
        if rid not in runs:
            raise SystemExit(f"{a.study}: no run {rid} (its runs: {', '.join(sorted(runs))})")
        spec = runs[rid]
        d = spec.diameter_mm * 1e-3
        packing, _ = cached_packing(d, spec.aspect_ratio * d, study.material.grading(),
                                    spec.seed, a.cache_dir, threads=a.threads,
                                    preparation=spec.preparation)
        slip = EndSlip()
        t0 = time.perf_counter()
        result = run_compression(packing, study.material.model_parameters(), run_loading(spec),
                                 threads=a.threads, diameter=d, seed=spec.seed,
                                 capped=capped(spec.preparation), observers=[slip])
        peak = result.attrs["peak_stress_mpa"]
        known = ""
        if a.results:
            path = Path(a.results) / "runs" / f"{rid}.h5"
            if path.exists():
                known = f", the study's run file {read_attrs(path)['peak_stress_mpa']:.6f}"
        print(f"run {rid}: D {spec.diameter_mm:g} mm, H/D {spec.aspect_ratio:g}, end friction "
              f"{spec.end_friction}, seed {spec.seed}: peak {peak:.6f} MPa{known}; "
              f"{time.perf_counter() - t0:.0f} s")
        print(f"  {'where':>12} {'step':>7} {'strain':>8} {'MPa':>6} {'slip um':>8} {'bow um':>7}")
        for label, (step, strain, stress, s, b) in at_fractions(slip.rows):
            print(f"  {label:>12} {step:7d} {strain:8.5f} {stress:6.2f} {s * 1e6:8.2f} "
                  f"{b * 1e6:7.2f}")
        if a.csv:
            out = Path(a.csv)
            out = out.with_name(f"{out.stem}_{rid}{out.suffix or '.csv'}")
            with out.open("w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["step", "strain", "stress_mpa", "end_slip_um", "bow_um"])
                w.writerows((r[0], r[1], r[2], r[3] * 1e6, r[4] * 1e6) for r in slip.rows)


if __name__ == "__main__":
    main()
