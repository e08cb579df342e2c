"""scripts/damage_at_peak.py: the shares of a run's bonds broken by 50 / 90 /
100 % of its peak on the way up, on a curve and a break log made by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import damage_at_peak  # noqa: E402
from dem_size.core.kernels import BOND_BROKEN_SHEAR, BOND_BROKEN_TENSION  # noqa: E402


def test_the_shares_by_hand():
    # samples at steps 0, 100, 200, 300 with the peak (20 MPa) at step 200; the
    # curve passes 50 % of it at step 100 and 90 % (18) first at step 200; after
    # the peak it falls to 18 again, which must not count as "90 % on the way up"
    t, s = BOND_BROKEN_TENSION, BOND_BROKEN_SHEAR
    run = {"stress_mpa": np.array([0.0, 10.0, 20.0, 18.0]),
           "step": np.array([0, 100, 200, 300]),
           "breaks": {"step": np.array([50, 150, 150, 200, 250]),
                      "mode": np.array([t, s, t, t, t])},
           "attrs": {"n_bonds": 10}}
    d = damage_at_peak.damage_at_peak(run)
    assert d["broken_0.5"] == pytest.approx(0.1)   # the break at step 50
    assert d["broken_0.9"] == pytest.approx(0.4)   # steps 50, 150, 150, 200
    assert d["broken_1"] == pytest.approx(0.4)
    assert d["shear_share"] == pytest.approx(0.25)  # 1 of the 4 by the peak
    assert d["broken_end"] == pytest.approx(0.5)
