"""The energy budget of a scene (docs/model.md, Energy): plain functions of a
`Simulation`'s state, which they read and never change.

Stored energy (kinetic, elastic) plus what was dissipated (local damping, slip,
bond softening and breakage, particles parked after flying off) must equal what
the initial state and the platens supplied, to the integration error; the
stability check (`timestep.check_stability`) relies on that.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import kernels

if TYPE_CHECKING:
    from .simulation import Simulation


def kinetic_energy(sim: Simulation) -> float:
    """Translational + rotational kinetic energy at the current step [J] (held
    particles, the grips, excluded)."""
    return kernels.kinetic_energy(sim.v, sim.w, sim.force, sim.torque, sim.inv_mass,
                                  sim.inv_inertia, sim.dt)


def elastic_energy(sim: Simulation) -> float:
    """Energy stored in the bonds, contacts and platen and wall contacts [J]."""
    bi, bj, geom, state = sim._live_i, sim._live_j, sim._live_geom, sim._live_state
    shear_ratio = sim.params.contact_shear_ratio
    e = kernels.bond_elastic_energy(sim.x, sim.theta, bi, bj, geom, sim._live_family,
                                    sim._live_kappa, state, sim.family_params,
                                    sim.params.rotational_stiffness_factor)
    e += kernels.contact_elastic_energy(sim.x, sim.radius, sim.phase_modulus, sim.phase,
                                        shear_ratio, sim.pair_i, sim.pair_j, sim.pair_us,
                                        sim.pair_roll)
    broken = np.flatnonzero(state)
    if broken.shape[0]:  # broken live bonds are contacts, their history in the geometry
        e += kernels.contact_elastic_energy(
            sim.x, sim.radius, sim.phase_modulus, sim.phase, shear_ratio, bi[broken],
            bj[broken], np.ascontiguousarray(geom[broken, kernels.GEOM_D0:kernels.GEOM_D0 + 3]),
            sim._live_roll[broken] if sim.rolling else sim._live_roll)
    for cand, side, z in ((sim.bottom_candidates, 1, sim.platen_z_bottom),
                          (sim.top_candidates, -1, sim.platen_z_top)):
        e += kernels.platen_elastic_energy(sim.x, sim.radius, sim.phase_modulus, sim.phase,
                                           shear_ratio, cand, side, z, sim.platen_us)
    e += kernels.wall_elastic_energy(sim.x, sim.radius, sim.phase_modulus, sim.phase,
                                     sim.wall_candidates, sim.wall_radius)
    return e


def total_energy(sim: Simulation) -> float:
    """Kinetic + elastic energy [J]."""
    return kinetic_energy(sim) + elastic_energy(sim)


def platen_work(sim: Simulation) -> float:
    """Work done by the platens on the particles so far [J], the grips' (held
    particles, `Simulation.hold`) included: the kick books a grip's work on the
    specimen, negated, in its ``damping_work`` entry."""
    grips = float(sim.damping_work[sim.inv_mass == 0.0].sum())
    return float(sim.platen_slots[kernels.PLATEN_WORK]) - grips


def energy_budget(sim: Simulation) -> dict[str, float]:
    """Where the energy went since the reference state [J]
    (`Simulation.reset_energy_reference`): the work of the platens and of a
    triaxial test's membrane, and the energy of the initial state
    (``supplied_j``), against what is stored
    (elastic, kinetic; the rolling springs' included) and what was dissipated
    by the local damping, by slip (particle contacts, broken bonds and platen
    contacts, and the caps of a rolling resistance) and by the bonds
    (softening and breakage), and the kinetic energy of the particles parked
    after flying off (``ejected_j``, `Simulation._park_escaped`).
    ``balance_error`` = |supplied - accounted| / supplied (0 when nothing was
    supplied)."""
    d = sim.dissipation.sum(axis=0)
    platen_friction = sim.platen_slots[kernels.PLATEN_FRICTION_WORK]
    out = {
        "platen_work_j": platen_work(sim),
        "membrane_work_j": sim.membrane_work,
        "initial_j": float(sim.initial_energy),
        "elastic_j": elastic_energy(sim),
        "kinetic_j": kinetic_energy(sim),
        "damping_j": float(sim.damping_work[sim.inv_mass > 0.0].sum()),
        "friction_j": float(d[kernels.DISS_FRICTION] + platen_friction),
        "platen_friction_j": float(platen_friction),
        "bond_softening_j": float(d[kernels.DISS_SOFTENING]),
        "bond_breakage_j": float(d[kernels.DISS_BREAKAGE]),
        "ejected_j": sim.ejected_energy,
    }
    out["bond_dissipation_j"] = out["bond_softening_j"] + out["bond_breakage_j"]
    supplied = out["platen_work_j"] + out["membrane_work_j"] + out["initial_j"]
    accounted = (out["elastic_j"] + out["kinetic_j"] + out["damping_j"]
                 + out["friction_j"] + out["bond_dissipation_j"] + out["ejected_j"])
    out["supplied_j"] = supplied
    out["accounted_j"] = accounted
    out["balance_error"] = abs(supplied - accounted) / supplied if supplied > 0 else 0.0
    return out
