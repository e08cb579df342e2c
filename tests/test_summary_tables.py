"""scripts/summary_tables.py: summary rows of several passes merged by run id
(a done row wins over a missing one), and the group means by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import summary_tables  # noqa: E402
from dem_size.report.table import MEASURES  # noqa: E402


def rows(specs):
    return pd.DataFrame([{"run_id": rid, "diameter_mm": d, "aspect_ratio": 2.0,
                          "height_mm": 2 * d, "preparation": "cast", "end_friction": 0.02,
                          "confinement_mpa": 0.0, "seed": seed, "status": status,
                          **{m: None for m in MEASURES}, "peak_stress_mpa": f}
                         for rid, d, seed, status, f in specs])


def test_a_done_row_wins_and_the_group_mean_is_of_the_done_runs(tmp_path):
    first = tmp_path / "a.csv"
    second = tmp_path / "b.csv"
    rows([("r1", 50.0, 0, "done", 36.0), ("r2", 50.0, 1, "missing", None),
          ("r3", 100.0, 0, "done", 38.0)]).to_csv(first, index=False)
    rows([("r2", 50.0, 1, "done", 34.0), ("r3", 100.0, 0, "missing", None)]
         ).to_csv(second, index=False)
    merged = summary_tables.merged_rows([str(first), str(second)])
    assert sorted(merged["run_id"]) == ["r1", "r2", "r3"]
    assert set(merged["status"]) == {"done"}
    groups = summary_tables.group_summary(merged)
    d50 = groups[groups["diameter_mm"] == 50.0]
    assert d50["peak_stress_mpa_mean"].iat[0] == pytest.approx(35.0)
    assert d50["peak_stress_mpa_std"].iat[0] == pytest.approx(2.0 ** 0.5)
    assert groups[groups["diameter_mm"] == 100.0]["peak_stress_mpa_mean"].iat[0] == 38.0


def test_the_merged_file_keeps_the_first_files_order_and_its_text(tmp_path):
    """--merged-csv: the done row replaces the missing one in its place, and
    every value is written as its file had it (an integer column with a missing
    row's blank stays integer, a float keeps its digits)."""
    first = tmp_path / "a.csv"
    second = tmp_path / "b.csv"
    first.write_text("run_id,status,n_particles,peak_stress_mpa\n"
                     "r1,done,4953,40.592695413394\nr2,missing,,\nr3,done,80109,41.05\n")
    second.write_text("run_id,status,n_particles,peak_stress_mpa\n"
                      "r2,done,9965,42.015853720105234\nr4,done,12,1.0\n")
    assert list(summary_tables.raw_merged_rows([str(first), str(second)], text=True)
                ["run_id"]) == ["r1", "r2", "r3", "r4"]
    out = tmp_path / "merged.csv"
    summary_tables.write_merged([str(first), str(second)], str(out))
    assert out.read_text() == ("run_id,status,n_particles,peak_stress_mpa\n"
                               "r1,done,4953,40.592695413394\n"
                               "r2,done,9965,42.015853720105234\n"
                               "r3,done,80109,41.05\nr4,done,12,1.0\n")
