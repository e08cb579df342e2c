"""The failure zone (report/cracks.py `failure_zone`, `end_slip`) on runs whose
breaks and particle displacements are placed by hand, so that every share and
slip is a hand count. The specimen is 0.125 m high (exact in binary), so that
breaks at the band edges land where the bands say."""

import math

import numpy as np
import pytest

from dem_size.report import cracks

# the curve: peak at step 200; the first sample after it at <= 0.8 of it is step 400
STEP = np.array([0, 100, 200, 300, 400, 500])
STRESS = np.array([0.0, 5.0, 10.0, 9.0, 7.5, 4.0])
HEIGHT = 0.125  # [m]
R = 2.0 ** -10  # particle radius [m]

# (step, z / H) of each break
BREAKS = [(50, 0.05), (100, 0.5), (150, 0.95), (200, 0.3),        # before the peak: 4
          (250, 0.05), (260, 0.15), (300, 0.25), (400, 0.9),      # peak to 80 %: 4
          (450, 0.1)]                                             # after 80 %: 1

# four particles in the lower tenth (centres at z = R: the specimen's bottom is 0),
# one in the middle, four in the upper tenth (centres at H - R: its top is H)
XY = np.array([[0.0, 0.0], [0.01, 0.0], [0.0, 0.01], [-0.01, -0.01]])


def particles(t_bottom=(1e-6, 1e-6), t_top=(4e-6, -3e-6), expansion=2e-3):
    """x0 and x of the nine particles: each end layer translated by its t and
    expanded about the axis by ``expansion`` (u_xy = t + expansion x0_xy)."""
    x0 = np.vstack([np.column_stack([XY, np.full(4, R)]), [[0.0, 0.0, HEIGHT / 2]],
                    np.column_stack([XY, np.full(4, HEIGHT - R)])])
    x = x0.copy()
    for rows, t in ((slice(0, 4), t_bottom), (slice(5, 9), t_top)):
        x[rows, :2] += np.asarray(t) + expansion * x0[rows, :2]
    x[4, :2] += 50e-6  # the middle one moves on its own: not an end
    return x0, x


def hand_run(breaks=BREAKS, **moves) -> dict:
    pos = np.array([[0.0, 0.0, zr * HEIGHT] for _, zr in breaks]).reshape(-1, 3)
    x0, x = particles(**moves)
    return {"step": STEP, "stress_mpa": STRESS,
            "breaks": {"step": np.array([s for s, _ in breaks], dtype=np.int64),
                       "position_m": pos},
            "particles": {"x0_m": x0, "x_m": x, "radius_m": np.full(len(x0), R)}}


def test_failure_zone_shares_end_and_slip_equal_hand_counts():
    zone = cracks.failure_zone(hand_run())
    np.testing.assert_array_equal(zone.counts, [4, 4, 1])
    # bands of 0.2 H: before the peak one each in bands 0, 2, 4 and 1
    np.testing.assert_allclose(zone.shares[cracks.BEFORE_PEAK], [0.25, 0.25, 0.25, 0.0, 0.25])
    # peak to 80 %: z 0.05, 0.15 in band 0, 0.25 in band 1, 0.9 in band 4
    np.testing.assert_allclose(zone.shares[cracks.TO_80_POST_PEAK], [0.5, 0.25, 0.0, 0.0, 0.25])
    np.testing.assert_allclose(zone.shares[cracks.AFTER_80_POST_PEAK], [1, 0, 0, 0, 0])
    # three of the four peak-to-80 % breaks lie in the lower 0.4 H, one in the upper
    assert zone.end == "bottom" and zone.end_share == 0.75
    # the top layer translated (4, -3) um, the bottom (1, 1): slip |(3, -4)| = 5 um,
    # whatever the layers' lateral expansion
    assert zone.end_slip_m == pytest.approx(5e-6, rel=1e-9)


