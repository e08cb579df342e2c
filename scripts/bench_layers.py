#!/usr/bin/env python
"""Numba threading layers on 1 and 2 threads, on an idle core and beside a busy one.

Times the packing of the 900-sphere cylinder of tests/test_generate.py
(`pack_cylinder(24 mm, 20 mm, SMALL, seed=11)`) in a fresh process per case,
with NUMBA_THREADING_LAYER set to the layer under test, on 1 thread, on 2
threads, and on 2 threads while a busy loop (`python -c "while True: pass"`)
holds one core. A case that takes longer than --timeout seconds is killed and
reported as "> timeout". The column "auto" is the default of this project
(`threads=None`: the free cores, the chunk count and the start-up probe of
dem_size.threads decide), beside the busy loop. Prints, per case, the seconds,
numba.threading_layer() as the worker saw it, the threads it used and the
1-minute load average (`uptime`) just before the case started: the machine is
shared, so "idle" means "no busy loop of ours", not an idle machine.

    python scripts/bench_layers.py [--layers omp,omp-spin,tbb,workqueue] [--timeout 60] [--json]

"omp" is OpenMP as dem_size sets it up (OMP_WAIT_POLICY=PASSIVE: idle threads
sleep); "omp-spin" is GNU OpenMP's own default (idle threads spin a while).

A layer that cannot load (tbb without libtbb) is reported as unavailable. The
pip wheel of tbb puts libtbb in <venv>/lib, which the loader does not search:
this script adds it to LD_LIBRARY_PATH of the workers.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = (("1 thread, idle", "1", False), ("2 threads, idle", "2", False),
         ("2 threads, other core busy", "2", True), ("auto, other core busy", "auto", True))


def worker(threads: str) -> None:
    """Warm the kernels on 1 thread, then time the packing; print one JSON line."""
    import numba

    from dem_size.batch.execute import warm_kernels
    from dem_size.config import Grading
    from dem_size.core import Simulation
    from dem_size.specimen.generate import pack_cylinder

    warm_kernels()
    small = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                    aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))
    used = set()
    run = Simulation.run

    def spy(self, n):  # the thread count each Simulation settled on
        run(self, n)
        used.add(self.threads)
    Simulation.run = spy
    t0 = time.perf_counter()
    pk, _ = pack_cylinder(0.024, 0.02, small, seed=11,
                          threads=None if threads == "auto" else int(threads))
    seconds = time.perf_counter() - t0
    print(json.dumps({"seconds": seconds, "layer": numba.threading_layer(), "n": len(pk.radius),
                      "threads_used": sorted(used), "checksum": float(pk.x.sum())}))


def load1() -> float:
    return os.getloadavg()[0]


def case(layer: str, threads: str, busy: bool, timeout: float) -> dict:
    env = dict(os.environ, NUMBA_THREADING_LAYER=layer.split("-")[0])
    env.pop("OMP_WAIT_POLICY", None)  # omp: dem_size's default, PASSIVE
    if layer == "omp-spin":  # GNU OpenMP's own default (libgomp warns about the empty value)
        env["OMP_WAIT_POLICY"] = ""
    env["LD_LIBRARY_PATH"] = os.pathsep.join(
        p for p in (str(Path(sys.prefix) / "lib"), os.environ.get("LD_LIBRARY_PATH")) if p)
    loop = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
    try:
        if loop:
            time.sleep(1.0)
        out = {"load_1min": load1()}
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, __file__, "--worker", threads], env=env,
                                  capture_output=True, text=True, timeout=timeout, cwd=ROOT)
        except subprocess.TimeoutExpired:
            return {**out, "seconds": None, "note": f"> {timeout:g} (killed)",
                    "wall_s": time.perf_counter() - t0}
    finally:
        if loop:
            loop.kill()
            loop.wait()
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return {**out, "seconds": None, "note": f"failed: {last[:100]}"}
    return {**out, **json.loads(proc.stdout.strip().splitlines()[-1])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--layers", default="omp,omp-spin,tbb,workqueue")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds before a case is killed")
    ap.add_argument("--cases", default=",".join(str(i) for i in range(len(CASES))),
                    help="indices into the cases (0: 1 thread idle, 1: 2 idle, 2: 2 busy, 3: auto busy)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.worker)
        return 0
    rows = []
    for layer in args.layers.split(","):
        for i in (int(c) for c in args.cases.split(",")):
            label, threads, busy = CASES[i]
            r = {"layer_requested": layer, "case": label, **case(layer, threads, busy, args.timeout)}
            rows.append(r)
            if args.json:
                print(json.dumps(r), flush=True)
            else:
                secs = f"{r['seconds']:.1f} s" if r.get("seconds") is not None else r["note"]
                print(f"{layer:9s} | {label:27s} | {secs:>16s} | layer {r.get('layer', '-'):9s} | "
                      f"threads {r.get('threads_used', '-')} | load {r['load_1min']:.2f}",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
