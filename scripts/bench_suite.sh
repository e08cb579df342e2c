#!/usr/bin/env bash
# The throughput figures of BENCHMARKS.md: the reference packing on 1 and 2
# threads, three sizes spanning 10x on 1 thread, and the largest on 2 threads.
set -euo pipefail
cd "$(dirname "$0")/.."
P=${PACKING:-benchmarks/data/cylinder_d50_h100_r1.5mm.csv}
OUT=${OUT:-benchmarks/throughput.jsonl}
: > "$OUT"
run() { python scripts/bench_throughput.py --packing "$P" --json "$@" | tee -a "$OUT"; }
run --tile 1 --steps 500 --repeats 15 --threads 1
run --tile 1 --steps 500 --repeats 15 --threads 2
run --tile 3 --steps 200 --repeats 15 --threads 1
run --tile 10 --steps 60 --repeats 15 --threads 1
run --tile 10 --steps 60 --repeats 15 --threads 2
python scripts/bench_scaling.py --json | tee benchmarks/scaling.json
python scripts/bench_threads.py --json | tee benchmarks/threads.json
