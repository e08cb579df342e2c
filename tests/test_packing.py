"""Packing CSV import/export and its checks."""

from pathlib import Path

import numpy as np
import pytest

from dem_size.core import create_bonds
from dem_size.core.params import AGGREGATE, MORTAR
from dem_size.specimen.packing import (Packing, PackingError, read_packing_csv,
                                       write_packing_csv)

# the repository's copy of ../shared/bench/ (benchmarks/data/), so CI runs it too
BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / (
    "cylinder_d50_h100_r1.5mm.csv")

GOOD = "x,y,z,radius,phase\n0,0,0.001,0.001,mortar\n0.002,0,0.001,0.0012,aggregate\n"


def write(tmp_path, text, name="p.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_round_trip(tmp_path):
    pk = read_packing_csv(write(tmp_path, GOOD))
    assert pk.phase.tolist() == [MORTAR, AGGREGATE]
    out = tmp_path / "out.csv"
    write_packing_csv(pk, out)
    again = read_packing_csv(out)
    np.testing.assert_allclose(again.x, pk.x, rtol=1e-8)
    np.testing.assert_array_equal(again.phase, pk.phase)


@pytest.mark.parametrize("text, words", [
    ("x,y,radius,phase\n0,0,0.001,mortar\n", ["missing column", "z"]),
    ("x,y,z,radius,phase\n0,0,nan,0.001,mortar\n", ["'z'", "row 1"]),
    ("x,y,z,radius,phase\n0,0,0,,mortar\n", ["'radius'"]),
    ("x,y,z,radius,phase\n0,0,0,-0.001,mortar\n", ["'radius'", "> 0"]),
    ("x,y,z,radius,phase\n0,0,0,0.001,mortar\n0,0,1,0.001,steel\n", ["'steel'", "row 2"]),
    ("x,y,z,radius,phase\n", ["no particles"]),
    ("", ["not a readable"]),
])
def test_bad_packings_are_rejected_with_file_and_column(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises(PackingError) as err:
        read_packing_csv(path)
    msg = str(err.value)
    assert str(path) in msg
    for w in words:
        assert w in msg


def test_missing_file(tmp_path):
    with pytest.raises(PackingError, match="no such packing file"):
        read_packing_csv(tmp_path / "absent.csv")


def test_spatial_sort_keeps_the_spheres():
    rng = np.random.default_rng(0)
    pk = Packing(rng.random((50, 3)), rng.uniform(0.01, 0.02, 50),
                 rng.integers(0, 2, 50).astype(np.int8))
    s = pk.sorted_spatially()
    key = lambda p: sorted(map(tuple, np.column_stack([p.x, p.radius, p.phase])))
    assert key(s) == key(pk)


@pytest.mark.skipif(not BENCH.exists(), reason="reference packing not present")
def test_reference_packing_bonds_as_the_issue_states():
    pk = read_packing_csv(BENCH)
    assert len(pk) == 6711
    bonds = create_bonds(pk.x, pk.radius, pk.phase, 0.5)
    assert len(bonds) == 42270
