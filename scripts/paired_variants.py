"""A model variant against the default on the same packings: the runs of two
sets of summaries paired by specimen (diameter, H/D, preparation, end friction,
confinement, seed), each pair's peak stress, peak strain and modulus, their
ratios, and per (D, H/D, friction) the mean ratio of the peaks with its
spread over the packings. Then the diameter trend both ways: the variant's
strength at each diameter against the smallest one, estimated as the default's
mean over all its packings times the variant's mean paired ratio (so that a
packing run only without the variant still counts for the default's mean).

    python scripts/paired_variants.py \\
        --base docs/results/size_effect/summary.csv docs/results/size_effect/pass3_summary.csv \\
        --variant results/surface_d50 results/surface_d75

A folder stands for its summary.csv; a run that is not done is left out.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

KEY = ["diameter_mm", "aspect_ratio", "preparation", "end_friction", "confinement_mpa", "seed"]
CELL = ["diameter_mm", "aspect_ratio", "preparation", "end_friction", "confinement_mpa"]
FIGURES = ["peak_stress_mpa", "peak_strain", "modulus_gpa"]


def read(paths: list[str]) -> pd.DataFrame:
    frames = []
    for p in paths:
        path = Path(p)
        frames.append(pd.read_csv(path / "summary.csv" if path.is_dir() else path))
    df = pd.concat(frames, ignore_index=True)
    df = df[df["status"] == "done"]
    return df.drop_duplicates(subset=KEY, keep="last")


def paired(base: pd.DataFrame, variant: pd.DataFrame) -> pd.DataFrame:
    both = base[KEY + FIGURES].merge(variant[KEY + FIGURES], on=KEY, suffixes=("_base", "_variant"))
    for f in FIGURES:
        both[f"{f}_ratio"] = both[f"{f}_variant"] / both[f"{f}_base"]
    return both.sort_values(KEY).reset_index(drop=True)


def cells(pairs: pd.DataFrame, base: pd.DataFrame) -> pd.DataFrame:
    ratio = pairs.groupby(CELL)["peak_stress_mpa_ratio"].agg(["mean", "std", "count"])
    ratio.columns = ["peak_ratio", "peak_ratio_std", "pairs"]
    default = base.groupby(CELL)["peak_stress_mpa"].agg(["mean", "count"])
    default.columns = ["default_mpa", "default_runs"]
    out = ratio.join(default, how="left")
    out["variant_mpa"] = out["default_mpa"] * out["peak_ratio"]
    return out.reset_index()


def trend(table: pd.DataFrame) -> pd.DataFrame:
    """Each cell's default and variant strength over that of the smallest
    diameter measured with the same H/D, preparation, friction and confinement."""
    rows = []
    for key, g in table.groupby(["aspect_ratio", "preparation", "end_friction", "confinement_mpa"]):
        g = g.sort_values("diameter_mm")
        first = g.iloc[0]
        for _, r in g.iterrows():
            rows.append({"aspect_ratio": key[0], "end_friction": key[2],
                         "diameter_mm": r["diameter_mm"],
                         "default_over_smallest": r["default_mpa"] / first["default_mpa"],
                         "variant_over_smallest": r["variant_mpa"] / first["variant_mpa"]})
    return pd.DataFrame(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", nargs="+", required=True, help="summary.csv files or result folders")
    ap.add_argument("--variant", nargs="+", required=True)
    args = ap.parse_args(argv)
    base, variant = read(args.base), read(args.variant)
    pairs = paired(base, variant)
    if pairs.empty:
        raise SystemExit("no run of the variant has a run of the base on the same packing")
    pd.set_option("display.width", 200)
    pd.set_option("display.max_columns", 30)
    print(f"{len(pairs)} pairs\n")
    print(pairs[KEY + ["peak_stress_mpa_base", "peak_stress_mpa_variant", "peak_stress_mpa_ratio",
                       "peak_strain_ratio", "modulus_gpa_ratio"]].to_string(index=False))
    table = cells(pairs, base)
    print("\nper cell (variant_mpa = the default's mean over its packings x the mean paired ratio)")
    print(table.to_string(index=False))
    print("\ndiameter trend, over the smallest diameter of each row")
    print(trend(table).to_string(index=False))


if __name__ == "__main__":
    main()
