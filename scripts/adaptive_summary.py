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

With ``--over-seeds``, the CSVs are one case's measurement on several packings
(named CASE_sSEED.csv, as `bench_accuracy.py --adaptive --seed SEED` is run in
benchmarks/adaptive/seeds/): each point is paired with the 960-transit
reference on the same packing, and its signed errors (point / reference - 1)
are averaged over the packings, with their standard error. The mean is the
rate's systematic error; one run's error adds the packing's own chaotic
scatter, which no loading rate removes (the reference itself is one such run).
The verdict takes the mean signed errors against 2 % / 5 % / 5 % and the mean
steps against half the defaults'. It is marked * where the packings do not
resolve it: a pass with a bound within two standard errors of its mean, or a
miss whose every failing figure lies within two standard errors of its bound
(a miss on the steps, which are exact, is never marked):

    python scripts/adaptive_summary.py --over-seeds benchmarks/adaptive/seeds/*.csv
    python scripts/adaptive_summary.py --over-seeds --reference-transits 1920 \
        benchmarks/adaptive/seeds/d30_hd2_s*.csv benchmarks/adaptive/seeds/d50_hd2_s*.csv

Beside an adaptive point's verdict it prints its rate factor at the peak: the
mean over the 21 samples about each run's peak, from the .npz beside its CSV.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import statistics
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


FIGURES = (("peak_stress_mpa", "err_peak_stress"), ("peak_strain", "err_peak_strain"),
           ("post_peak_slope_gpa", "err_post_peak_slope"), ("modulus_gpa", None))


def mean_se(values: list[float]) -> tuple[float, float]:
    """Mean and its standard error (NaN for one value)."""
    m = statistics.fmean(values)
    se = statistics.stdev(values) / math.sqrt(len(values)) if len(values) > 1 else math.nan
    return m, se


def signed(v: float) -> str:
    return f"{100 * v:+.2f}"


# a fixed-rate reference level: "transits_to_peak=N elastic_rate_factor=1 dt_safety=1",
# as the refinement writes it or as a point appended with --point
REFERENCE = re.compile(r"(?:reference refinement: )?transits_to_peak=(\d+) "
                       r"elastic_rate_factor=1 dt_safety=1")


def rate_near_peak(npz: Path, point: str, half: int = 10) -> float:
    """The mean rate factor of an adaptive run over the samples within ``half``
    of its peak's (its curve in the .npz beside its CSV); NaN without one."""
    import numpy as np

    if not npz.exists():
        return math.nan
    z = np.load(npz)
    if f"{point}|rate_factor" not in z.files:
        return math.nan
    stress, f = z[f"{point}|stress_mpa"], z[f"{point}|rate_factor"]
    n = min(len(stress), len(f))
    i = int(np.argmax(stress[:n]))
    return float(np.mean(f[max(0, i - half):i + half + 1]))


def over_seeds(paths: list[Path], reference: int = 960) -> tuple[list[str], bool]:
    """The table of one case over several packings (see the module's doc),
    against the fixed-rate level of ``reference`` transits."""
    runs, files = {}, {}
    for path in paths:
        m = re.fullmatch(r"(.+)_s(\d+)", path.stem)
        if m is None:
            raise SystemExit(f"{path}: not named CASE_sSEED.csv")
        runs.setdefault(m.group(1), {})[int(m.group(2))] = {r["point"]: r for r in rows_of(path)}
        files[m.group(1), int(m.group(2))] = path
    out, every_case = [], True
    for case, by_seed in sorted(runs.items()):
        seeds = sorted(by_seed)
        refs = {int(m.group(1)): p for p in by_seed[seeds[0]]
                if (m := REFERENCE.fullmatch(p))}
        if reference not in refs or len(refs) < 2 or DEFAULTS not in by_seed[seeds[0]]:
            raise SystemExit(f"{case}: seed {seeds[0]} lacks the {reference}-transit "
                             "reference, another level or the defaults' point (made with "
                             "--levels 1 or --reference-npz?)")
        fine = refs[reference]
        others = [refs[k] for k in sorted(refs) if k != reference]
        points = [p for p in by_seed[seeds[0]] if p not in refs.values()]
        missing = [(s, p) for s in seeds for p in [fine] + others + points if p not in by_seed[s]]
        if missing:
            raise SystemExit(f"{case}: seed {missing[0][0]} lacks the point {missing[0][1]!r}")
        default_steps = statistics.fmean(by_seed[s][DEFAULTS]["steps"] for s in seeds)
        out += [f"### {case}: {len(seeds)} packings (seeds {', '.join(map(str, seeds))})", "",
                f"mean signed error against the {reference}-transit reference on the same "
                "packing, % (+- standard error over the packings); mean |error| of one run in "
                "brackets; * : the packings do not resolve the verdict (a pass with a bound "
                "within two standard errors of its mean, or a miss whose every failing figure "
                "is); rate factor: an adaptive run's mean over the 21 samples about its peak "
                "(the fixed rate's is 1 there), its range over the packings", "",
                "| point | steps (mean) | of defaults | peak stress | peak strain "
                "| post-peak slope | modulus | target | rate factor at the peak |",
                "|---|---:|---:|---:|---:|---:|---:|---|---:|"]
        verdicts = []
        for name in others + points:
            steps = statistics.fmean(by_seed[s][name]["steps"] for s in seeds)
            steps_ok = steps <= TARGET["steps"] * default_steps
            cells, within, over = [], [], []  # each bound's margin against 2 standard errors
            for col, err in FIGURES:
                e = [by_seed[s][name][col] / by_seed[s][fine][col] - 1.0 for s in seeds]
                m, se = mean_se(e)
                one = statistics.fmean(abs(v) for v in e)
                cells.append(f"{signed(m)} +- {100 * se:.2f} [{100 * one:.2f}]")
                if err is not None:
                    near = abs(abs(m) - TARGET[err]) <= 2.0 * se
                    (within if abs(m) <= TARGET[err] else over).append(near)
            ok = steps_ok and not over
            # unresolved: a pass with a bound within two standard errors, or a miss
            # whose every failing figure is within them (the steps are exact)
            close = any(within) if ok else (steps_ok and all(over))
            r = by_seed[seeds[0]][name]
            rate = ""
            if name in others:
                label = f"ref: {REFERENCE.fullmatch(name).group(1)} transits, against {reference}"
                verdict = ""
            elif r.get("rate") == "adaptive":
                label = (f"adaptive, tol {r['unbalanced_force_tolerance']:g}, floor "
                         f"{r['min_rate_factor']:g}")
                verdict = ("meets" if ok else "misses") + (" *" if close else "")
                verdicts.append(ok)
                f = [rate_near_peak(files[case, s].with_suffix(".npz"), name) for s in seeds]
                f = [v for v in f if math.isfinite(v)]
                rate = f"{min(f):.2f}-{max(f):.2f}" if f else ""
            else:
                label = "defaults" if name == DEFAULTS else name
                verdict = ""
            out.append(f"| {label} | {steps:,.0f} | {steps / default_steps:.2f} | "
                       + " | ".join(cells) + f" | {verdict} | {rate} |")
        out.append("")
        every_case &= any(verdicts)
    return out, every_case


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", nargs="+", type=Path)
    ap.add_argument("--over-seeds", action="store_true",
                    help="the CSVs are CASE_sSEED.csv: means over the packings of each case")
    ap.add_argument("--reference-transits", type=int, default=960, metavar="N",
                    help="--over-seeds: the fixed-rate level the errors are taken against "
                         "(default 960; 1920 where that level was appended with --point)")
    args = ap.parse_args(argv)
    if args.over_seeds:
        lines, every_case = over_seeds(args.csv, args.reference_transits)
        print("\n".join(lines))
        print("an adaptive point meets the target (mean errors) on every case:",
              "yes" if every_case else "no")
        return 0
    every_case = True
    for path in args.csv:
        lines, verdicts = table(path)
        print("\n".join(lines) + "\n")
        every_case &= any(verdicts)
    print("an adaptive point meets the target on every case:", "yes" if every_case else "no")
    return 0


if __name__ == "__main__":
    sys.exit(main())
