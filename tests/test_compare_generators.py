"""scripts/compare_generators.py's tables on made-up rows: the means, their
standard errors and the paired differences by hand."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import compare_generators  # noqa: E402


def _row(gen, seed, particles, core_solid):
    row = {f: 1.0 for f in compare_generators.FIGURES}
    return {**row, "case": "cast:50:2", "generator": gen, "seed": seed,
            "particles": particles, "core_solid_fraction": core_solid}


def test_mean_and_standard_error_by_hand():
    m, se = compare_generators.mean_se([1.0, 2.0, 3.0, 6.0])
    # mean 3, variance (4 + 1 + 0 + 9) / 3 = 14 / 3, se = sqrt(14 / 12)
    assert m == 3.0 and se == pytest.approx((14.0 / 12.0) ** 0.5)


def test_the_summary_pairs_the_versions_seed_by_seed(tmp_path):
    rows = [_row("1", 0, 100, 0.60), _row("1", 1, 110, 0.64),
            _row("2", 0, 103, 0.61), _row("2", 1, 111, 0.66)]
    path = tmp_path / "rows.jsonl"
    path.write_text("some header\n" + "\n".join(json.dumps(r) for r in rows) + "\n")
    table = compare_generators.summary(rows)
    line = next(ln for ln in table.splitlines() if ln.startswith("particles"))
    # version 1: mean 105 +- 5; version 2: 107 +- 4; paired differences 3 and 1:
    # mean 2 +- 1, over version 1's mean 105: +1.9 %
    assert "105 +- 5" in line and "107 +- 4" in line and "2 +- 1" in line and "+1.9 %" in line
    line = next(ln for ln in table.splitlines() if ln.startswith("core_solid_fraction"))
    # paired: 0.01 and 0.02, mean 0.015 +- 0.005 over 0.62: +2.4 %
    assert "0.015 +- 0.005" in line and "+2.4 %" in line
    # --from-json prints the same table from the file
    assert compare_generators.main(["--from-json", str(path)]) == 0
