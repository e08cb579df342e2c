"""The critical time step of the explicit integration and the check that a run
stays stable (MODEL.md section 6): plain functions of a `Simulation`'s state.

The stiffnesses here are numpy twins of the kernels' `_contact_stiffness` and
`_platen_stiffness`, vectorised over pairs. The contact one groups
pi (Rb^2) where the kernel computes (pi Rb) Rb: merging the two would move
dt_crit, and so every run, by an ulp; kept until a result change is allowed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import energy, kernels

if TYPE_CHECKING:
    from .simulation import Simulation


class InstabilityError(RuntimeError):
    """The integration blew up (non-finite state, energy growing without bound,
    particles flying off). The message says what to change."""


def contact_stiffness(ri: np.ndarray, rj: np.ndarray, ei: np.ndarray, ej: np.ndarray
                      ) -> np.ndarray:
    """k_n = pi Rb^2 / (r_i / E_i + r_j / E_j), Rb = min(r_i, r_j), per pair."""
    return math.pi * np.minimum(ri, rj) ** 2 / (ri / ei + rj / ej)


def platen_stiffness(r: np.ndarray, e: np.ndarray) -> np.ndarray:
    """k_n = pi r E of a sphere against a rigid platen or wall."""
    return math.pi * r * e


def rolling_stiffness(ks, ri, rj):
    """k_r = k_t Rbar^2, Rbar = r_i r_j / (r_i + r_j): the rolling and twisting
    spring of a contact (`kernels._rolling_moment`)."""
    return ks * (ri * rj / (ri + rj)) ** 2


def critical_time_step(sim: Simulation, candidates=None) -> float:
    """dt_crit = min_i min(sqrt(m_i / K_i), sqrt(I_i / K_i^rot)) (MODEL.md
    section 6), with K_i the sum of the normal stiffnesses of the bonds, the
    candidate contacts and the platen acting on i, and K_i^rot the sum of
    the bending/twisting stiffnesses, of the shear stiffnesses times the
    squared arm and of the rolling springs (`kernels._rolling_moment`) of
    the contacts and of the bonds once broken. ``candidates``: (pair_i,
    pair_j, bottom, top, wall), the
    candidate contacts to count (default the simulation's neighbour list and
    platen and wall candidates)."""
    if candidates is None:
        candidates = (sim.pair_i, sim.pair_j, sim.bottom_candidates, sim.top_candidates,
                      sim.wall_candidates)
    pair_i, pair_j, bottom, top, wall = candidates
    b = sim.bonds
    prm = sim.params
    e = sim.phase_modulus
    k_trans = np.zeros(sim.n)
    k_rot = np.zeros(sim.n)
    if len(b):
        # a bonded pair is a contact once broken: take the stiffer of the two
        ri, rj = sim.radius[b.i], sim.radius[b.j]
        kn_contact = contact_stiffness(ri, rj, e[sim.phase[b.i]], e[sim.phase[b.j]])
        kn = np.maximum(sim.bond_normal_stiffness, kn_contact)
        alpha = np.maximum(sim.family_params[:, kernels.FAM_SHEAR_RATIO][b.family],
                           prm.contact_shear_ratio)
        ks = alpha * kn
        kbt = prm.rotational_stiffness_factor * kn * b.rb ** 2 * 0.5 * np.maximum(0.5, alpha)
        if prm.rolling_friction > 0:  # the broken bond's rolling spring, if stiffer
            kbt = np.maximum(kbt, rolling_stiffness(prm.contact_shear_ratio * kn_contact,
                                                    ri, rj))
        arm_i = b.l0 * ri / (ri + rj)
        arm_j = b.l0 * rj / (ri + rj)
        np.add.at(k_trans, b.i, kn)
        np.add.at(k_trans, b.j, kn)
        np.add.at(k_rot, b.i, kbt + ks * arm_i ** 2)
        np.add.at(k_rot, b.j, kbt + ks * arm_j ** 2)
    if pair_j.shape[0]:
        i, j = pair_i, pair_j
        ri, rj = sim.radius[i], sim.radius[j]
        kn = contact_stiffness(ri, rj, e[sim.phase[i]], e[sim.phase[j]])
        ks = prm.contact_shear_ratio * kn
        np.add.at(k_trans, i, kn)
        np.add.at(k_trans, j, kn)
        kr = rolling_stiffness(ks, ri, rj) if prm.rolling_friction > 0 else 0.0
        np.add.at(k_rot, i, ks * ri ** 2 + kr)
        np.add.at(k_rot, j, ks * rj ** 2 + kr)
    for cand in (bottom, top):
        kn = platen_stiffness(sim.radius[cand], e[sim.phase[cand]])
        k_trans[cand] += kn
        k_rot[cand] += prm.contact_shear_ratio * kn * sim.radius[cand] ** 2
    cand = wall
    k_trans[cand] += platen_stiffness(sim.radius[cand], e[sim.phase[cand]])
    with np.errstate(divide="ignore"):
        dt_t = np.sqrt(sim.mass / k_trans)
        dt_r = np.sqrt(1.0 / (sim.inv_inertia * k_rot))
    dt = float(min(dt_t.min(initial=math.inf), dt_r.min(initial=math.inf)))
    if not math.isfinite(dt):
        raise ValueError("no stiffness acts on any particle: nothing to integrate")
    return dt


def _hint(sim: Simulation) -> str:
    return (f"The time step is too large for these stiffnesses: lower dt_safety "
            f"(now {sim.params.dt_safety:g}; up to 2.0 was measured stable on the specimens "
            f"a study can hold, benchmarks/dt_safety_small_specimens.txt) or check the bond "
            f"and contact moduli against the particle densities.")


def check_finite_positions(sim: Simulation) -> None:
    """Raise InstabilityError if a position is not finite (before a rebuild,
    which could not bin such a particle)."""
    if not np.isfinite(sim.x).all():
        raise InstabilityError(
            f"Unstable run: non-finite positions at step {sim.step_count}. {_hint(sim)}")


def check_stability(sim: Simulation, energy_tolerance: float) -> None:
    """Raise InstabilityError if the state is non-finite, the energy budget
    holds more than the platens and the initial state supplied (by the fraction
    ``energy_tolerance``), or particles (other than parked ones) have moved
    more than the specimen's size."""
    hint = _hint(sim)
    where = f"at step {sim.step_count} (dt = {sim.dt:.3e} s)"
    if not (np.isfinite(sim.x).all() and np.isfinite(sim.v).all()
            and np.isfinite(sim.w).all()):
        raise InstabilityError(f"Unstable run: non-finite positions or velocities {where}. "
                               + hint)
    # the stored energy plus what damping, friction and the bonds dissipated
    # is what the initial state and the platens supplied, to the integration
    # error: much more means that the integration creates energy
    b = energy.energy_budget(sim)
    supplied = max(b["supplied_j"], 0.0)
    excess = b["accounted_j"] - supplied
    if excess > energy_tolerance * supplied + 1e-300:
        raise InstabilityError(
            f"Unstable run: the stored and dissipated energy {b['accounted_j']:.3e} J "
            f"exceed the {supplied:.3e} J that the platens and the initial state supplied "
            f"{where}: the integration creates energy. " + hint)
    drift = np.abs(sim.x - sim.x0)[~sim.parked].max(initial=0.0)
    if drift > sim.extent:
        raise InstabilityError(
            f"Unstable run: a particle moved {drift:.3e} m, more than the specimen size "
            f"{sim.extent:.3e} m, {where}. " + hint)
