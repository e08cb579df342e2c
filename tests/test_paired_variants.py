"""scripts/paired_variants.py: runs paired by packing, the mean ratio per cell
and the diameter trend it implies, on summaries made up by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import paired_variants as pv  # noqa: E402


def rows(peaks):
    """Summary rows of H/D 2, cast, friction 0.02: {(diameter, seed): peak}."""
    return pd.DataFrame([{"diameter_mm": d, "aspect_ratio": 2.0, "preparation": "cast",
                          "end_friction": 0.02, "confinement_mpa": 0.0, "seed": s,
                          "status": "done", "peak_stress_mpa": p, "peak_strain": 0.002,
                          "modulus_gpa": 30.0} for (d, s), p in peaks.items()])


def test_pairs_by_packing_and_the_trend_of_the_default_mean_times_the_ratio(tmp_path):
    # the default: D 50 seeds 0-2 at 36, 37, 38 (mean 37), D 100 seeds 0-1 at 39, 41 (40)
    base = rows({(50, 0): 36.0, (50, 1): 37.0, (50, 2): 38.0, (100, 0): 39.0, (100, 1): 41.0})
    # the variant: +10 % on D 50 seeds 0 and 2, +2 % on D 100 seed 1, and a run with no pair
    variant = rows({(50, 0): 39.6, (50, 2): 41.8, (100, 1): 41.82, (75, 0): 40.0})
    variant.loc[3, "status"] = "failed"
    base.to_csv(tmp_path / "base.csv", index=False)
    (tmp_path / "v").mkdir()
    variant.to_csv(tmp_path / "v" / "summary.csv", index=False)
    b, v = pv.read([str(tmp_path / "base.csv")]), pv.read([str(tmp_path / "v")])
    assert len(v) == 3  # the failed run is left out
    pairs = pv.paired(b, v)
    assert list(pairs["seed"]) == [0, 2, 1]
    assert pairs["peak_stress_mpa_ratio"].tolist() == pytest.approx([1.1, 1.1, 1.02])
    table = pv.cells(pairs, b)
    assert table["default_mpa"].tolist() == pytest.approx([37.0, 40.0])
    assert table["variant_mpa"].tolist() == pytest.approx([40.7, 40.8])
    assert table["pairs"].tolist() == [2, 1]
    t = pv.trend(table)
    assert t["default_over_smallest"].tolist() == pytest.approx([1.0, 40 / 37])
    assert t["variant_over_smallest"].tolist() == pytest.approx([1.0, 40.8 / 40.7])
