"""Where a real run's time goes (issue 17): a run of a study, redone under
cProfile, its loading's particle-steps per second beside the functions that
took the most time (their own time and with what they call). The Numba kernels
show as the Python functions of dem_size.core that call them (a kernel's time
is its caller's own time in cProfile, which does not see inside compiled
code); `Simulation._run` holds the stepping kernel `run_chunk`, `rebuild` the
neighbour search, `_compact_bonds` the bond loop's compaction, the test's
`observe`/sampling calls the measurements.

    python scripts/profile_run.py studies/size_effect_pass4_d50.yaml a56e8f7956a709aa --top 25

The kernels are compiled (from the cache) before the profile starts by a short
warm-up run (`dem_size.batch.execute.warm_kernels`), so the profile holds no compile time.
"""

from __future__ import annotations

import cProfile
import io
import pstats
import time

import numpy as np

from dem_size.experiment.observers import Observer
from study_rerun import describe, known_peak, rerun, rerun_parser, study_runs


class Work(Observer):
    """Samples what a step's kernels loop over: the rows of the bond loop (the
    intact bonds and the broken ones not yet compacted out) and the contact
    candidates of unbonded particles."""

    def __init__(self):
        self.rows: list[tuple[int, float, int, int, int]] = []

    def observe(self, sim, sample):
        self.rows.append((sample.step, sample.stress_mpa, len(sim._live_i),
                          int(np.count_nonzero(sim.bond_intact)), len(sim.pair_i)))
        return None


def main() -> None:
    p = rerun_parser(__doc__, many=False)
    p.add_argument("--top", type=int, default=25, help="functions to print")
    a = p.parse_args()
    (a.run_id,) = a.run_ids
    study, (spec,) = study_runs(a.study, [a.run_id])
    from dem_size.batch.execute import warm_kernels

    warm_kernels()
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    work = Work()
    result = rerun(study, spec, [work], a.threads, a.cache_dir)
    prof.disable()
    wall = time.perf_counter() - t0
    at = result.attrs
    n, steps = at["n_particles"], at["steps"]
    print(f"run {a.run_id}: {describe(spec)}: peak {at['peak_stress_mpa']:.6f} MPa"
          f"{known_peak(a.results, a.run_id)}; {wall:.0f} s under the profiler")
    print(f"  {n} particles x {steps} steps; loading {at['time_loading_s']:.1f} s: "
          f"{n * steps / at['time_loading_s'] / 1e6:.3f} M particle-steps/s; bonding "
          f"{at['time_bonding_s']:.1f} s, sampling "
          f"{at['time_sampling_s']:.1f} s")
    k = int(np.argmax([r[1] for r in work.rows]))
    print(f"  {'sample':>8} {'step':>7} {'MPa':>6} {'bond rows':>9} {'intact':>8} "
          f"{'contacts':>8}")
    for label, row in (("first", work.rows[0]), ("peak", work.rows[k]), ("last", work.rows[-1])):
        print(f"  {label:>8} {row[0]:7d} {row[1]:6.2f} {row[2]:9d} {row[3]:8d} {row[4]:8d}")
    for key in ("tottime", "cumulative"):
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats(key).print_stats(a.top)
        print(f"\n# by {key}")
        print(out.getvalue().split("\n", 6)[-1].rstrip())


if __name__ == "__main__":
    main()