def test_bands_at_their_edges_and_the_end_zones_are_open_inside():
    # after the peak: z = 0.2, 0.4, 0.6 and 1.0 H fall in bands 1, 2, 3 and 4;
    # 0.4 and 0.6 H lie in neither end zone (< 0.4, > 0.6), 1.0 H in the upper
    breaks = [(300, 0.2), (300, 0.4), (300, 0.6), (300, 1.0)]
    zone = cracks.failure_zone(hand_run(breaks))
    np.testing.assert_allclose(zone.shares[cracks.TO_80_POST_PEAK], [0, 0.25, 0.25, 0.25, 0.25])
    # one break in each end zone (0.2 below, 1.0 above): a tie names no end
    assert zone.end_share == 0.25 and zone.end == ""
    # the classes without breaks have no shares
    assert np.isnan(zone.shares[cracks.BEFORE_PEAK]).all()
    np.testing.assert_array_equal(zone.counts, [0, 4, 0])


def test_failure_zone_names_the_top_and_reads_no_slip_of_a_pure_expansion():
    mirrored = [(s, 1.0 - z) for s, z in BREAKS]
    zone = cracks.failure_zone(hand_run(mirrored, t_bottom=(0, 0), t_top=(0, 0)))
    assert zone.end == "top" and zone.end_share == 0.75
    np.testing.assert_allclose(zone.shares[cracks.TO_80_POST_PEAK], [0.25, 0.0, 0.0, 0.25, 0.5])
    # both ends only expanded about the axis: their centroids moved, but no slip
    assert zone.end_slip_m == pytest.approx(0.0, abs=1e-15)


def test_without_breaks_after_the_peak_there_is_no_end():
    zone = cracks.failure_zone(hand_run([(50, 0.5)]))
    assert math.isnan(zone.end_share) and zone.end == ""


def test_end_slip_of_a_layer_too_thin_to_fit_is_nan():
    x0, x = particles()
    keep = [0, 1, 4, 5, 6, 7, 8]  # two particles left in the lower tenth
    assert math.isnan(cracks.end_slip(x0[keep], x[keep], np.full(len(keep), R)))


def test_failure_zone_of_a_file_without_particles_is_none():
    run = hand_run()
    run["particles"] = {}
    assert cracks.failure_zone(run) is None


def test_radial_damage_counts_each_bands_bonds_and_their_breaks_by_the_end_of_each_class():
    # two particles of radius 1 mm at the axis and at 19 mm from it, at z 1 and 99 mm:
    # the mantle is 20 mm, the specimen 0 to 100 mm high
    x0 = np.array([[0.0, 0.0, 0.001], [0.019, 0.0, 0.099]])
    # bonds by (depth below the mantle [mm], z / H): depth = 20 mm - distance from the axis
    bonds = [(1.0, 0.5), (2.0, 0.3), (4.0, 0.7), (12.0, 0.5), (15.0, 0.6), (1.0, 0.1)]
    points = np.array([[0.020 - d * 1e-3, 0.0, zr * 0.1] for d, zr in bonds])
    # breaks (step, bond): bond 0 before the peak, 3 peak to 80 %, 1 after 80 %,
    # 5 (outside the height range) before the peak
    broken = [(100, 0), (300, 3), (450, 1), (50, 5)]
    run = {"step": STEP, "stress_mpa": STRESS,
           "breaks": {"step": np.array([s for s, _ in broken], dtype=np.int64),
                      "bond": np.array([b for _, b in broken], dtype=np.int64),
                      "position_m": np.zeros((len(broken), 3))},
           "particles": {"x0_m": x0, "x_m": x0, "radius_m": np.full(2, 1e-3),
                         "bond_x0_m": points}}
    damage = cracks.radial_damage(run, depth_edges_mm=(0.0, 2.5, 10.0))
    np.testing.assert_allclose(damage.depth_edges_m, [0.0, 0.0025, 0.010, 0.020])
    # in the middle half of the height: bands 0-2.5 mm (bonds 0, 1), 2.5-10 (2), 10-20 (3, 4)
    np.testing.assert_array_equal(damage.bonds, [2, 1, 2])
    np.testing.assert_array_equal(damage.broken, [[1, 0, 0], [0, 0, 1], [1, 0, 0]])
    np.testing.assert_allclose(damage.fraction, [[0.5, 0.0, 0.0], [0.5, 0.0, 0.5],
                                                 [1.0, 0.0, 0.5]])
    # without the bonds' points there is nothing to count
    del run["particles"]["bond_x0_m"]
    assert cracks.radial_damage(run) is None
