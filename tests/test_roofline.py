"""The layout the bond law is timed on (issue 17, the roofline), and the probe
that times the parts of a step: it must run the same kernels on the same state
as a step does, or its times say nothing about the step."""

import copy

import numpy as np

from dem_size.core import kernels
import helpers


def test_bond_constants_stay_column_major_through_compaction():
    """The bond law reads each bond constant as contiguous numbers (rows of
    bond_geom.T); a row-major copy would still give the same numbers, only
    slower, so nothing else would notice the layout being lost."""
    sim = helpers.breaking_block()
    assert sim.bond_geom.flags.f_contiguous and sim.bond_geom.shape[1] == kernels.N_GEOM
    sim.run(4000)
    assert sim.n_compactions > 0  # bonds broke and left the bond loop
    assert sim._live_geom.flags.f_contiguous
    assert sim._live_geom.shape[0] < sim.bond_geom.shape[0]


def test_probe_runs_the_step_kernels_on_the_state():
    sim = helpers.lattice_sim((4, 4, 4), jitter=0.02, seed=3)
    rng = np.random.default_rng(1)
    sim.x += 1e-7 * rng.standard_normal(sim.x.shape)  # strain every bond a little
    sim.theta += 1e-5 * rng.standard_normal(sim.theta.shape)
    probe = copy.deepcopy(sim)
    args = (probe._particles(), probe._live_bonds(), probe._pairs(), probe._chunks(),
            probe._platen_state(), probe._law(), probe.dt, probe.params.local_damping)

    sim.evaluate_forces()
    kernels.roofline_probe(kernels.PROBE_INTERACTIONS, 1, *args)
    assert np.abs(sim.force).max() > 0.0
    np.testing.assert_array_equal(probe.force, sim.force)
    np.testing.assert_array_equal(probe.torque, sim.torque)

    x_before = probe.x.copy()
    kernels.kick_drift(sim._particles(), sim.params.local_damping, sim.dt, np.inf, True, True)
    kernels.roofline_probe(kernels.PROBE_KICK_DRIFT, 1, *args)
    assert not np.array_equal(probe.x, x_before)
    np.testing.assert_array_equal(probe.x, sim.x)
    np.testing.assert_array_equal(probe.v, sim.v)

    # the bond passes alone change nothing in the state
    kappa, force = probe.bond_kappa.copy(), probe.force.copy()
    check = kernels.roofline_probe(kernels.PROBE_BOND_LAW, 3, *args)
    assert np.isfinite(check)
    np.testing.assert_array_equal(probe.bond_kappa, kappa)
    np.testing.assert_array_equal(probe.force, force)
