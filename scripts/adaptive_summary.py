"""The adaptive loading rate against today's defaults (issue 17): one table of
every case that `bench_accuracy.py --adaptive` measured, with the target.

For each case (a CSV of benchmarks/adaptive/): the reference's two levels and
their changes (how far the reference itself is resolved), today's defaults and
each adaptive point: steps (and their share of the defaults'), wall time, the
errors in peak stress, peak strain and post-peak slope, and whether the point
meets the target (at most half the defaults' steps, at most 2 % in peak stress
and 5 % in peak strain and post-peak slope; for the defaults: whether their
errors are within it). The chord modulus's error is shown too. The reference
rows give the changes from 480 to 960 transits in peak stress / peak strain /
post-peak slope. Example:

    python scripts/adaptive_summary.py benchmarks/adaptive/*.csv
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

DEFAULTS = "transits_to_peak=240 elastic_rate_factor=4 dt_safety=1"
TARGET = {"steps": 0.5, "err_peak_stress": 0.02, "err_peak_strain": 0.05,
          "err_post_peak_slope": 0.05}


def number(text: str):
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def rows_of(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: number(v) for k, v in r.items()} for r in csv.DictReader(f)]


def pct(v) -> str:
    return f"{100 * v:.2f} %" if isinstance(v, float) else ""


def accurate(row: dict) -> bool:
    """Within the target's errors (2 % / 5 % / 5 %)."""
    return all(isinstance(row.get(k), float) and row[k] <= TARGET[k]
               for k in TARGET if k != "steps")


def meets(row: dict, default_steps: float) -> bool:
    return row["steps"] <= TARGET["steps"] * default_steps and accurate(row)


def table(path: Path) -> tuple[list[str], list[bool]]:
    rows = rows_of(path)
    default = next((r for r in rows if r["point"] == DEFAULTS), None)
    if default is None:
        return [f"{path.stem}: no defaults' point"], []
    n = default["steps"]
    out = [f"### {path.stem}", "",
           "| point | steps | of defaults | wall s | peak MPa | peak stress | peak strain "
           "| post-peak slope | modulus | target |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    verdicts = []
    for r in rows:
        name = r["point"]
        if name.startswith("reference refinement:"):
            tr = name.split("transits_to_peak=")[1].split()[0]
            change = ("" if not isinstance(r.get("change_from_coarser"), float) else
                      f"change {pct(r['change_from_coarser'])} / {pct(r['change_peak_strain'])}"
                      f" / {pct(r['change_post_peak_slope_gpa'])}")
            out.append(f"| ref: {tr} transits, elastic x1 | {int(r['steps']):,} | "
                       f"{r['steps'] / n:.2f} | {r['wall_s']:.1f} | {r['peak_stress_mpa']:.2f} "
                       f"| {change} | | | | |")
            continue
        adaptive = r.get("rate") == "adaptive"
        label = (f"adaptive, tol {r['unbalanced_force_tolerance']:g}, floor "
                 f"{r['min_rate_factor']:g}" if adaptive else
                 "defaults (240 transits, elastic x4)" if name == DEFAULTS else name)
        ok = meets(r, n)
        if adaptive:
            verdicts.append(ok)
            verdict = "meets" if ok else "misses"
        else:  # the defaults' own accuracy
            verdict = "errors within" if accurate(r) else "errors over"
        out.append(f"| {label} | {int(r['steps']):,} | {r['steps'] / n:.2f} | "
                   f"{r['wall_s']:.1f} | {r['peak_stress_mpa']:.2f} | "
                   f"{pct(r.get('err_peak_stress'))} | {pct(r.get('err_peak_strain'))} | "
                   f"{pct(r.get('err_post_peak_slope'))} | {pct(r.get('err_modulus'))} | "
                   f"{verdict} |")
    return out, verdicts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", nargs="+", type=Path)
    args = ap.parse_args(argv)
    every_case = True
    for path in args.csv:
        lines, verdicts = table(path)
        print("\n".join(lines) + "\n")
        every_case &= any(verdicts)
    print("an adaptive point meets the target on every case:", "yes" if every_case else "no")
    return 0


if __name__ == "__main__":
    sys.exit(main())
