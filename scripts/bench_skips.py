"""What a scene skips, and what each skip saves (issue 6).

The same compression run (one cached packing, the default material; the
loading rate and time step of BENCHMARKS.md's figures, those before issue 6,
unless given) with and without each piece of work that the code leaves out
where the scene does not need it. The "without" runs switch a skip off from
this script only (a Simulation subclass handed to the test protocol as its
``simulation=``); nothing in the package changes. With and without alternate, ``--repeats`` times each (once for
the two slowest), and their medians are compared:

  verlet      the neighbour list is rebuilt only when a particle or a platen has
              moved half the skin; without: rebuilt at every step
  candidates  platen contacts are checked only for particles within a skin of
              the ends; without: every particle (against the platen of its
              half), every step
  frictionless  no tangential history for frictionless platens (end friction
              0); without: the history is kept at end friction 1e-300
  diagnostics the curve, the break counts, the energies and the stability check
              only every output interval; without: at every step
  stop        the run stops once the stress has fallen to half the peak;
              without: it runs to the strain limit (0.01)
  packing     the packing comes from the cache; without: it is made again
  skin        (a speed knob, not a skip) the same run with Verlet skins of 0.1,
              0.3, 0.6 and 1.0 times the smallest radius, alternating runs
  broken      broken bonds leave the bond loop at a rebuild (their pairs then
              in the neighbour list like any contact); without: they stay in
              the loop, evaluated as contacts there

Example (about 25 minutes on 2 shared cores, D = 30 mm; --only picks items):

    python scripts/bench_skips.py --diameter-mm 30 --repeats 3
    python scripts/bench_skips.py --only verlet stop --transits 160 --dt-safety 1 \
        --elastic-rate-factor 4
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time

import numpy as np

from dem_size.config import load_material
from dem_size.core import Simulation
from dem_size.experiment.compression import Loading, run_compression
from dem_size.specimen.cache import cached_packing


class AllCandidates(Simulation):
    """Checks every particle against a platen (after the time step is set, so
    that it is the same as the normal run's)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._check_all = True
        self.rebuild()

    def rebuild(self):
        super().rebuild()
        if getattr(self, "_check_all", False):
            # each particle against the platen of its half: the two platens share
            # one tangential-history slot per particle
            lower = self.x[:, 2] < 0.5 * (self.platen_z_bottom
                                          + self.platen_z_top)
            self.bottom_candidates = np.flatnonzero(lower)
            self.top_candidates = np.flatnonzero(~lower)


class KeepBroken(Simulation):
    """Leaves the broken bonds in the bond loop, evaluated as contacts there."""

    compact_fraction = math.inf


class RebuildEveryStep(Simulation):
    """The step kernel sees a half-skin of zero, so that any motion asks for a
    rebuild; the rebuild itself still uses the full skin."""

    _zero_skin = False

    @property
    def skin(self):
        return 0.0 if self._zero_skin else self._skin

    @skin.setter
    def skin(self, value):
        self._skin = value

    def _run(self, n_steps):
        self._zero_skin = True
        try:
            super()._run(n_steps)
        finally:
            self._zero_skin = False

    def rebuild(self):
        zero, self._zero_skin = self._zero_skin, False
        try:
            super().rebuild()
        finally:
            self._zero_skin = zero


def timed_run(packing, d, prm, loading, threads, simulation=Simulation):
    """Wall time and result of one run on the given Simulation class."""
    t0 = time.perf_counter()
    res = run_compression(packing, prm, loading, threads=threads, diameter=d,
                          simulation=simulation)
    return time.perf_counter() - t0, res


def step_time(sim: Simulation, steps: int, repeats: int = 3) -> float:
    """Median seconds per step over ``repeats`` blocks of ``steps``."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run(steps)
        out.append((time.perf_counter() - t0) / steps)
    return statistics.median(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--diameter-mm", type=float, default=30.0)
    ap.add_argument("--aspect-ratio", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3,
                    help="alternating runs with and without a skip (medians)")
    # the settings of the figures in BENCHMARKS.md: the defaults before issue 6
    ap.add_argument("--transits", type=float, default=40.0, help="transits to the peak")
    ap.add_argument("--dt-safety", type=float, default=0.5)
    ap.add_argument("--elastic-rate-factor", type=float, default=1.0)
    ap.add_argument("--only", nargs="*", default=None, help="run only these items")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON lines too")
    args = ap.parse_args(argv)
    d = args.diameter_mm * 1e-3
    numerics = {"numerics.dt_safety": args.dt_safety}
    mat = load_material(None, numerics)
    prm = mat.model_parameters()
    packing, record = cached_packing(d, args.aspect_ratio * d, mat.grading(), args.seed)
    want = lambda item: args.only is None or item in args.only  # noqa: E731
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    def loading(**kw):
        return Loading(transits_to_peak=args.transits,
                       elastic_rate_factor=args.elastic_rate_factor, **kw)

    base = loading()
    run_compression(packing, prm, Loading(transits_to_peak=1.0), threads=args.threads,
                    diameter=d)  # compile, untimed
    rows = []

    def add(item, without, with_, note=""):
        rows.append({"item": item, "without_s": without, "with_s": with_,
                     "speed_up": without / with_, "note": note})
        log(f"{item}: without {without:.2f}, with {with_:.2f}, x{without / with_:.2f} {note}")

    def pair(without, with_, repeats):
        """Medians of alternating runs, so that both see the machine's phases;
        each argument returns (wall, result)."""
        a, b = [], []
        for _ in range(repeats):
            a.append(without())
            b.append(with_())
        return (statistics.median(w for w, _ in a), statistics.median(w for w, _ in b),
                a[-1][1], b[-1][1])

    plain = lambda loading=base, p=prm, **kw: (  # noqa: E731
        lambda: timed_run(packing, d, p, loading, args.threads, **kw))
    same = lambda r, s: abs(r.attrs["peak_stress_mpa"] / s.attrs["peak_stress_mpa"] - 1)  # noqa
    n = args.repeats
    if want("verlet"):
        w0, w1, r0, r1 = pair(plain(simulation=RebuildEveryStep), plain(), 1)
        add("verlet", w0, w1, f"peak differs by {same(r0, r1):.1e}")
    if want("candidates"):
        w0, w1, r0, r1 = pair(plain(simulation=AllCandidates), plain(), n)
        add("candidates", w0, w1, f"peak differs by {same(r0, r1):.1e}")
    if want("frictionless"):
        w0, w1, r0, r1 = pair(plain(loading(end_friction=1e-300)),
                              plain(loading(end_friction=0.0)), n)
        add("frictionless", w0, w1, "end friction 1e-300 against 0")
    if want("diagnostics"):
        w0, w1, r0, r1 = pair(plain(loading(samples_to_peak=10 ** 9)), plain(), n)
        add("diagnostics", w0, w1, f"every step against every {r1.attrs['output_interval_steps']}"
            f"; peak differs by {same(r0, r1):.1e}")
    if want("stop"):
        w0, w1, r0, r1 = pair(plain(loading(stop_fraction=1e-9)), plain(), 1)
        add("stop", w0, w1, f"{r0.attrs['steps']} steps against {r1.attrs['steps']}")
    if want("packing"):
        with tempfile.TemporaryDirectory() as tmp:
            cached_packing(0.01, 0.01, mat.grading(), 0, tmp)  # compile the packer, untimed
            t0 = time.perf_counter()
            cached_packing(d, args.aspect_ratio * d, mat.grading(), args.seed, tmp)
            miss = time.perf_counter() - t0
            t0 = time.perf_counter()
            cached_packing(d, args.aspect_ratio * d, mat.grading(), args.seed, tmp)
            hit = time.perf_counter() - t0
        add("packing", miss, hit, "making the packing against reading it from the cache")
    if want("skin"):
        skins = (0.1, 0.3, 0.6, 1.0)
        times = {k: [] for k in skins}
        for _ in range(n):
            for k in skins:
                p = load_material(None, {**numerics, "numerics.verlet_skin_ratio": k}
                                  ).model_parameters()
                times[k].append(timed_run(packing, d, p, base, args.threads)[0])
        t_default = statistics.median(times[prm.verlet_skin_ratio])
        for k in skins:
            if k != prm.verlet_skin_ratio:
                add(f"skin {k:g}", statistics.median(times[k]), t_default,
                    f"against skin {prm.verlet_skin_ratio:g}; same results")
    if want("broken"):
        w0, w1, r0, r1 = pair(plain(simulation=KeepBroken), plain(), n)
        add("broken", w0, w1, f"{len(r1.breaks['step'])} of {r1.attrs['n_bonds']} "
            f"bonds broken at the end, {r1.attrs['bond_compactions']} compactions; "
            f"peak differs by {same(r0, r1):.1e}")
    print(f"\n{packing.x.shape[0]} particles, D = {args.diameter_mm:g} mm, "
          f"{args.threads} thread(s); medians of {args.repeats} alternating runs")
    print("| skip | without | with | speed-up | note |\n|---|---:|---:|---:|---|")
    for r in rows:
        unit = "s"
        print(f"| {r['item']} | {r['without_s']:.2f} {unit} | {r['with_s']:.2f} {unit} | "
              f"{r['speed_up']:.2f} | {r['note']} |")
    if args.json:
        for r in rows:
            print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
