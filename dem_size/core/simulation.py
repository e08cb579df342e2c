"""The DEM scene: state arrays and the step loop around the kernels.

A `Simulation` owns the structure-of-arrays state of N spheres, their bonds, the
neighbour list and the two platens, and advances it with `run(n_steps)`. It does
no I/O; the experiment layer reads its state between calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..threads import choose_threads
from . import kernels
from .bonds import BondSet, bond_csr
from .params import FAMILY_NAMES, ModelParameters


class InstabilityError(RuntimeError):
    """The integration blew up (non-finite state, energy growing without bound,
    particles flying off). The message says what to change."""


@dataclass(frozen=True)
class Platens:
    """Two rigid planes normal to z under displacement control.

    z_bottom, z_top: initial positions [m]. speed: speed of each platen towards
    the other [m/s] (the axial strain rate is 2 speed / H). end_friction:
    Coulomb coefficient of the particle-platen contacts; 0 = frictionless,
    math.inf = fixed (no slip)."""

    z_bottom: float
    z_top: float
    speed: float = 0.0
    end_friction: float = 0.0
    wall_radius: float = math.inf  # a rigid cylindrical wall about z (for packing)


@dataclass(frozen=True)
class BreakLog:
    """Every bond break: step (K,) int64, bond index (K,) int64, position of the
    bond's contact point (K, 3) [m], family (K,) int8 and mode (K,) int8
    (kernels.BOND_BROKEN_TENSION or BOND_BROKEN_SHEAR)."""

    step: np.ndarray
    bond: np.ndarray
    position: np.ndarray
    family: np.ndarray
    mode: np.ndarray


def _check_bonds(bonds: BondSet, n: int) -> None:
    """The kernels rely on bonds sorted by (i, j) with i < j < n."""
    i, j = bonds.i, bonds.j
    if len(bonds) == 0:
        return
    if not (np.all(i < j) and i.min() >= 0 and j.max() < n):
        raise ValueError("bonds must join particles i < j of the specimen "
                         "(build them with create_bonds or BondSet.from_pairs)")
    if not np.all((np.diff(i) > 0) | ((np.diff(i) == 0) & (np.diff(j) > 0))):
        raise ValueError("bonds must be sorted by (i, j) without repeats "
                         "(build them with create_bonds or BondSet.from_pairs)")


class Simulation:
    """A bonded-particle assembly between two platens.

    threads: Numba threads of the steps; None (the default): chosen at the first
    `run` by `dem_size.threads.choose_threads` (one, unless more are free and a
    short probe of this scene finds them faster). Results do not depend on it.
    Arrays (N particles, B bonds, P contact candidates), all C-contiguous:
    x, v, theta, w, force, torque: (N, 3) float64 position [m], mid-step velocity
        [m/s], accumulated rotation [rad], mid-step angular velocity [rad/s], and
        the damped force [N] / torque [N m] of the last step.
    x0: (N, 3) positions when the bonds were created; theta counts from then.
    radius, inv_mass, inv_inertia: (N,) float64; phase: (N,) int8.
    bonds: the `BondSet` (i, j sorted; l0 and rb are views of bond_geom).
    bond_geom: (B, 8) each bond's constants (kernels.GEOM_*: d_ij(0), L0, rho_i,
        k_n, Rb, onset opening); once a bond breaks, its d_ij(0) columns hold the
        tangential history of the contact it has become.
    bond_kappa: (B,) the largest equivalent opening reached [m]; bond_state: (B,)
        int8 (kernels.BOND_*).
    pair_*: the neighbour list (candidate contacts of unbonded pairs), grouped by
        the first particle, with its tangential histories pair_us (P, 3).
    chunk_*: the fixed chunks of the force sums and their buffer (see kernels).
    damping_work: (N,) energy the local damping took out of each particle [J];
    dissipation: (n_chunks, kernels.N_DISSIPATION) energy dissipated by the
        interactions each chunk owns (slip, bond softening, bond breakage) [J];
        with platen[PLATEN_WORK] and platen[PLATEN_FRICTION_WORK] they make up
        the energy budget (`energy_budget`).
    """

    def __init__(self, x: np.ndarray, radius: np.ndarray, phase: np.ndarray, bonds: BondSet,
                 params: ModelParameters, platens: Platens | None = None,
                 threads: int | None = None, log_capacity: int = 4096,
                 chunk_particles: int = 2048):
        _check_bonds(bonds, x.shape[0])
        if log_capacity < 1 or chunk_particles < 1:
            raise ValueError("log_capacity and chunk_particles must be >= 1")
        self.params = params
        self.threads = threads
        # the force sums run per chunk of this many particles (see kernels); the
        # cut is one of the inputs, independent of the number of threads
        self.chunk_particles = int(chunk_particles)
        n = x.shape[0]
        self.n = n
        self.x = np.ascontiguousarray(x, dtype=np.float64).copy()
        self.radius = np.array(radius, dtype=np.float64)  # own copy: packing grows it
        self.phase = np.ascontiguousarray(phase, dtype=np.int8)
        mass = 4.0 / 3.0 * math.pi * self.radius ** 3 * params.phase_density()[self.phase]
        self.mass = mass
        self.inv_mass = 1.0 / mass
        self.inv_inertia = 1.0 / (0.4 * mass * self.radius ** 2)
        self.v = np.zeros((n, 3))
        self.w = np.zeros((n, 3))
        self.theta = np.zeros((n, 3))
        self.force = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.x0 = self.x.copy()
        self.x_ref = self.x.copy()
        self.platen_us = np.zeros((n, 2))
        self.damping_work = np.zeros(n)

        nb = len(bonds)
        self.family = params.family_table()
        self.bond_geom = self._bond_geometry(bonds)
        # keep one copy of L0 and Rb: the bond set's arrays become views of the constants
        self.bonds = BondSet(bonds.i, bonds.j, self.bond_geom[:, kernels.GEOM_L0],
                             self.bond_geom[:, kernels.GEOM_RB], bonds.family)
        self.pstate = np.zeros((n, kernels.N_PS))
        self.bond_kappa = np.zeros(nb)
        self.bond_state = np.zeros(nb, dtype=np.int8)
        self.bond_start = bond_csr(n, self.bonds)
        # the bonds the kernels loop over ("live" bonds): all of them at first (the
        # same arrays); `rebuild` drops the broken ones (`compact_fraction`)
        self._live = np.arange(nb, dtype=np.int64)  # index of each live bond in `bonds`
        self._live_i, self._live_j = self.bonds.i, self.bonds.j
        self._live_family = self.bonds.family
        self._live_geom, self._live_kappa = self.bond_geom, self.bond_kappa
        self._live_state, self._live_start = self.bond_state, self.bond_start
        self.n_compactions = 0

        self.phase_modulus = params.phase_modulus()
        self.phase_friction = params.phase_friction()
        self.skin = params.verlet_skin_ratio * float(self.radius.min())

        p = platens or Platens(z_bottom=-math.inf, z_top=math.inf)
        self.platens = p
        self.platen = np.zeros(kernels.N_PLATEN_SLOTS)
        self.platen[kernels.PLATEN_Z_BOTTOM] = p.z_bottom
        self.platen[kernels.PLATEN_Z_TOP] = p.z_top
        self.platen[kernels.PLATEN_WALL_RADIUS] = p.wall_radius
        self.end_friction = float(p.end_friction)
        self.platen_speed = float(p.speed)

        self.log_step = np.zeros(log_capacity, dtype=np.int64)
        self.log_bond = np.zeros(log_capacity, dtype=np.int64)
        self.log_position = np.zeros((log_capacity, 3))
        self.n_logged = 0
        self._breaks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

        self.step_count = 0
        self.n_rebuilds = 0
        self._drifted = False
        self.pair_start = np.zeros(n + 1, dtype=np.int64)
        self.pair_j = np.zeros(0, dtype=np.int64)
        self.pair_us = np.zeros((0, 3))
        # a particle that leaves the specimen's box by more than half its size is
        # parked where it is (`_park_escaped`)
        lo, hi = (self.x - self.radius[:, None]).min(axis=0), (self.x + self.radius[:, None]).max(axis=0)
        margin = 0.5 * float(np.max(hi - lo)) if n else 0.0
        self._escape_lo, self._escape_hi = lo - margin, hi + margin
        self.parked = np.zeros(n, dtype=bool)
        self.ejected_energy = 0.0
        self.rebuild()

        self.dt_crit = self.critical_time_step()
        self.dt = params.dt_safety * self.dt_crit
        self.evaluate_forces()
        # start the leapfrog from rest: v_{1/2} = v_0 + dt F_0 / (2 m)
        self.v += 0.5 * self.dt * self.force * self.inv_mass[:, None]
        self.w += 0.5 * self.dt * self.torque * self.inv_inertia[:, None]
        self.reset_energy_reference()
        self._extent = float(np.max(np.ptp(self.x, axis=0))) + 2.0 * float(self.radius.max())

    def evaluate_forces(self) -> int:
        """Forces and torques of every interaction at the current state into
        ``force``/``torque`` (undamped), as the step would compute them; updates
        the history (damage, breaks, tangential springs) like a step does.
        Returns the number of bonds that broke."""
        n_broken = self._with_threads(lambda: kernels.all_forces(*self._force_args()))
        if n_broken:
            self._log_all_breaks()
        self._sync_bonds()
        return n_broken

    def _log_all_breaks(self) -> None:
        """Move every bond marked as just broken into the break log, draining the
        log as often as it fills."""
        while True:
            self.n_logged = kernels.collect_breaks(
                self.x, self.radius, self._live_i, self._live_j, self._live_state,
                self.step_count, self.log_step, self.log_bond, self.log_position, self.n_logged)
            full = self.n_logged >= self.log_step.shape[0]
            self._drain_log()
            if not full:
                return

    def _bond_geometry(self, bonds: BondSet) -> np.ndarray:
        """The constants of every bond, one row each (kernels.GEOM_*)."""
        g = np.zeros((len(bonds), kernels.N_GEOM))
        d = self.x[bonds.j] - self.x[bonds.i]
        g[:, kernels.GEOM_D0:kernels.GEOM_D0 + 3] = d
        # L0 with the kernels' arithmetic, so that u_n is 0 at creation (to an ulp)
        l0 = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
        g[:, kernels.GEOM_L0] = l0
        ri, rj = self.radius[bonds.i], self.radius[bonds.j]
        g[:, kernels.GEOM_RHO] = ri / (ri + rj)
        rb = np.minimum(ri, rj)
        g[:, kernels.GEOM_KN] = (self.family[:, kernels.FAM_MODULUS][bonds.family]
                                 * math.pi * rb ** 2 / l0)
        g[:, kernels.GEOM_RB] = rb
        g[:, kernels.GEOM_U0] = self.family[:, kernels.FAM_TENSILE_STRAIN][bonds.family] * l0
        return g

    def scale_radii(self, factor: float) -> None:
        """Grow (or shrink) every particle by ``factor`` in place, as packing
        does: masses, inertias, the neighbour list and the time step follow, and
        the energy now becomes the reference of the stability check (growing
        puts energy into the overlaps that no platen supplied). Only for a scene
        without bonds."""
        if len(self.bonds):
            raise ValueError("radii can only change before bonds are made")
        self.radius *= factor
        density = self.params.phase_density()[self.phase]
        self.mass = 4.0 / 3.0 * math.pi * self.radius ** 3 * density
        self.inv_mass = 1.0 / self.mass
        self.inv_inertia = 1.0 / (0.4 * self.mass * self.radius ** 2)
        self.skin = self.params.verlet_skin_ratio * float(self.radius.min())
        self.rebuild()
        self.dt_crit = self.critical_time_step()
        self.dt = self.params.dt_safety * self.dt_crit
        self.evaluate_forces()
        self.reset_energy_reference()

    def reset_energy_reference(self) -> None:
        """Take the energy now as the start of the energy budget (and of the
        stability check): the platen work and the dissipated energies restart
        from zero."""
        self.platen[kernels.PLATEN_WORK] = 0.0
        self.platen[kernels.PLATEN_FRICTION_WORK] = 0.0
        self.damping_work[:] = 0.0
        self.dissipation[:] = 0.0
        self.ejected_energy = 0.0
        self.initial_energy = self.total_energy()

    def set_velocity(self, v: np.ndarray, w: np.ndarray | None = None) -> None:
        """Give the particles velocities v [m/s] and w [rad/s] at the current step
        (the mid-step values are derived from them) and take the energy now as
        the reference of the stability check and the energy budget."""
        self.v[:] = v + 0.5 * self.dt * self.force * self.inv_mass[:, None]
        if w is not None:
            self.w[:] = w + 0.5 * self.dt * self.torque * self.inv_inertia[:, None]
        self.reset_energy_reference()

    # ------------------------------------------------------------------
    def _with_threads(self, fn):
        # threads=None: one thread until `run` chooses the count (dem_size.threads)
        old = numba.get_num_threads()
        numba.set_num_threads(1 if self.threads is None else self.threads)
        try:
            return fn()
        finally:
            numba.set_num_threads(old)

    def rebuild(self) -> None:
        """Rebuild the neighbour list and the platen candidates at the current
        positions, carrying the tangential history of surviving contacts."""
        n = self.n
        if not np.isfinite(self.x).all():
            raise InstabilityError(
                f"Unstable run: non-finite positions at step {self.step_count}. "
                f"The time step is too large for these stiffnesses: lower dt_safety "
                f"(now {self.params.dt_safety:g}; 0.5 or less is stable).")
        self._park_escaped()
        old_start, old_j, old_us = self.pair_start, self.pair_j, self.pair_us
        moved = self._compact_bonds()
        if moved is not None:
            # the broken bonds leave the bond loop: from now on the neighbour search
            # finds their pairs like any other contact, and their tangential springs
            # carry over as those of the contacts in the old list do
            old_i = np.concatenate([np.repeat(np.arange(n, dtype=np.int64), np.diff(old_start)),
                                    moved[0]])
            order = np.argsort(old_i, kind="stable")
            old_j = np.concatenate([old_j, moved[1]])[order]
            old_us = np.concatenate([old_us, moved[2]])[order]
            old_start = np.concatenate([[0], np.cumsum(np.bincount(old_i, minlength=n))])
        start, pj = kernels.neighbour_pairs(self.x, self.radius, 1.0, self.skin,
                                            self._live_start, self._live_j)
        us = np.empty((pj.shape[0], 3))
        kernels.carry_history(start, pj, old_start, old_j, old_us, us)
        self.pair_start, self.pair_j, self.pair_us = start, pj, us
        self.pair_i = np.repeat(np.arange(n, dtype=np.int64), np.diff(start))
        self._build_chunks()
        self.x_ref[:] = self.x
        zb = self.platen[kernels.PLATEN_Z_BOTTOM]
        zt = self.platen[kernels.PLATEN_Z_TOP]
        self.platen[kernels.PLATEN_Z_BOTTOM_AT_BUILD] = zb
        self.platen[kernels.PLATEN_Z_TOP_AT_BUILD] = zt
        z = self.x[:, 2]
        self.bottom_candidates = np.flatnonzero(z - self.radius < zb + self.skin)
        self.top_candidates = np.flatnonzero(z + self.radius > zt - self.skin)
        rho = np.hypot(self.x[:, 0], self.x[:, 1])
        self.wall_candidates = np.flatnonzero(
            rho + self.radius > self.platen[kernels.PLATEN_WALL_RADIUS] - self.skin)
        self.n_rebuilds += 1

    def _park_escaped(self) -> None:
        """Stop the particles that have flown out of the specimen's box by more
        than half its size (fragments thrown off after failure; a free particle
        feels no damping and would fly on for ever, stretching the cell grid and
        asking for a rebuild every few hundred steps). Their kinetic energy is
        booked as ``ejected_j`` in the energy budget."""
        out = ((self.x < self._escape_lo) | (self.x > self._escape_hi)).any(axis=1)
        out &= ~self.parked
        if not out.any():
            return
        p = np.flatnonzero(out)
        m = self.mass[p]
        inertia = 0.4 * m * self.radius[p] ** 2
        self.ejected_energy += float(0.5 * (m * (self.v[p] ** 2).sum(axis=1)
                                            + inertia * (self.w[p] ** 2).sum(axis=1)).sum())
        self.v[p] = 0.0
        self.w[p] = 0.0
        self.parked[p] = True

    #: `rebuild` takes the broken bonds out of the bond loop once they are more
    #: than this fraction of the bonds in it (math.inf: never; BENCHMARKS.md,
    #: "Skips", measures the gain)
    compact_fraction = 0.01

    def _compact_bonds(self):
        """Drop the broken bonds (those already in the break log) from the live
        bond arrays if they are more than `compact_fraction` of them. Returns
        their pairs and tangential histories (i, j, us) for the neighbour list,
        or None if nothing was dropped."""
        gone = self._live_state > 0
        n_gone = int(np.count_nonzero(gone))
        if n_gone == 0 or n_gone <= self.compact_fraction * gone.shape[0]:
            return None
        self._sync_bonds()
        self._drain_log()  # the log holds live indices: translate them while they hold
        d0 = kernels.GEOM_D0
        moved = (self._live_i[gone], self._live_j[gone],
                 np.ascontiguousarray(self._live_geom[gone, d0:d0 + 3]))
        keep = ~gone
        self._live = self._live[keep]
        self._live_i = np.ascontiguousarray(self._live_i[keep])
        self._live_j = np.ascontiguousarray(self._live_j[keep])
        self._live_family = np.ascontiguousarray(self._live_family[keep])
        self._live_geom = np.ascontiguousarray(self._live_geom[keep])
        self._live_kappa = np.ascontiguousarray(self._live_kappa[keep])
        self._live_state = np.ascontiguousarray(self._live_state[keep])
        self._live_start = np.concatenate(
            [[0], np.cumsum(np.bincount(self._live_i, minlength=self.n))]).astype(np.int64)
        self.n_compactions += 1
        return moved

    def _sync_bonds(self) -> None:
        """Copy the damage and states of the live bonds into `bond_kappa` and
        `bond_state`, which cover every bond (nothing to do while the live arrays
        are those arrays)."""
        if self._live_state is not self.bond_state:
            self.bond_kappa[self._live] = self._live_kappa
            self.bond_state[self._live] = self._live_state

    def _build_chunks(self) -> None:
        """Cut the particles into chunks for the force sums: chunk c owns particles
        first[c]..first[c+1]-1 and the interactions whose i is one of them; its
        buffer covers particles up to the largest j of those (end[c], exclusive);
        cover[c] is the first chunk whose buffer reaches into chunk c."""
        n = self.n
        first = np.unique(np.minimum(
            np.arange(0, n + self.chunk_particles, self.chunk_particles, dtype=np.int64), n))
        end = first[1:].copy()
        for partners, starts in ((self._live_j, self._live_start),
                                 (self.pair_j, self.pair_start)):
            for c in range(end.shape[0]):
                lo, hi = starts[first[c]], starts[first[c + 1]]
                if hi > lo:
                    end[c] = max(end[c], int(partners[lo:hi].max()) + 1)
        cover = np.array([int(np.flatnonzero(end[:c + 1] > first[c])[0])
                          for c in range(end.shape[0])], dtype=np.int64)
        offset = np.concatenate([[0], np.cumsum(end - first[:-1])]).astype(np.int64)
        self.chunk_first, self.chunk_end, self.chunk_cover = first, end, cover
        self.chunk_offset = offset
        if getattr(self, "chunk_buffer", np.zeros((0, 8))).shape[0] != offset[-1]:
            # force and torque of a particle side by side, padded to 64 bytes
            self.chunk_buffer = np.zeros((offset[-1], 8))
        old = getattr(self, "dissipation", None)
        if old is None or old.shape[0] != end.shape[0]:
            # (the chunks are fixed by N alone, so this happens once)
            self.dissipation = np.zeros((end.shape[0], kernels.N_DISSIPATION))
            if old is not None:
                self.dissipation[0] = old.sum(axis=0)

    def critical_time_step(self) -> float:
        """dt_crit = min_i min(sqrt(m_i / K_i), sqrt(I_i / K_i^rot)) (MODEL.md
        section 6), with K_i the sum of the normal stiffnesses of the bonds, the
        candidate contacts and the platen acting on i, and K_i^rot the sum of
        the bending/twisting stiffnesses and of the shear stiffnesses times the
        squared arm."""
        b = self.bonds
        prm = self.params
        k_trans = np.zeros(self.n)
        k_rot = np.zeros(self.n)
        if len(b):
            # a bonded pair is a contact once broken: take the stiffer of the two
            e = self.phase_modulus
            ri, rj = self.radius[b.i], self.radius[b.j]
            kn_contact = math.pi * b.rb ** 2 / (ri / e[self.phase[b.i]] + rj / e[self.phase[b.j]])
            kn = np.maximum(self.bond_geom[:, kernels.GEOM_KN], kn_contact)
            alpha = np.maximum(self.family[:, kernels.FAM_SHEAR_RATIO][b.family],
                               prm.contact_shear_ratio)
            ks = alpha * kn
            kbt = prm.rotational_stiffness_factor * kn * b.rb ** 2 * 0.5 * np.maximum(0.5, alpha)
            arm_i = b.l0 * ri / (ri + rj)
            arm_j = b.l0 * rj / (ri + rj)
            np.add.at(k_trans, b.i, kn)
            np.add.at(k_trans, b.j, kn)
            np.add.at(k_rot, b.i, kbt + ks * arm_i ** 2)
            np.add.at(k_rot, b.j, kbt + ks * arm_j ** 2)
        if self.pair_j.shape[0]:
            i, j = self.pair_i, self.pair_j
            ri, rj = self.radius[i], self.radius[j]
            e = self.phase_modulus
            kn = math.pi * np.minimum(ri, rj) ** 2 / (ri / e[self.phase[i]] + rj / e[self.phase[j]])
            ks = prm.contact_shear_ratio * kn
            np.add.at(k_trans, i, kn)
            np.add.at(k_trans, j, kn)
            np.add.at(k_rot, i, ks * ri ** 2)
            np.add.at(k_rot, j, ks * rj ** 2)
        for cand in (self.bottom_candidates, self.top_candidates):
            kn = math.pi * self.radius[cand] * self.phase_modulus[self.phase[cand]]
            k_trans[cand] += kn
            k_rot[cand] += prm.contact_shear_ratio * kn * self.radius[cand] ** 2
        cand = self.wall_candidates
        k_trans[cand] += math.pi * self.radius[cand] * self.phase_modulus[self.phase[cand]]
        with np.errstate(divide="ignore"):
            dt_t = np.sqrt(self.mass / k_trans)
            dt_r = np.sqrt(1.0 / (self.inv_inertia * k_rot))
        dt = float(min(dt_t.min(initial=math.inf), dt_r.min(initial=math.inf)))
        if not math.isfinite(dt):
            raise ValueError("no stiffness acts on any particle: nothing to integrate")
        return dt

    def _force_args(self):
        prm = self.params
        return (self.x, self.v, self.w, self.theta, self.radius,
                self.phase, self.phase_modulus, self.phase_friction, prm.contact_shear_ratio,
                prm.rotational_stiffness_factor, self.end_friction, self.dt,
                self.force, self.torque, *self._interaction_args(),
                self.bottom_candidates, self.top_candidates, self.wall_candidates,
                self.platen, self.platen_us)

    def _interaction_args(self):
        # bond_us: a broken bond keeps its contact history in its d_ij(0) columns
        return (self._live_i, self._live_j, self._live_geom, self.pstate, self._live_family,
                self._live_kappa, self._live_state, self._live_geom, self.family,
                self._live_start,
                self.pair_i, self.pair_j, self.pair_us, self.pair_start,
                self.chunk_first, self.chunk_end, self.chunk_cover, self.chunk_offset,
                self.chunk_buffer, self.dissipation)

    # ------------------------------------------------------------------
    #: steps between two stability checks inside `run` (a check costs about one step)
    check_interval = 200
    #: the stability check stops a run whose energy budget (`energy_budget`)
    #: accounts for this fraction more than was supplied; a stable run stays
    #: within a few per cent from its first steps on (BENCHMARKS.md)
    energy_tolerance = 0.25

    def run(self, n_steps: int) -> None:
        """Advance by n_steps steps, checking every `check_interval` steps and at
        the end that the state is sane (raises InstabilityError otherwise)."""
        if self.threads is None:
            self.threads = choose_threads(self)
        remaining = int(n_steps)
        while remaining > 0:
            # an unstable step size shows within tens of steps: check early, then less often
            chunk = min(remaining, max(10, min(self.step_count, self.check_interval)))
            self._with_threads(lambda: self._run(chunk))
            self.check_stability()
            remaining -= chunk

    def _run(self, n_steps: int) -> None:
        prm = self.params
        remaining = int(n_steps)
        while remaining > 0:
            done, code, self.n_logged = kernels.run_chunk(
                remaining, self.step_count, self._drifted, self.dt,
                prm.local_damping, 0.5 * self.skin, self.platen_speed, self.end_friction,
                prm.contact_shear_ratio, prm.rotational_stiffness_factor,
                self.x, self.v, self.theta, self.w, self.force, self.torque,
                self.x_ref, self.radius, self.inv_mass, self.inv_inertia, self.damping_work,
                self.phase, self.phase_modulus, self.phase_friction,
                *self._interaction_args(), self.bottom_candidates, self.top_candidates,
                self.wall_candidates, self.platen, self.platen_us,
                self.log_step, self.log_bond, self.log_position, self.n_logged)
            self._drifted = False
            self.step_count += done
            remaining -= done
            if code == kernels.CHUNK_NEEDS_REBUILD:
                self.rebuild()
                self._drifted = True
            elif code == kernels.CHUNK_LOG_FULL:
                self._drain_log()
                self._log_all_breaks()
        self._drain_log()
        self._sync_bonds()

    def _drain_log(self) -> None:
        k = self.n_logged
        if k:
            # the log holds indices of live bonds; the record, indices of `bonds`
            self._breaks.append((self.log_step[:k].copy(), self._live[self.log_bond[:k]],
                                 self.log_position[:k].copy()))
        self.n_logged = 0

    def check_stability(self) -> None:
        """Raise InstabilityError if the state is non-finite, the energy budget
        holds more than the platens and the initial state supplied (by
        `energy_tolerance`), or particles have flown off."""
        hint = (f"The time step is too large for these stiffnesses: lower dt_safety "
                f"(now {self.params.dt_safety:g}; 0.5 or less is stable) or check the bond "
                f"and contact moduli against the particle densities.")
        where = f"at step {self.step_count} (dt = {self.dt:.3e} s)"
        if not (np.isfinite(self.x).all() and np.isfinite(self.v).all()
                and np.isfinite(self.w).all()):
            raise InstabilityError(f"Unstable run: non-finite positions or velocities {where}. "
                                   + hint)
        # the stored energy plus what damping, friction and the bonds dissipated
        # is what the initial state and the platens supplied, to the integration
        # error: much more means that the integration creates energy
        b = self.energy_budget()
        supplied = max(b["supplied_j"], 0.0)
        excess = b["accounted_j"] - supplied
        if excess > self.energy_tolerance * supplied + 1e-300:
            raise InstabilityError(
                f"Unstable run: the stored and dissipated energy {b['accounted_j']:.3e} J "
                f"exceed the {supplied:.3e} J that the platens and the initial state supplied "
                f"{where}: the integration creates energy. " + hint)
        drift = np.abs(self.x - self.x0)[~self.parked].max(initial=0.0)
        if drift > self._extent:
            raise InstabilityError(
                f"Unstable run: a particle moved {drift:.3e} m, more than the specimen size "
                f"{self._extent:.3e} m, {where}. " + hint)

    # ------------------------------------------------------------------
    def kinetic_energy(self) -> float:
        """Translational + rotational kinetic energy at the current step [J]."""
        return kernels.kinetic_energy(self.v, self.w, self.force, self.torque, self.inv_mass,
                                      self.inv_inertia, self.dt)

    def elastic_energy(self) -> float:
        """Energy stored in the bonds, contacts and platen contacts [J]."""
        bi, bj, geom, state = self._live_i, self._live_j, self._live_geom, self._live_state
        e = kernels.bond_elastic_energy(self.x, self.theta, self.radius,
                                        bi, bj, geom, self._live_family, self._live_kappa,
                                        state, self.family,
                                        self.params.rotational_stiffness_factor)
        e += kernels.contact_elastic_energy(self.x, self.radius, self.phase_modulus,
                                            self.phase, self.params.contact_shear_ratio,
                                            self.pair_i, self.pair_j, self.pair_us)
        broken = np.flatnonzero(state)
        if broken.shape[0]:  # broken live bonds are contacts, their history in the geometry
            e += kernels.contact_elastic_energy(
                self.x, self.radius, self.phase_modulus, self.phase,
                self.params.contact_shear_ratio, bi[broken], bj[broken],
                np.ascontiguousarray(geom[broken, kernels.GEOM_D0:kernels.GEOM_D0 + 3]))
        for cand, side, slot in ((self.bottom_candidates, 1, kernels.PLATEN_Z_BOTTOM),
                                 (self.top_candidates, -1, kernels.PLATEN_Z_TOP)):
            e += kernels.platen_elastic_energy(self.x, self.radius, self.phase_modulus,
                                               self.phase, self.params.contact_shear_ratio,
                                               cand, side, self.platen[slot], self.platen_us)
        e += kernels.wall_elastic_energy(self.x, self.radius, self.phase_modulus, self.phase,
                                         self.wall_candidates,
                                         self.platen[kernels.PLATEN_WALL_RADIUS])
        return e

    def total_energy(self) -> float:
        return self.kinetic_energy() + self.elastic_energy()

    def energy_budget(self) -> dict[str, float]:
        """Where the energy went since the reference state [J] (docs/model.md,
        Energy): the work of the platens and the energy of the initial state
        (``supplied``) against what is stored (elastic, kinetic) and what was
        dissipated by the local damping, by slip (particle contacts, broken
        bonds and platen contacts) and by the bonds (softening and breakage),
        and the kinetic energy of the particles parked after flying off
        (``ejected_j``, `_park_escaped`). ``balance_error`` = |supplied - accounted| / supplied (0 when nothing
        was supplied)."""
        d = self.dissipation.sum(axis=0)
        out = {
            "platen_work_j": self.platen_work,
            "initial_j": float(self.initial_energy),
            "elastic_j": self.elastic_energy(),
            "kinetic_j": self.kinetic_energy(),
            "damping_j": float(self.damping_work[self.inv_mass > 0.0].sum()),
            "friction_j": float(d[kernels.DISS_FRICTION]
                                + self.platen[kernels.PLATEN_FRICTION_WORK]),
            "platen_friction_j": float(self.platen[kernels.PLATEN_FRICTION_WORK]),
            "bond_softening_j": float(d[kernels.DISS_SOFTENING]),
            "bond_breakage_j": float(d[kernels.DISS_BREAKAGE]),
            "ejected_j": self.ejected_energy,
        }
        out["bond_dissipation_j"] = out["bond_softening_j"] + out["bond_breakage_j"]
        supplied = out["platen_work_j"] + out["initial_j"]
        accounted = (out["elastic_j"] + out["kinetic_j"] + out["damping_j"]
                     + out["friction_j"] + out["bond_dissipation_j"] + out["ejected_j"])
        out["supplied_j"] = supplied
        out["accounted_j"] = accounted
        out["balance_error"] = abs(supplied - accounted) / supplied if supplied > 0 else 0.0
        return out

    @property
    def platen_work(self) -> float:
        """Work done by the platens on the particles so far [J], the grips'
        (held particles, `hold`) included."""
        grips = float(self.damping_work[self.inv_mass == 0.0].sum())
        return float(self.platen[kernels.PLATEN_WORK]) - grips

    def hold(self, mask: np.ndarray, velocity) -> None:
        """Hold the particles of ``mask`` (a grip, as in a tension test): from now
        on they move at ``velocity`` [m/s] and do not rotate, whatever the forces
        on them; ``force[mask]`` is then their reaction, and the work they do on
        the rest counts as platen work. Call again to change the velocity."""
        mask = np.asarray(mask, dtype=bool)
        self.inv_mass[mask] = 0.0
        self.inv_inertia[mask] = 0.0
        self.v[mask] = velocity
        self.w[mask] = 0.0

    @property
    def platen_reactions(self) -> tuple[float, float]:
        """(bottom, top) compressive reactions of the last step [N]."""
        return (float(self.platen[kernels.PLATEN_FORCE_BOTTOM]),
                float(self.platen[kernels.PLATEN_FORCE_TOP]))

    @property
    def platen_gap(self) -> float:
        return float(self.platen[kernels.PLATEN_Z_TOP] - self.platen[kernels.PLATEN_Z_BOTTOM])

    def broken_count(self) -> dict[str, int]:
        """Broken bonds so far, per family and mode ('mm_tension', ...)."""
        out = {}
        for f, name in enumerate(FAMILY_NAMES):
            in_f = self.bonds.family == f
            out[f"{name}_tension"] = int(np.count_nonzero(
                in_f & (np.abs(self.bond_state) == kernels.BOND_BROKEN_TENSION)))
            out[f"{name}_shear"] = int(np.count_nonzero(
                in_f & (np.abs(self.bond_state) == kernels.BOND_BROKEN_SHEAR)))
        return out

    def break_log(self) -> BreakLog:
        """Every break so far, in the order they happened."""
        if self._breaks:
            step = np.concatenate([b[0] for b in self._breaks])
            bond = np.concatenate([b[1] for b in self._breaks])
            pos = np.concatenate([b[2] for b in self._breaks])
        else:
            step = np.zeros(0, dtype=np.int64)
            bond = np.zeros(0, dtype=np.int64)
            pos = np.zeros((0, 3))
        return BreakLog(step, bond, pos, self.bonds.family[bond].copy(),
                        np.abs(self.bond_state[bond]).astype(np.int8))

    def state_nbytes(self) -> int:
        """Bytes held by the arrays of the scene (particles, bonds, lists),
        each buffer counted once."""
        roots = {}
        for v in list(vars(self).values()) + list(vars(self.bonds).values()):
            if isinstance(v, np.ndarray):
                while isinstance(v.base, np.ndarray):
                    v = v.base
                roots[id(v)] = v.nbytes
        return sum(roots.values())
