"""Where along the height the runs of results folders broke, and whether their
ends slid apart (dem_size/report/cracks.py `failure_zone`): the share of the
breaks of each time class (before the peak, peak to 80 % post-peak, after) in
each fifth of the height, the larger share of the peak-to-80 % breaks in the
lower or upper 0.4 H (0.40 when spread evenly), and the lateral slip of the
top tenth of the specimen against the bottom tenth at the end of the run
(`cracks.end_slip`: each layer's translation at the axis, its lateral
expansion fitted out).

    python scripts/failure_zone.py results/size_effect results/pass3 [run.h5 ...]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from dem_size.report.cracks import TIME_CLASSES, failure_zone
from dem_size.store.runfile import is_complete, read_run

CLASS_LABELS = ("pre", "pk-80", "post80")
HEAD = f"{'run':16} {'D':>4} {'H/D':>4} {'mu':>5} {'seed':>4} {'f MPa':>6} {'slope':>6}"


def run_files(sources: list[str]) -> list[Path]:
    out = []
    for s in map(Path, sources):
        out += sorted((s / "runs").glob("*.h5")) if s.is_dir() else [s]
    return [p for p in out if is_complete(p)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sources", nargs="+", help="results folders or run files")
    a = p.parse_args()
    rows = []
    for path in run_files(a.sources):
        run = read_run(path)
        zone = failure_zone(run)
        if zone is not None:
            rows.append((run["attrs"], zone))
    rows.sort(key=lambda r: (r[0]["diameter_mm"], str(r[0]["end_friction"]),
                             r[0]["aspect_ratio"], r[0]["seed"]))
    print("# shares of each class's breaks in the fifths of the height, bottom first; classes: "
          + ", ".join(f"{c} = {t}" for c, t in zip(CLASS_LABELS, TIME_CLASSES)))
    print(f"{HEAD} {'class':>6} {'breaks':>7}  {'fifths of the height':^29} "
          f"{'end share':>13} {'slip um':>7}")
    for attrs, zone in rows:
        head = (f"{attrs['run_id']:16} {attrs['diameter_mm']:4g} {attrs['aspect_ratio']:4g} "
                f"{attrs['end_friction']!s:>5} {attrs['seed']:4d} "
                f"{attrs['peak_stress_mpa']:6.2f} "
                f"{attrs.get('post_peak_slope_gpa', math.nan):6.1f}")
        for k, label in enumerate(CLASS_LABELS):
            shares = " ".join(f"{s:5.2f}" for s in zone.shares[k])
            tail = (f" {zone.end_share:6.2f} {zone.end or '-':>6}"
                    f" {zone.end_slip_m * 1e6:7.1f}") if k == 1 else ""
            print(f"{head if k == 0 else '':{len(HEAD)}} {label:>6} {zone.counts[k]:7d}  "
                  f"{shares}{tail}")


if __name__ == "__main__":
    main()
