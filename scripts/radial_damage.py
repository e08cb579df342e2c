"""How the damage of the runs of results folders is spread over the depth below
the mantle (dem_size/report/cracks.py `radial_damage`): the share of each band's
bonds broken by the peak and by 80 % post-peak, in the middle half of the
height (the end faces' layers are `failure_zone`'s), with each band's bonds
per cubic centimetre (the layer's density of bonds against the core's).

    python scripts/radial_damage.py results/pass4 results/pass3 [run.h5 ...]
"""

from __future__ import annotations

import argparse

import numpy as np

from dem_size.report.cracks import radial_damage
from dem_size.store.runfile import read_run
from failure_zone import HEAD, run_files

DEPTH_EDGES_MM = (0.0, 1.25, 2.5, 5.0, 10.0, 20.0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sources", nargs="+", help="results folders or run files")
    p.add_argument("--depths-mm", type=float, nargs="+", default=DEPTH_EDGES_MM,
                   help="the bands' edges in depth below the mantle (the last band runs "
                        "to the axis)")
    a = p.parse_args()
    rows = []
    for path in run_files(a.sources):
        run = read_run(path)
        damage = radial_damage(run, tuple(a.depths_mm))
        if damage is not None:
            rows.append((run["attrs"], damage))
    rows.sort(key=lambda r: (r[0]["diameter_mm"], str(r[0]["end_friction"]),
                             r[0]["aspect_ratio"], r[0]["seed"]))
    print("# share of each band's bonds broken (by the peak / by 80 % post-peak), and the "
          "band's bonds per cm^3, in the middle half of the height; bands by depth "
          "below the mantle [mm]")
    for attrs, damage in rows:
        e = damage.depth_edges_m
        mantle = e[-1]
        labels = [f"{e[i] * 1e3:g}-{e[i + 1] * 1e3:.4g}" if i + 2 < len(e) else
                  f">{e[i] * 1e3:g}" for i in range(len(e) - 1)]
        # the bands' volumes in the middle half of the height
        height = attrs["height_mm"] * 1e-3
        radii = np.clip(mantle - e, 0.0, None)
        volume = np.pi * (radii[:-1] ** 2 - radii[1:] ** 2) * 0.5 * height
        head = (f"{attrs['run_id']:16} {attrs['diameter_mm']:4g} {attrs['aspect_ratio']:4g} "
                f"{attrs['end_friction']!s:>5} {attrs['seed']:4d} "
                f"{attrs['peak_stress_mpa']:6.2f} {attrs.get('post_peak_slope_gpa', np.nan):6.1f}")
        print(f"{HEAD}  " + " ".join(f"{s:>11}" for s in labels))
        print(f"{head}  " + " ".join(f"{f0:5.3f}/{f1:5.3f}" for f0, f1 in
                                     zip(damage.fraction[0], damage.fraction[1])))
        print(f"{'bonds per cm^3':>{len(HEAD)}}  "
              + " ".join(f"{b / v * 1e-6:11.1f}" for b, v in zip(damage.bonds, volume)))


if __name__ == "__main__":
    main()
