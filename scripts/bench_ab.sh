#!/bin/bash
# Throughput of an older commit against this tree, interleaved, one thread.
#   bash scripts/bench_ab.sh [REV (default 5c36843)] [ROUNDS (default 3)]
# Each round runs scripts/bench_throughput.py from the old tree (a git worktree
# in /tmp) and from this one, each with its own NUMBA_CACHE_DIR, so both see
# the same phases of a shared machine. Run with this project's venv active.
set -euo pipefail
rev=${1:-5c36843}
rounds=${2:-3}
here=$(cd "$(dirname "$0")/.." && pwd)
old=/tmp/dem-size-ab-$rev
[ -d "$old" ] || git -C "$here" worktree add -q "$old" "$rev"
for round in $(seq "$rounds"); do
  for dir in "$old" "$here"; do
    side=$([ "$dir" = "$old" ] && echo "$rev" || echo "this tree")
    out=$(cd "$dir" && PYTHONPATH="$dir" NUMBA_CACHE_DIR="/tmp/dem-size-ab-cache-$(basename "$dir")" \
          python scripts/bench_throughput.py --steps 500 --repeats 5 --threads 1 --json | tail -1)
    echo "$side, round $round, $(uptime | sed 's/.*load/load/'): $out"
  done
done
