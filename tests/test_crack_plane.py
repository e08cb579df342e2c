"""The crack slice and the damage map (report/cracks.py) on a run file whose
breaks and bonds are placed by hand, so that every count is a hand count."""

import h5py
import numpy as np
import pytest
from matplotlib.collections import PathCollection, QuadMesh

from dem_size.experiment.protocol import TestResult
from dem_size.report import build_report, cracks, figures
from dem_size.store.runfile import check_run_file, read_run, write_run

R_MAX = 1e-3  # the largest particle radius [m]: slab |y| <= 1 mm, cells 1 mm

# the curve: peak 10 MPa at step 200; the first sample after it at <= 8 MPa is step 400
STEP = np.array([0, 100, 200, 300, 400, 500])
STRESS = np.array([0.0, 5.0, 10.0, 9.0, 7.5, 4.0])

# the breaks: (step, y, class expected when within the slab); x, z follow below
BREAKS = [(50, 0.0, cracks.BEFORE_PEAK), (200, 0.9e-3, cracks.BEFORE_PEAK),
          (201, -0.9e-3, cracks.TO_80_POST_PEAK), (400, 0.5e-3, cracks.TO_80_POST_PEAK),
          (401, -0.2e-3, cracks.AFTER_80_POST_PEAK), (500, 0.1e-3, cracks.AFTER_80_POST_PEAK),
          (300, 1.2e-3, None), (450, -3.0e-3, None)]  # outside the slab

# the specimen: two particles whose extent is x -4..4 mm, z 0..8 mm (4 x 4 cells)
X0 = np.array([[-3e-3, 0.0, 1e-3], [3e-3, 0.0, 7e-3]])
RADIUS = np.array([1e-3, 1e-3])

# the bonds' contact points at creation [m]; which of them broke
BOND_POINTS = np.array([
    [-3.5e-3, 0.0, 0.5e-3], [-3.0e-3, 0.2e-3, 1.0e-3], [-2.5e-3, -0.8e-3, 1.5e-3],
    [-2.1e-3, 0.9e-3, 1.9e-3],                          # cell (0, 0): 4 bonds
    [2.5e-3, 0.0, 5.0e-3], [3.5e-3, -0.5e-3, 5.5e-3],   # cell (3, 2): 2 bonds
    [0.5e-3, 0.0, 3.0e-3],                              # cell (2, 1): 1 bond
    [-3.0e-3, 1.5e-3, 1.0e-3], [0.5e-3, -2.0e-3, 3.0e-3], [1.0e-3, 1.1e-3, 7.0e-3],
    [-1.0e-3, -1.01e-3, 5.0e-3], [3.0e-3, 3.0e-3, 3.0e-3]])  # outside the slab
# the bond of each break record: cell (0, 0) 1 of 4 broken, cell (3, 2) 2 of 2,
# cell (2, 1) 0 of 1, and five broken bonds outside the slab
BROKEN_BONDS = [1, 4, 5, 7, 8, 9, 10, 11]


def run_result(with_bond_points: bool = True) -> TestResult:
    n = len(STEP)
    curve = {"step": STEP, "strain": 1e-3 * np.arange(n), "stress_mpa": STRESS,
             "top_force_n": STRESS, "bottom_force_n": STRESS,
             "broken_bonds": np.zeros((n, 4), dtype=np.int64),
             "kinetic_energy_j": np.zeros(n)}
    k = len(BREAKS)
    pos = np.array([[0.4e-3 * i - 1e-3, y, 0.5e-3 * (i + 1)] for i, (_, y, _) in
                    enumerate(BREAKS)])
    breaks = {"step": np.array([b[0] for b in BREAKS]), "position_m": pos,
              "family": np.zeros(k, dtype=np.int8), "mode": np.ones(k, dtype=np.int8)}
    particles = {"x0_m": X0, "x_m": X0, "radius_m": RADIUS, "phase": np.zeros(2, np.int8),
                 "damage": np.zeros(2), "broken_bond_ends": np.zeros((k, 2), np.int64)}
    if with_bond_points:
        breaks["bond"] = np.array(BROKEN_BONDS)
        particles["bond_x0_m"] = BOND_POINTS.astype(np.float32)
    attrs = {"peak_stress_mpa": 10.0, "peak_strain": 2e-3, "n_particles": 2,
             "n_bonds": len(BOND_POINTS), "steps": 500, "wall_s": 1.0, "diameter_mm": 8.0,
             "height_mm": 8.0, "modulus_gpa": 5.0}
    return TestResult(curve, breaks, attrs, particles)


@pytest.fixture
def run_file(tmp_path):
    path = tmp_path / "hand.h5"
    write_run(path, run_result(), "specimen: {diameter_mm: 8.0, aspect_ratio: 1.0}\n", 0)
    check_run_file(path)
    return path


