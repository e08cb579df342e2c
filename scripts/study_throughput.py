#!/usr/bin/env python
"""Throughput inside a study, from its results folder: where each run's time went
and how many particle-steps per second per core the study achieved.

    python scripts/study_throughput.py results/quick [--cores K] [--bench]

Per run: particles x steps over the loading seconds (the DEM steps alone) and
over the run's wall seconds, and its phases (packing, bonding, loading,
sampling, writing: the time_*_s attributes of its run file; empty for files
written before they were recorded), then the phases summed over the study.
The study's particle-steps per second per core: the sum of particles x steps
over the study's wall time times the cores. The wall time is taken two ways:
the union of the runs' intervals (their time_start_unix_s .. time_end_unix_s:
the time runs were in flight) and run.log's invocations of `dem-size run` (from
the line that announces the runs to the one that counts them: the kernels'
warm-up, the writing of the last file and the summary included). The cores:
--cores, else what run.log says the last invocation used (processes x threads
per run), else this machine's. With --bench, `scripts/bench_throughput.py`
runs on one thread on the packing of the run whose particle count is nearest
the mean (from the packing cache), and the ratio is printed beside it.

    python scripts/study_throughput.py results/X --cores 1 --bench-log benches.jsonl

With --bench-log, the bench is the one that ran *during* the study: a file of
`bench_throughput.py --json` lines (their `time_unix_s`), written by a loop
of it on the core the study left free (a study of one worker on a machine
of two). Only the benches that ran wholly within the runs' interval (from
the first start to the last end) count; their
median, quartiles and range are printed, and the study per core and its
loading alone over their median (and the study over their mean and harmonic
mean). The same machine at the same time: a
machine whose speed drifts within the hour (BENCHMARKS.md) moves both alike.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

import yaml

from dem_size.store.runfile import read_attrs
from dem_size.store.summary import collect

PHASES = ("packing", "bonding", "loading", "sampling", "writing")
BENCH = Path(__file__).resolve().parent / "bench_throughput.py"
LOG_TIME = "%Y-%m-%d %H:%M:%S"


def union_seconds(intervals: list[tuple[float, float]]) -> float:
    """The length of the union of [start, end] intervals [s]."""
    total, reach = 0.0, -math.inf
    for start, end in sorted(intervals):
        if end <= reach:
            continue
        total += end - max(start, reach)
        reach = end
    return total


def log_invocations(log: Path) -> list[dict]:
    """The invocations of `dem-size run` in run.log that ran something: start and
    end (seconds since the epoch, local time as logged), processes and threads."""
    out, current = [], None
    if not log.exists():
        return out
    for line in log.read_text().splitlines():
        stamp = line[:19]
        try:
            t = time.mktime(time.strptime(stamp, LOG_TIME))
        except ValueError:
            continue
        m = re.search(r"\d+ to run on local pool of (\d+) process\(es\), (\d+) thread", line)
        if m:
            current = {"start": t, "processes": int(m[1]), "threads": int(m[2])}
            continue
        m = re.search(r"\d+ to run on (\S+), (\d+) thread", line)
        if m and " runs, " in line:
            current = {"start": t, "processes": None, "threads": int(m[2])}
            continue
        if current and re.search(r": \d+ done, \d+ failed, \d+ missing", line):
            current["end"] = t
            out.append(current)
            current = None
    return out


def packing_file(results: Path, row) -> str | None:
    """The packing CSV a run used (its config's specimen.packing), if it still exists."""
    try:
        config = yaml.safe_load(read_attrs(results / row["file"]).get("config", ""))
        path = config["specimen"]["packing"]
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return None
    return path if path and Path(path).exists() else None


def bench(packing: str, n: int) -> dict:
    """bench_throughput.py on one thread on ``packing`` (its JSON)."""
    steps = int(max(200, min(2000, 2e7 / max(n, 1))))
    cmd = [sys.executable, str(BENCH), "--packing", packing, "--threads", "1", "--steps",
           str(steps), "--repeats", "3", "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def bench_log(path: Path, done, per_core: float) -> None:
    """--bench-log: the benches of ``path`` (bench_throughput.py --json lines)
    that ran wholly within the study's runs' interval, against the study."""
    spans = [(a, b) for a, b in zip(done["time_start_unix_s"], done["time_end_unix_s"])
             if math.isfinite(a) and math.isfinite(b)]
    if not spans:
        print("bench log: no run records its start and end")
        return
    t0, t1 = min(a for a, _ in spans), max(b for _, b in spans)
    rates, sizes = [], set()
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        b = json.loads(line)
        # (a log written before bench_throughput.py stamped its times holds the
        # start its loop stamped as t_unix)
        start = b.get("time_start_unix_s", b.get("t_unix"))
        end = b.get("time_unix_s")
        if ((start is None or start >= t0) and (end is None or end <= t1)
                and (start is not None or end is not None)):
            rates.append(b["particle_steps_per_s"])
            sizes.add(b["particles"])
    if not rates:
        print(f"bench log {path}: no bench ran within the runs' interval")
        return
    rates.sort()
    med = statistics.median(rates)
    q1, _, q3 = (statistics.quantiles(rates, n=4, method="inclusive") if len(rates) > 1
                 else (med, med, med))
    load = done["time_loading_s"]
    loading = (float(done.loc[load.notna(), "work"].sum()) / float(load.sum())
               if load.notna().any() else math.nan)
    size = (f"{sizes.pop()} particles" if len(sizes) == 1
            else f"MIXED SIZES {sorted(sizes)}: the ratio is not of one packing")
    print(f"bench log {path}: {len(rates)} benches ({size}) within the runs' interval, "
          f"medians {med / 1e6:.2f} M particle-steps/s (quartiles {q1 / 1e6:.2f}-"
          f"{q3 / 1e6:.2f}, range {rates[0] / 1e6:.2f}-{rates[-1] / 1e6:.2f}); the study "
          f"per core over their median: {100 * per_core / med:.0f} %, its loading alone: "
          f"{100 * loading / med:.0f} %; over their mean / harmonic mean (the time-weighted "
          f"one): {100 * per_core / statistics.fmean(rates):.0f} / "
          f"{100 * per_core / statistics.harmonic_mean(rates):.0f} %")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", type=Path, help="a results folder (summary.csv, runs/, run.log)")
    ap.add_argument("--cores", type=int, help="cores the study ran on (default: from run.log)")
    ap.add_argument("--bench", action="store_true",
                    help="run bench_throughput.py at the mean particle count, beside it")
    ap.add_argument("--bench-log", type=Path, metavar="JSONL",
                    help="bench_throughput.py --json lines written beside the study: the "
                         "ratio against those that ran during it")
    args = ap.parse_args(argv)
    if args.cores is not None and args.cores < 1:
        ap.error(f"--cores must be >= 1, got {args.cores}")
    try:
        table = collect(args.results)
    except Exception as exc:  # noqa: BLE001 - one line for a folder that is not one
        print(f"error: {exc}", file=sys.stderr)
        return 2
    done = table[table["status"] == "done"].copy()
    if done.empty:
        print(f"error: {args.results}: no finished runs", file=sys.stderr)
        return 2
    done["work"] = done["n_particles"].astype(float) * done["steps"].astype(float)
    invocations = log_invocations(args.results / "run.log")
    cores = args.cores
    where = "--cores"
    if cores is None and invocations and invocations[-1]["processes"]:
        cores = invocations[-1]["processes"] * invocations[-1]["threads"]
        where = (f"run.log: {invocations[-1]['processes']} process(es) x "
                 f"{invocations[-1]['threads']} thread(s)")
    if cores is None:
        cores, where = os.cpu_count() or 1, "this machine's cores"

    print(f"{args.results}: {len(done)} runs done of {len(table)}; {cores} cores ({where})")
    head = (f"{'run_id':16} {'particles':>9} {'steps':>7} {'wall_s':>8} {'M/s load':>8} "
            f"{'M/s wall':>8} " + " ".join(f"{p + '_s':>10}" for p in PHASES) + f" {'other_s':>8}")
    print(head)
    sums = dict.fromkeys(PHASES, 0.0)
    timed = 0
    for _, r in done.iterrows():
        phases = [r.get(f"time_{p}_s") for p in PHASES]
        known = all(v is not None and math.isfinite(v) for v in phases)
        load = r.get("time_loading_s")
        rate_load = (f"{r['work'] / load / 1e6:8.2f}" if load is not None and math.isfinite(load)
                     and load > 0 else f"{'':>8}")
        # the writing happens in the study's process after the run: not in wall_s
        other = r["wall_s"] - sum(phases[:-1]) if known else math.nan
        cells = " ".join(f"{v:10.2f}" if v is not None and math.isfinite(v) else f"{'':>10}"
                         for v in phases)
        print(f"{r['run_id']:16} {int(r['n_particles']):9d} {int(r['steps']):7d} "
              f"{r['wall_s']:8.1f} {rate_load} {r['work'] / r['wall_s'] / 1e6:8.2f} {cells} "
              + (f"{other:8.2f}" if known else ""))
        if known:
            timed += 1
            for p, v in zip(PHASES, phases):
                sums[p] += v
    total_work = float(done["work"].sum())
    if timed:
        whole = sum(sums.values())
        print(f"phases summed over the {timed} runs that record them: " + ", ".join(
            f"{p} {sums[p]:.1f} s ({100 * sums[p] / whole:.1f} %)" for p in PHASES))
        work_timed = float(done.loc[done["time_loading_s"].notna(), "work"].sum())
        print(f"  loading alone: {work_timed / sums['loading'] / 1e6:.2f} M particle-steps/s per "
              f"run's process")
    else:
        print("no run file records its phases (written before they were)")

    walls = []
    if done["time_start_unix_s"].notna().any():
        spans = [(a, b) for a, b in zip(done["time_start_unix_s"], done["time_end_unix_s"])
                 if math.isfinite(a) and math.isfinite(b)]
        work = float(done.loc[done["time_start_unix_s"].notna(), "work"].sum())
        walls.append(("the runs' intervals (union)", union_seconds(spans), work))
        span = max(b for _, b in spans) - min(a for a, _ in spans)
        if span > union_seconds(spans) + 1.0:  # the study stopped and ran again
            walls.append(("the first start to the last end", span, work))
    if invocations:
        walls.append((f"run.log ({len(invocations)} invocation(s), warm-up included)",
                      sum(i["end"] - i["start"] for i in invocations), total_work))
    print(f"particle-steps: {total_work / 1e9:.3f} G in all")
    per_core = math.nan
    for what, seconds, work in walls:
        rate = work / (seconds * cores) if seconds > 0 else math.nan
        per_core = rate if math.isnan(per_core) else per_core
        print(f"study wall time from {what}: {seconds:.1f} s -> "
              f"{rate / 1e6:.2f} M particle-steps/s per core")
    if not walls:
        print("no wall time: no run records its start and end, and run.log has no finished "
              "invocation")
    if args.bench_log is not None:
        bench_log(args.bench_log, done, per_core)
    if args.bench:
        mean_n = float(done["n_particles"].mean())
        nearest = done.iloc[(done["n_particles"] - mean_n).abs().argsort().iloc[0]]
        packing = packing_file(args.results, nearest)
        if packing is None:
            print(f"bench: the packing of run {nearest['run_id']} is not in the cache; "
                  "no bench run")
        else:
            b = bench(packing, int(nearest["n_particles"]))
            ratio = per_core / b["particle_steps_per_s"]
            print(f"bench_throughput.py on the packing of run {nearest['run_id']} "
                  f"({b['particles']} particles, mean of the study {mean_n:.0f}), 1 thread: "
                  f"{b['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s median "
                  f"({b['best_particle_steps_per_s'] / 1e6:.2f} best); the study per core "
                  f"over it: {100 * ratio:.0f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
