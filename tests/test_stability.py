"""Numerical stability (issue 6): extreme but legal parameters finish with finite
results or stop with a message naming the cause, never hang and never write a
non-finite number; the energy bookkeeping is the same on any number of threads."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dem_size.core import InstabilityError, Platens, Simulation, create_bonds
from dem_size.experiment.compression import Loading, run_compression
from dem_size.specimen.packing import Packing
from dem_size.store.runfile import ResultError, write_run
from helpers import family, lattice, params

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "stress_stability.py"


def block():
    x, radius, phase = lattice((5, 5, 8), jitter=0.02, seed=3, aggregate_fraction=0.3)
    return Packing(x, radius, phase)


def weak_params(**kw):
    weak = family(tensile_strength=1e6, cohesion=2e6, softening_ratio=1.0, moment_factor=0.5)
    return params(families=(weak, weak), local_damping=0.3, **kw)


def test_stress_script_runs_every_extreme_case_to_an_end():
    # a separate process with a deadline: no case may hang. 60 transits to the
    # peak (a quarter of the default) keep the stiff-aggregate case, whose time
    # step is 30 times shorter, to seconds; fast_loading keeps its own 1
    proc = subprocess.run([sys.executable, str(SCRIPT), "--lattice", "--json", "--timeout", "60",
                           "--sweep", "1,2,3", "--transits", "60"],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    rows = out["cases"] + out["sweep"]
    assert len(out["cases"]) >= 12
    for r in rows:
        assert r["outcome"] in ("finished", "unstable", "refused"), r
        if r["outcome"] == "finished":
            assert r["written"] and not r["non_finite_attrs"], r
            assert math.isfinite(r["peak_stress_mpa"]) and r["peak_stress_mpa"] > 0, r
            assert r["energy_balance_error"] < 0.02, r
        else:  # the message names the cause and what to change
            assert "dt_safety" in r["message"] or "bonds" in r["message"], r
    by_name = {r["case"]: r for r in out["cases"]}
    assert by_name["baseline"]["transits_to_peak"] == 60
    assert by_name["fast_loading"]["transits_to_peak"] == 1
    assert all(r["transits_to_peak"] == 60 for r in out["sweep"])
    # the lattice has gaps of 0.1 r: gamma near 0 bonds nothing, which is refused
    assert by_name["gamma_0.001"]["outcome"] == "refused"
    assert by_name["unbreakable_bonds"]["stop_reason"] == "strain limit"
    assert by_name["unbreakable_bonds"]["broken_bonds"] == 0
    # the stiff aggregates' first platen contact must not pass for the peak
    assert by_name["stiff_aggregate_x1000"]["broken_bonds"] > 0
    # The time step's margin, bounded from both sides. The default dt_safety 1
    # must run. Leapfrog is unstable once omega_max dt > 2, and dt_crit is within
    # a small factor of 1 / omega_max (it is exactly that for a sphere on one
    # spring, tests/test_laws_contacts_motion.py), so dt_safety 3 must fail; a
    # dt_crit grown too conservative (3 stable) or too bold (1 unstable) fails here.
    sweep = {r["dt_safety"]: r["outcome"] for r in out["sweep"]}
    assert sweep[1.0] == "finished" and sweep[3.0] == "unstable"
    assert 1.0 <= out["largest_stable_dt_safety"] < 3.0
    assert out["dt_crit_s"] > 0


def test_three_times_the_critical_step_stops_a_compression_test():
    with pytest.raises(InstabilityError, match="lower dt_safety"):
        run_compression(block(), weak_params(dt_safety=3.0), Loading(), threads=1)


@pytest.mark.parametrize("name, prm, loading", [
    ("no damping, fast", dict(local_damping=0.0), dict(transits_to_peak=1.0)),
    ("fixed ends", {}, dict(end_friction=math.inf, transits_to_peak=5.0)),
])
def test_extreme_runs_close_their_energy_balance(name, prm, loading):
    kw = dict(families=weak_params().families, local_damping=0.3)
    kw.update(prm)
    res = run_compression(block(), params(**kw), Loading(**loading), threads=1)
    for col, arr in res.curve.items():
        assert np.all(np.isfinite(arr)), col
    assert res.attrs["energy_balance_error"] < 0.02, name


def test_a_non_finite_curve_is_never_written(tmp_path):
    res = run_compression(block(), weak_params(), Loading(transits_to_peak=2.0), threads=1)
    res.curve["stress_mpa"][3] = math.nan
    with pytest.raises(ResultError, match="stress_mpa"):
        write_run(tmp_path / "run.h5", res, "{}", seed=0)
    assert not list(tmp_path.iterdir())


def breaking(threads):
    prm = weak_params()
    x, radius, phase = lattice((6, 6, 10), jitter=0.02, seed=5, aggregate_fraction=0.3)
    zb, zt = float((x[:, 2] - radius).min()), float((x[:, 2] + radius).max())
    sim = Simulation(x, radius, phase, create_bonds(x, radius, phase, prm.gamma), prm,
                     platens=Platens(zb, zt, speed=20.0 * (zt - zb), end_friction=0.4),
                     threads=threads, chunk_particles=50)
    sim.run(1500)
    return sim


def test_energy_budget_is_identical_on_one_and_two_threads():
    # (the curves of a compression test are compared across threads in
    # test_simulate.py; this adds the energy terms, over several chunks)
    one, two = breaking(1), breaking(2)
    assert one.chunk_first.shape[0] > 4 and (one.bond_state != 0).sum() > 20
    np.testing.assert_array_equal(one.damping_work, two.damping_work)
    np.testing.assert_array_equal(one.dissipation, two.dissipation)
    assert one.energy_budget() == two.energy_budget()
    b = one.energy_budget()
    assert b["friction_j"] > 0 and b["bond_dissipation_j"] > 0 and b["damping_j"] > 0
