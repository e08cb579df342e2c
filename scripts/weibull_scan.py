"""What a Weibull modulus of the bond strengths does to the compressive
strength, its scatter over packings, and the diameter effect (issue 16, point 3).

For each modulus m (0 = uniform strengths, the default concrete) it writes two
study files under OUT/studies/ (D 30 mm with --d30-seeds packings, D 60 mm with
--d60-seeds; H/D 2, steel platens), runs them with `dem-size run` (resuming
whatever is done), and prints per m: f_c at each diameter (mean, sample standard
deviation, coefficient of variation over the packings) and f(60)/f(30).

    python scripts/weibull_scan.py --moduli 0 5 10 20 --d30-seeds 5 --d60-seeds 3 \
        --out results/weibull

The same modulus is given to both bond families (mm and itz). --no-run prints
the table from what is done; --m0-d60-summary takes the m = 0, D 60 mm runs from
another study's summary.csv instead of running them.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]

STUDY = """\
# written by scripts/weibull_scan.py: Weibull modulus {m:g}, D {d:g} mm
name: {name}
material: {material}
overrides:
  bonds.mm.strength_weibull_modulus: {m:g}
  bonds.itz.strength_weibull_modulus: {m:g}
specimen:
  diameter_mm: [{d:g}]
  aspect_ratio: [2.0]
loading:
  end_friction: [0.2]
replicates: {seeds}
first_seed: 0
"""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--moduli", type=float, nargs="+", default=[0.0, 5.0, 10.0, 20.0])
    p.add_argument("--d30-seeds", type=int, default=5)
    p.add_argument("--d60-seeds", type=int, default=3)
    p.add_argument("--material", default=str(ROOT / "configs" / "concrete.yaml"))
    p.add_argument("--out", default=str(ROOT / "results" / "weibull"))
    p.add_argument("--workers", type=int, help="runs at a time (default: dem-size run's)")
    p.add_argument("--no-run", action="store_true", help="only print what is done")
    p.add_argument("--m0-d60-summary", help="a summary.csv whose D 60 mm, H/D 2, friction "
                   "0.2 runs stand for m = 0 at D 60 (e.g. the size-effect study's)")
    a = p.parse_args()
    out = Path(a.out).resolve()
    (out / "studies").mkdir(parents=True, exist_ok=True)
    plan = [(m, d, seeds) for d, seeds in ((30.0, a.d30_seeds), (60.0, a.d60_seeds))
            for m in a.moduli if seeds > 0
            and not (a.m0_d60_summary and m == 0 and d == 60.0)]
    for m, d, seeds in plan:
        name = f"weibull-m{m:g}-d{d:g}"
        study = out / "studies" / f"{name}.yaml"
        study.write_text(STUDY.format(m=m, d=d, name=name, seeds=seeds,
                                      material=Path(a.material).resolve()))
        if not a.no_run:
            cmd = [sys.executable, "-m", "dem_size.cli", "run", str(study),
                   "--out", str(out / name), "--quiet"]
            if a.workers:
                cmd += ["--workers", str(a.workers)]
            print("$", " ".join(cmd), flush=True)
            subprocess.run(cmd, check=False)
    extra = {(0.0, 60): a.m0_d60_summary} if a.m0_d60_summary else {}
    print_table(out, a.moduli, extra)


def peaks(out: Path, m: float, d: int, extra: dict) -> pd.Series:
    """The done runs' peak stresses of modulus m at diameter d, by seed: from the
    scan's own results, or from ``extra`` (a summary.csv given for that pair)."""
    summary = extra.get((m, d), out / f"weibull-m{m:g}-d{d}" / "summary.csv")
    if not Path(summary).exists():
        return pd.Series(dtype=float)
    t = pd.read_csv(summary)
    t = t[(t["status"] == "done") & (t["diameter_mm"] == d) & (t["aspect_ratio"] == 2.0)
          & (t["end_friction"].astype(str) == "0.2")]
    return t.set_index("seed")["peak_stress_mpa"]


def print_table(out: Path, moduli: list[float], extra: dict | None = None) -> None:
    """Per m and diameter: mean, sample sd, CoV and count of f_c, the mean
    paired difference from m = 0 over the seeds both have, and f(60)/f(30)."""
    extra = extra or {}
    print(f"\n{'m':>4} | {'D 30: f_c MPa  sd   CoV  n  vs m=0':>36} | "
          f"{'D 60: f_c MPa  sd   CoV  n  vs m=0':>36} | f60/f30")
    for m in moduli:
        cells, means = [], {}
        for d in (30, 60):
            f, base = peaks(out, m, d, extra), peaks(out, 0.0, d, extra)
            if len(f):
                sd = f.std(ddof=1) if len(f) > 1 else float("nan")
                means[d] = f.mean()
                both = f.index.intersection(base.index)
                paired = (f[both] - base[both]).mean() if len(both) and m != 0 else float("nan")
                cells.append(f"{f.mean():14.2f} {sd:5.2f} {100 * sd / f.mean():4.1f}% {len(f):2d}"
                             f" {paired:+8.2f}")
            else:
                cells.append(f"{'(not run)':>36}")
        ratio = f"{means[60] / means[30]:.3f}" if len(means) == 2 else ""
        print(f"{m:4g} | {cells[0]} | {cells[1]} | {ratio}")


if __name__ == "__main__":
    main()
