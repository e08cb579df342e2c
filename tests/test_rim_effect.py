"""scripts/rim_effect.py: a drilled specimen is the wider mould's packing cut
at the mantle by the centres, its heights untouched (a hand-made mould)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import rim_effect  # noqa: E402
from dem_size.config.material import load_material  # noqa: E402
from dem_size.specimen.packing import Packing  # noqa: E402


def test_drilled_keeps_the_centres_inside_the_mantle_of_the_wider_mould(monkeypatch):
    material = load_material()
    d_max = material.grading().aggregate_diameters[1]
    # centres at 0, 20, 24.9, 25.1 and 30 mm from the axis; the mantle of D 50 mm at 25
    x = np.array([[0.0, 0.0, 0.01], [0.02, 0.0, 0.05], [0.0, -0.0249, 0.002],
                  [0.0251, 0.0, 0.03], [0.0, 0.03, 0.09]])
    mould = Packing(x, np.full(5, 1e-3), np.array([0, 1, 0, 1, 0], np.int8))
    asked = {}

    def fake_cache(diameter, height, grading, seed, cache_dir=None, threads=None,
                   preparation="cast"):
        asked.update(diameter=diameter, height=height, seed=seed, preparation=preparation)
        return mould, {}

    monkeypatch.setattr(rim_effect, "cached_packing", fake_cache)
    cut = rim_effect.drilled(0.05, 0.1, material, 3)
    # the mould: one margin (CORING_MARGIN d_max) wider on every side, as high, same seed
    assert asked == {"diameter": pytest.approx(0.05 + 2 * rim_effect.CORING_MARGIN * d_max),
                     "height": 0.1, "seed": 3, "preparation": "cast"}
    assert len(cut) == 3
    kept = sorted(map(tuple, cut.x.tolist()))
    assert kept == sorted(map(tuple, x[:3].tolist()))  # heights untouched, no shift
    assert sorted(cut.phase.tolist()) == [0, 0, 1]
