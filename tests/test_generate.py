"""Packing generation: grading, packing quality, determinism and the cache."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import Grading
from dem_size.specimen.cache import ARITHMETIC, cached_packing
from dem_size.specimen.generate import fuller_diameters, pack_cylinder, uniform_diameters
from dem_size.specimen.packing import Packing, read_packing_csv, write_packing_csv
from helpers import assert_packing_is_dense_contained_and_relaxed

SMALL = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))
D, H = 0.024, 0.02
TINY = (0.016, 0.012)  # about 220 spheres, for the tests that pack several times
# the packings of this module are the first generator's (version 1, the damped
# DEM), whose bytes every run before 2026-12-25 stands on; version 2's (FIRE,
# the default since) are tests/test_fire.py's, and pinned below too
V1 = "1"


@pytest.fixture(scope="module")
def small_packing():
    return pack_cylinder(D, H, SMALL, seed=11, threads=1, generator=V1)


@pytest.fixture(scope="module")
def tiny_packing():
    return pack_cylinder(*TINY, SMALL, seed=11, threads=1, generator=V1)


def test_fuller_sampling_reproduces_the_grading_curve():
    rng = np.random.default_rng(0)
    d_min, d_max, n = 4e-3, 16e-3, 0.5
    d = fuller_diameters(rng, d_min, d_max, n, volume=3000 * math.pi / 6 * (8e-3) ** 3)
    v = d ** 3
    for size in (5e-3, 8e-3, 12e-3):
        passing = v[d <= size].sum() / v.sum()
        # Fuller's P(d) = (d / d_max)^n, restricted to [d_min, d_max]
        expected = (size ** n - d_min ** n) / (d_max ** n - d_min ** n)
        assert passing == pytest.approx(expected, abs=0.03)
    assert d.min() >= d_min and d.max() <= d_max


def test_sampled_volume_hits_the_target():
    rng = np.random.default_rng(1)
    target = 1e-5
    for d in (fuller_diameters(rng, 4e-3, 10e-3, 0.5, target),
              uniform_diameters(rng, 2e-3, 3e-3, target)):
        vol = math.pi / 6 * np.sum(d ** 3)
        assert abs(vol - target) <= math.pi / 6 * d.max() ** 3


def test_packing_is_dense_contained_and_nearly_overlap_free(small_packing):
    pk, rep = small_packing
    assert rep.mean_overlap_ratio < 0.005
    # overlaps recomputed by hand from the file's particles (tests/helpers.py)
    assert_packing_is_dense_contained_and_relaxed(pk, rep, D, H, SMALL)


def test_same_seed_same_packing_other_seed_other_packing(small_packing):
    pk, _ = small_packing
    again, _ = pack_cylinder(D, H, SMALL, seed=11, threads=2, generator=V1)
    np.testing.assert_array_equal(pk.x, again.x)
    np.testing.assert_array_equal(pk.radius, again.radius)
    other, _ = pack_cylinder(D, H, SMALL, seed=12, threads=1, generator=V1)
    assert other.x.shape != pk.x.shape or not np.array_equal(other.x, pk.x)


def test_the_packing_is_the_same_on_every_machine(small_packing):
    """The packing's bytes, pinned: every power, cosine and sine of the generator
    and every sphere mass of its packing DEM is the C library's (`core.libm`), not
    NumPy's ufuncs, whose AVX-512 builds (X86_V4) round some results 1 ulp
    otherwise, and the packing DEM turns one ulp into another packing (905
    spheres here on an AVX2 AMD EPYC, 900 on an AVX-512 one while the masses took
    NumPy's power; a D 50 x 100 mm cylinder 9978 and 9965 while the generator
    did). The digest is that of AVX2 and AVX-512 AMD EPYCs alike; a machine that
    gives another has a CPU-dependent step in the generator or the packing DEM
    (`test_numpys_avx512_builds_change_no_number` finds NumPy's)."""
    import hashlib
    pk, report = small_packing
    digest = hashlib.sha256(np.ascontiguousarray(pk.x).tobytes() + pk.radius.tobytes()
                            + pk.phase.tobytes()).hexdigest()
    assert (len(pk), report.steps) == (905, 35200)
    assert digest == "4234c012b8a1959d4b20501e04d31100406c364875e5cfffbbadd4552c11e540"


DIGESTS = """
import hashlib, sys
import numpy as np
from dem_size.config import Grading
from dem_size.core.bonds import create_bonds, strength_factors
from dem_size.core.simulation import sphere_mass_inertia
from dem_size.experiment.triaxial import Membrane
from dem_size.specimen.generate import pack_cylinder
try:  # NumPy >= 2.0: which build of np.power this CPU takes
    from numpy.lib.introspect import opt_func_info
    print("X86_V4" in opt_func_info(func_name="^power$")["power"]["ddd"]["current"])
except ImportError:
    print("unknown")
grading = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                  aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))
pk, _ = pack_cylinder(0.016, 0.012, grading, seed=11, threads=1, generator="1")
fire, _ = pack_cylinder(0.016, 0.012, grading, seed=11, threads=1, generator="2")
bonds = create_bonds(pk.x, pk.radius, pk.phase, 1.0)
mid = 0.5 * (pk.x[bonds.i] + pk.x[bonds.j])
parts = [pk.x, pk.radius, fire.x, fire.radius, *sphere_mass_inertia(pk.radius, np.full(len(pk), 2400.0)),
         strength_factors(bonds.family, (5.0, 10.0), 3),
         strength_factors(bonds.family, (5.0, 10.0), 3, mid, 4e-3),
         Membrane(2e-3, 0.008, 0.012).inward]
for a in parts:
    print(hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest())
"""


def test_numpys_avx512_builds_change_no_number():
    """The packings of both generators, the sphere masses, the bond strength
    factors (independent and correlated) and the membrane's directions, computed
    by NumPy's AVX-512 builds and (NPY_DISABLE_CPU_FEATURES=X86_V4) by its AVX2
    ones: the same bytes."""
    import os
    import subprocess
    import sys
    out = []
    for disable in ("", "X86_V4"):
        env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": disable}
        run = subprocess.run([sys.executable, "-c", DIGESTS], env=env, capture_output=True,
                             text=True)
        assert run.returncode == 0, run.stderr
        out.append(run.stdout.split())
    if out[0][0] != "True":
        pytest.skip("this CPU has no AVX-512 (X86_V4) builds of NumPy's ufuncs to compare")
    assert out[1][0] == "False"  # the second run did take the AVX2 builds
    assert out[0][1:] == out[1][1:]


def test_the_c_librarys_functions_are_pythons():
    from dem_size.core.libm import cos, cos_sin, log1p, power
    rng = np.random.default_rng(3)
    base, exponent = rng.random(2000) * 4.0 + 1e-3, rng.random(2000) * 6.0 - 3.0
    assert power(base, exponent).tolist() == [b ** e for b, e in zip(base.tolist(),
                                                                     exponent.tolist())]
    assert power(base, 3.0).tolist() == [b ** 3.0 for b in base.tolist()]
    grid = power(base.reshape(40, 50), 0.5)
    assert grid.shape == (40, 50) and grid.ravel().tolist() == [b ** 0.5 for b in base.tolist()]
    c, s = cos_sin(base)
    assert c.tolist() == [math.cos(a) for a in base.tolist()] == cos(base).tolist()
    assert s.tolist() == [math.sin(a) for a in base.tolist()]
    u = rng.random(2000)
    assert log1p(-u).tolist() == [math.log1p(-v) for v in u.tolist()]


def test_the_packing_dems_shortcuts_change_no_number(tiny_packing, monkeypatch):
    # the packing DEM's list is taken from a wider one (PACKING_SEARCH_SKIN_RATIO)
    # between its neighbour searches, and its steps skip the rotations and take
    # the contacts' forces by blocks, without a branch: every contact is in
    # every list and no force can turn a frictionless sphere, so the packing is
    # the same bit for bit as with the core's list, searched at every rebuild,
    # and the full step, with far fewer searches.
    # A 16 x 12 mm cylinder (about 220 spheres, 4 times fewer than the module's):
    # the full step's packing is the suite's slowest
    from dem_size.core import kernels, simulation
    from dem_size.specimen import generate

    searches = []
    original = kernels.neighbour_pairs

    def counted(x, radius, scale, skin, *rest):
        searches.append(skin / radius.min())
        return original(x, radius, scale, skin, *rest)

    monkeypatch.setattr(simulation.kernels, "neighbour_pairs", counted)
    d, h = TINY
    fast, fast_report = pack_cylinder(d, h, SMALL, seed=11, threads=1, generator=V1)
    n_fast = len(searches)
    assert generate.PACKING_SEARCH_SKIN_RATIO > generate.PACKING_LIST_SKIN_RATIO
    assert max(searches) == pytest.approx(generate.PACKING_SEARCH_SKIN_RATIO)
    monkeypatch.setattr(generate, "PACKING_LIST_SKIN_RATIO", None)
    monkeypatch.setattr(generate, "PACKING_SEARCH_SKIN_RATIO", None)
    monkeypatch.setattr(generate, "PACKING_TRANSLATION_ONLY", False)
    full, full_report = pack_cylinder(d, h, SMALL, seed=11, threads=1, generator=V1)
    assert len(fast) > 150
    np.testing.assert_array_equal(fast.x, full.x)
    np.testing.assert_array_equal(fast.radius, full.radius)
    np.testing.assert_array_equal(tiny_packing[0].x, fast.x)
    assert fast_report.steps == full_report.steps
    assert fast_report.solid_fraction == full_report.solid_fraction
    assert fast_report.mean_overlap_ratio == full_report.mean_overlap_ratio
    # the rotational energy of round-off torques is all the full step adds
    assert fast_report.kinetic_energy_j == pytest.approx(full_report.kinetic_energy_j,
                                                         rel=1e-9)
    assert max(searches[n_fast:]) == pytest.approx(0.3)
    assert 3 * n_fast < len(searches) - n_fast


def test_a_list_narrower_than_the_core_skin_is_refused():
    from dem_size.core import BondSet, ModelParameters, Simulation

    x = np.array([[0.0, 0.0, 0.0], [3e-3, 0.0, 0.0]])
    with pytest.raises(ValueError, match="list_skin_ratio"):
        Simulation(x, np.full(2, 1e-3), np.zeros(2, np.int8), BondSet.empty(),
                   ModelParameters(), list_skin_ratio=0.1)


def test_cache_reuses_a_packing_and_keys_by_everything(tmp_path):
    d, h = TINY  # four packings made: the small cylinder of the shortcuts' test
    a, rec = cached_packing(d, h, SMALL, 11, cache_dir=tmp_path, threads=1)
    files = sorted(p.name for p in tmp_path.iterdir())
    # the CSV, its record, and the lock that runs sharing the packing wait on
    assert [f.rsplit(".", 1)[1] for f in files] == ["csv", "json", "lock"]
    b, rec2 = cached_packing(d, h, SMALL, 11, cache_dir=tmp_path)
    np.testing.assert_array_equal(a.x, b.x)  # the one made and the one read are the same
    assert rec2["key"] == rec["key"]
    # a half-written entry (no record) is made again, never used
    (tmp_path / files[1]).unlink()
    c, _ = cached_packing(d, h, SMALL, 11, cache_dir=tmp_path, threads=1)
    np.testing.assert_allclose(a.x, c.x, rtol=1e-8)
    # an entry made before the masses took the C library's pow (a record without
    # its arithmetic) is made again, once: a stale packing put there is replaced
    meta = tmp_path / files[1]
    old = json.loads(meta.read_text())
    assert old["arithmetic"] == ARITHMETIC
    csv = tmp_path / files[0]
    write_packing_csv(Packing(a.x + 1e-4, a.radius, a.phase), csv)
    assert read_packing_csv(csv).x[0, 0] == pytest.approx(a.x[0, 0] + 1e-4)
    del old["arithmetic"]
    meta.write_text(json.dumps(old))
    e, rec3 = cached_packing(d, h, SMALL, 11, cache_dir=tmp_path, threads=1)
    np.testing.assert_allclose(e.x, a.x, rtol=1e-8)  # made again, not the stale file
    assert rec3["arithmetic"] == ARITHMETIC
    np.testing.assert_allclose(read_packing_csv(csv).x, a.x, rtol=1e-8)
    cached_packing(d, h, SMALL, 13, cache_dir=tmp_path, threads=1)
    assert len(list(tmp_path.glob("*.csv"))) == 2


def test_pack_command_refuses_a_negative_diameter(tmp_path):
    res = CliRunner().invoke(main, ["pack", "--diameter-mm", "-5", "--aspect-ratio", "2",
                                    "--out", str(tmp_path / "p.csv")])
    assert res.exit_code == 2 and "--diameter-mm must be > 0" in res.output
    assert not (tmp_path / "p.csv").exists()