def test_time_bounds_are_the_peak_and_the_first_sample_at_80_percent_after_it():
    assert cracks.time_bounds(STEP, STRESS) == (200, 400)
    # a run stopped before 80 %: everything after the peak is in the middle class
    assert cracks.time_bounds(STEP[:4], STRESS[:4]) == (200, None)
    np.testing.assert_array_equal(cracks.time_classes(np.array([200, 201, 999]), 200, None),
                                  [cracks.BEFORE_PEAK, cracks.TO_80_POST_PEAK,
                                   cracks.TO_80_POST_PEAK])


def test_the_slice_keeps_the_breaks_within_r_max_of_the_plane_classed_by_time(run_file):
    run = read_run(run_file)
    assert cracks.largest_radius(run) == R_MAX
    cut = cracks.crack_slice(run)
    inside = [i for i, b in enumerate(BREAKS) if b[2] is not None]
    pos = run["breaks"]["position_m"]
    np.testing.assert_array_equal(cut.x_m, pos[inside, 0])
    np.testing.assert_array_equal(cut.z_m, pos[inside, 2])
    np.testing.assert_array_equal(cut.time_class, [BREAKS[i][2] for i in inside])
    assert (cut.peak_step, cut.step_80, cut.n_breaks) == (200, 400, len(BREAKS))
    # the figure draws one point per kept break, one collection per class
    ax = figures.crack_slice_figure(run).axes[0]
    sizes = [len(c.get_offsets()) for c in ax.collections if isinstance(c, PathCollection)]
    assert sizes == [2, 2, 2]


def test_damage_map_cell_fractions_equal_hand_counts(run_file):
    run = read_run(run_file)
    outline = figures.specimen_outline(run)
    assert outline == pytest.approx((-4e-3, 4e-3, 0.0, 8e-3))
    assert cracks.damage_map(run, outline).bonds.shape == (8, 8)  # default cells r_max
    damage = cracks.damage_map(run, outline, cell_m=2 * R_MAX)
    assert damage.bonds.shape == (4, 4)
    np.testing.assert_allclose(damage.x_edges_m, [-4e-3, -2e-3, 0.0, 2e-3, 4e-3], atol=1e-15)
    bonds, broken = np.zeros((4, 4), int), np.zeros((4, 4), int)
    bonds[0, 0], broken[0, 0] = 4, 1
    bonds[3, 2], broken[3, 2] = 2, 2
    bonds[2, 1] = 1
    np.testing.assert_array_equal(damage.bonds, bonds)
    np.testing.assert_array_equal(damage.broken, broken)
    expected = np.full((4, 4), np.nan)
    expected[0, 0], expected[3, 2], expected[2, 1] = 0.25, 1.0, 0.0
    np.testing.assert_array_equal(damage.fraction, expected)
    # cells that do not fit the outline are resized to tile it
    np.testing.assert_allclose(cracks.damage_map(run, outline, cell_m=3e-3).x_edges_m,
                               [-4e-3, -4e-3 / 3, 4e-3 / 3, 4e-3], atol=1e-15)
    mesh = [c for c in figures.damage_map_figure(run).axes[0].collections
            if isinstance(c, QuadMesh)]
    shown = np.isfinite(cracks.damage_map(run, outline).fraction).sum()
    assert len(mesh) == 1 and np.ma.count(mesh[0].get_array()) == shown > 0  # cells with bonds


def test_the_single_file_report_shows_slice_and_map_with_captions(run_file):
    rep = build_report(run_file)
    names = {p.name: c for p, c in rep.figures.items()}
    page = rep.page.read_text()
    for name in ("crack_slice_hand.png", "damage_map_hand.png"):
        assert (run_file.parent / "hand_report" / name).stat().st_size > 0
        assert f"*{names[name]}*" in page
    assert "before the peak" in names["crack_slice_hand.png"]
    assert "80 %" in names["crack_slice_hand.png"]
    assert "about r_max" in names["damage_map_hand.png"]


def test_an_old_file_without_bond_points_reports_without_the_map(tmp_path):
    path = tmp_path / "old.h5"
    write_run(path, run_result(with_bond_points=False), "specimen: {diameter_mm: 8.0}\n", 0)
    with h5py.File(path, "r") as f:
        assert "bond" not in f["breaks"] and "bond_x0_m" not in f["particles"]
    rep = build_report(path)
    names = sorted(p.name for p in rep.figures)
    assert "crack_slice_old.png" in names and "damage_map_old.png" not in names
    assert any("no damage map" in t for t in rep.notes)
    assert "no damage map" in rep.page.read_text()
