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

import csv
import time
from pathlib import Path

import numpy as np

from dem_size.experiment.observers import Observer
from dem_size.report import cracks
from study_rerun import describe, known_peak, rerun, rerun_parser, study_runs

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
    p = rerun_parser(__doc__)
    p.add_argument("--csv", help="write every sample (one file per run: the run id is appended)")
    a = p.parse_args()
    study, specs = study_runs(a.study, a.run_ids)
    for rid, spec in zip(a.run_ids, specs):
        slip = EndSlip()
        t0 = time.perf_counter()
        result = rerun(study, spec, [slip], a.threads, a.cache_dir)
        print(f"run {rid}: {describe(spec)}: peak {result.attrs['peak_stress_mpa']:.6f} MPa"
              f"{known_peak(a.results, rid)}; {time.perf_counter() - t0:.0f} s")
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
