#!/usr/bin/env python
"""What a step of a real run costs as its specimen breaks (issue 17): a run of
a study, redone with an observer that times the steps between samples and
counts what the kernels loop over, by stage of the test, beside
`scripts/bench_throughput.py` on the same packing (the intact specimen that
the in-study target is measured against).

    python scripts/step_cost.py docs/results/size_effect/rerun_zen5/d50.yaml 39d8bbb5982df13c --bench

Stages: before the first broken bond; then by the stress over the peak
stress on the way up (to 50, 80, 95 and 100 %); then after the peak. Per
stage: the steps, the seconds they took (this observer's own counting left
out; the rest of the sampling, about 0.3 % of a run, in; from the second
sample on, so the first interval is not in any stage), ns per particle-step, and the mean of the bond loop's rows (intact
bonds and broken ones not yet compacted out), the intact bonds, the contact
candidates (pairs within the Verlet skin that are not bonds) and the share of
them that touch, and the neighbour rebuilds. Observers do not touch the
integrator: the rerun gives the study's numbers (its peak is printed beside
the study's run file's where --results names the folder).

With --compaction-probe MPA [MPA ...]: at the first sample past each of
these stresses, the scene is copied three times: as it is; with the broken
bonds whose spheres cannot touch before the next rebuild taken out of the
bond loop (`Simulation._drop_far_broken`, which the runs do as they go;
with --no-drop they do not, as before 2026-12-24 evening; with --no-handover
the run does not hand its broken bonds over to the neighbour list every 200
steps, and gives model version 4's numbers); and rebuilt (its
neighbour list made again, which moves every broken bond out of the bond
loop into the contact candidates). The copies take turns, three rounds of
400 steps each after 50 of warm-up, and each keeps its fastest round: what
the broken bonds still in the bond loop cost at that stage. The copies do
not touch the run.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from dem_size.experiment.observers import Observer
from study_rerun import describe, known_peak, rerun, rerun_parser, study_runs

BENCH = Path(__file__).resolve().parent / "bench_throughput.py"
STAGES = ("intact", "to 50 % of peak", "50-80 %", "80-95 %", "95-100 %", "after the peak")


class StepClock(Observer):
    """Per sample: the step, the stress, the wall seconds of the steps since the
    previous sample (without this observer's own time), and the counts."""

    def __init__(self):
        self.rows: list[dict] = []
        self._out = None
        self.probe_levels: list[float] = []
        self.probes: list[tuple] = []

    def start(self, sim):
        self._out = time.perf_counter()

    def observe(self, sim, sample):
        t_in = time.perf_counter()
        d = sim.x[sim.pair_j] - sim.x[sim.pair_i]
        reach = sim.radius[sim.pair_i] + sim.radius[sim.pair_j]
        touching = int(np.count_nonzero((d * d).sum(axis=1) < reach * reach))
        intact = int(np.count_nonzero(sim.bond_intact))
        self.rows.append(dict(step=sample.step, stress=sample.stress_mpa,
                              seconds=t_in - self._out, rows=len(sim._live_i),
                              intact=intact, candidates=len(sim.pair_i), touching=touching,
                              broken=sum(sample.broken.values()),
                              rebuilds=int(getattr(sim, "n_rebuilds", 0))))
        passed = [v for v in self.probe_levels if sample.stress_mpa > v]
        if passed:  # every level this sample passed: one probe, named by the first
            self.probe_levels = [v for v in self.probe_levels if v not in passed]
            self.probes.append((passed[0], sample.stress_mpa, compaction_probe(sim)))
        self._out = time.perf_counter()
        return None


PROBES = ("as is", "taken out", "rebuilt")


def compaction_probe(sim, steps: int = 400, rounds: int = 3) -> dict:
    """ns per particle-step of copies of the scene: as it is, with the broken
    bonds out of reach taken out (`Simulation._drop_far_broken`, forced now), and
    rebuilt; with the bond loop's rows, intact bonds and contact candidates of
    each. The copies take turns, ``rounds`` times ``steps`` steps each after 50
    of warm-up, and each keeps its fastest round (the least disturbed by
    whatever else the machine runs)."""
    copies = {}
    for name in PROBES:
        c = copy.deepcopy(sim)
        if name == "taken out":
            c.drop_far_broken, c.drop_min = True, 1
            c._drop_far_broken()
        elif name == "rebuilt":
            c.rebuild()
        c.run(50)
        copies[name] = (c, c.n_rebuilds, len(c._live_i), [])
    for _ in range(rounds):
        for name, (c, _, _, times) in copies.items():
            t0 = time.perf_counter()
            c.run(steps)
            times.append((time.perf_counter() - t0) / steps / sim.n * 1e9)
    out = {}
    for name, (c, before, rows, times) in copies.items():
        out[name] = (min(times), rows, int(np.count_nonzero(c.bond_intact)), len(c.pair_i))
        if name != "rebuilt" and c.n_rebuilds != before:
            print(f"  note: the copy '{name}' rebuilt {c.n_rebuilds - before} time(s) during "
                  "its timed steps: it is partly a rebuilt one", file=sys.stderr)
    return out


def stage_of(row: dict, peak: float, after_peak: bool) -> str:
    if after_peak:
        return STAGES[5]
    if row["broken"] == 0:
        return STAGES[0]
    f = row["stress"] / peak
    return STAGES[1] if f < 0.5 else STAGES[2] if f < 0.8 else STAGES[3] if f < 0.95 \
        else STAGES[4]


def bench(packing_csv: str, n: int, threads: int = 1) -> dict:
    steps = int(max(200, min(2000, 2e7 / max(n, 1))))
    out = subprocess.run([sys.executable, str(BENCH), "--packing", packing_csv, "--threads",
                          str(threads), "--steps", str(steps), "--repeats", "3", "--json"],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = rerun_parser(__doc__, many=False)
    p.add_argument("--bench", action="store_true",
                   help="run bench_throughput.py on the run's packing after it, on --threads")
    p.add_argument("--compaction-probe", type=float, nargs="+", default=[], metavar="MPA",
                   help="time the scene as is, with the broken bonds out of reach taken "
                        "out, and rebuilt, at these stresses (see above)")
    p.add_argument("--no-drop", action="store_true",
                   help="run without taking the broken bonds out of reach out of the bond "
                        "loop between rebuilds (Simulation.drop_far_broken), as before")
    p.add_argument("--no-handover", action="store_true",
                   help="run without handing the broken bonds over to the neighbour list "
                        "every Simulation.handover_interval steps (the numbers of model "
                        "version 4)")
    a = p.parse_args()
    from dem_size.core.simulation import Simulation
    if a.no_drop:
        Simulation.drop_far_broken = False
    if a.no_handover:
        Simulation.handover_interval = 0
    (rid,) = a.run_ids
    study, (spec,) = study_runs(a.study, [rid])
    from dem_size.batch.execute import warm_kernels
    warm_kernels()
    clock = StepClock()
    clock.probe_levels = sorted(a.compaction_probe)
    result = rerun(study, spec, [clock], a.threads, a.cache_dir)
    at = result.attrs
    n = int(at["n_particles"])
    rows = clock.rows
    k_peak = int(np.argmax([r["stress"] for r in rows]))
    peak = rows[k_peak]["stress"]
    print(f"run {rid}: {describe(spec)}: {n} particles, {at['steps']} steps, peak "
          f"{at['peak_stress_mpa']:.6f} MPa{known_peak(a.results, rid)}; loading "
          f"{at['time_loading_s']:.1f} s = {n * at['steps'] / at['time_loading_s'] / 1e6:.2f} M "
          f"particle-steps/s; {a.threads} thread(s)")
    agg: dict[str, dict] = {s: dict(steps=0, seconds=0.0, w=[], rows=[], intact=[],
                                    candidates=[], touching=[], rebuilds=0)
                            for s in STAGES}
    prev_step, prev_rebuilds = rows[0]["step"], rows[0]["rebuilds"]
    for k, r in enumerate(rows[1:], start=1):
        s = agg[stage_of(r, peak, k > k_peak)]
        steps = r["step"] - prev_step
        s["steps"] += steps
        s["seconds"] += r["seconds"]
        s["rebuilds"] += r["rebuilds"] - prev_rebuilds
        for key in ("rows", "intact", "candidates", "touching"):
            s[key].append(r[key])
        s["w"].append(steps)
        prev_step, prev_rebuilds = r["step"], r["rebuilds"]
    print(f"  {'stage':16s} {'steps':>7s} {'s':>7s} {'ns/p-step':>9s} {'M p-st/s':>8s} "
          f"{'bond rows':>9s} {'intact':>8s} {'candidates':>10s} {'touching':>8s} "
          f"{'rebuilds':>8s}")
    for name in STAGES:
        s = agg[name]
        if not s["steps"]:
            continue
        w = np.array(s["w"], dtype=float)

        def mean(key):
            return float(np.average(s[key], weights=w))
        ns = s["seconds"] / (s["steps"] * n) * 1e9
        print(f"  {name:16s} {s['steps']:7d} {s['seconds']:7.2f} {ns:9.1f} {1e3 / ns:8.2f} "
              f"{mean('rows'):9.0f} {mean('intact'):8.0f} {mean('candidates'):10.0f} "
              f"{mean('touching'):8.0f} {s['rebuilds']:8d}")
    total_s = sum(s["seconds"] for s in agg.values())
    total_steps = sum(s["steps"] for s in agg.values())
    print(f"  {'sampled':16s} {total_steps:7d} {total_s:7.2f} "
          f"{total_s / (total_steps * n) * 1e9:9.1f} {total_steps * n / total_s / 1e6:8.2f}")
    for level, stress, res in clock.probes:
        (t0, r0, i0, c0), (t2, r2, _, _) = res["as is"], res["taken out"]
        t1, r1, _, c1 = res["rebuilt"]
        print(f"  at {stress:.2f} MPa (past {level:g}): as is {t0:.1f} ns a particle-step "
              f"({r0} bond rows, {i0} intact, {c0} candidates); out of reach taken out "
              f"{t2:.1f} ({r2} rows): {t2 / t0:.2f} of it; rebuilt {t1:.1f} "
              f"({r1} rows, {c1} candidates): {t1 / t0:.2f} of it")
    if a.bench:
        from dem_size.batch.estimate import packing_file
        csv = str(packing_file(spec, study.material, a.cache_dir))
        b = bench(csv, n, a.threads)
        print(f"  bench_throughput.py on the same packing, {a.threads} thread(s): "
              f"{b['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s median "
              f"({1e9 / b['particle_steps_per_s']:.1f} ns a particle-step; "
              f"{b['bonds']} bonds, {b['contact_candidates']} contact candidates)")


if __name__ == "__main__":
    main()
