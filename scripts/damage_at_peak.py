"""How much of a cylinder's bond network has broken when it reaches its peak: the
share of its bonds broken by 50 %, 90 % and 100 % of the peak stress on the way
up (the first sample at or above that stress), the share of those broken in
shear, and the share broken by the end of the run, for the runs of results
folders; with --by-group, the means per (diameter, aspect ratio, friction,
folder). A peak reached after a small, local share of breaks can depend on the
specimen's size; one reached after breaking a third of all bonds, spread evenly,
is a bulk limit state (docs/calibration.md, "The bonds' softening and the
diameter").

    python scripts/damage_at_peak.py results/soft_base results/soft4 [--by-group]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dem_size.core.kernels import BOND_BROKEN_SHEAR
from dem_size.store.runfile import read_run
from failure_zone import run_files

LEVELS = (0.5, 0.9, 1.0)


def damage_at_peak(run: dict) -> dict:
    """The shares of a run's bonds broken by each of LEVELS of its peak on the way
    up, the shear share of those broken by the peak, and the share at the end."""
    stress, step = run["stress_mpa"], run["step"]
    peak = int(np.argmax(stress))
    broken = run["breaks"]["step"]
    n = run["attrs"]["n_bonds"]
    out = {}
    for level in LEVELS:
        first = int(np.argmax(stress[:peak + 1] >= level * stress[peak]))
        out[f"broken_{level:g}"] = np.count_nonzero(broken <= step[first]) / n
    by_peak = broken <= step[peak]
    out["shear_share"] = (np.count_nonzero(run["breaks"]["mode"][by_peak] == BOND_BROKEN_SHEAR)
                          / max(1, np.count_nonzero(by_peak)))
    out["broken_end"] = len(broken) / n
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sources", nargs="+", help="results folders or run files")
    p.add_argument("--by-group", action="store_true",
                   help="the means per diameter, aspect ratio, friction and folder")
    a = p.parse_args()
    rows = []
    for source in a.sources:
        for path in run_files([source]):
            run = read_run(path)
            rows.append((Path(source).name, run["attrs"], damage_at_peak(run)))
    rows.sort(key=lambda r: (r[0], str(r[1]["end_friction"]), r[1]["diameter_mm"],
                             r[1]["aspect_ratio"], r[1]["seed"]))
    cols = [f"broken_{level:g}" for level in LEVELS] + ["shear_share", "broken_end"]
    labels = [f"by {100 * level:g} %" for level in LEVELS] + ["shear", "at end"]
    print("# share of the bonds broken by 50 / 90 / 100 % of the peak on the way up, "
          "the share of those by the peak broken in shear, and the share at the end")
    head = f"{'folder':20} {'D':>4} {'H/D':>4} {'mu':>5} "
    if a.by_group:
        groups: dict[tuple, list] = {}
        for folder, attrs, d in rows:
            key = (folder, attrs["diameter_mm"], attrs["aspect_ratio"], str(attrs["end_friction"]))
            groups.setdefault(key, []).append((attrs, d))
        print(head + f"{'runs':>4} {'f MPa':>6} " + " ".join(f"{s:>9}" for s in labels))
        for (folder, dia, ar, mu), members in groups.items():
            peak = np.mean([m[0]["peak_stress_mpa"] for m in members])
            means = [np.mean([m[1][c] for m in members]) for c in cols]
            print(f"{folder:20} {dia:4g} {ar:4g} {mu:>5} {len(members):4d} {peak:6.2f} "
                  + " ".join(f"{v:9.3f}" for v in means))
        return
    print(head + f"{'seed':>4} {'f MPa':>6} {'bonds':>7} " + " ".join(f"{s:>9}" for s in labels))
    for folder, attrs, d in rows:
        print(f"{folder:20} {attrs['diameter_mm']:4g} {attrs['aspect_ratio']:4g} "
              f"{attrs['end_friction']!s:>5} {attrs['seed']:4d} {attrs['peak_stress_mpa']:6.2f} "
              f"{attrs['n_bonds']:7d} " + " ".join(f"{d[c]:9.3f}" for c in cols))


if __name__ == "__main__":
    main()
