"""The DEM scene: state arrays and the step loop around the kernels.

A `Simulation` owns the structure-of-arrays state of N spheres, their bonds, the
neighbour list and the two platens, and advances it with `run(n_steps)`. It does
no I/O; the experiment layer reads its state between calls. The energy budget
(`energy`) and the critical time step and stability check (`timestep`) are
plain functions of that state in their own modules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..threads import choose_threads
from . import energy, kernels, timestep
from .bonds import BondSet, bond_csr
from .libm import power
from .params import FAMILY_NAMES, ModelParameters
from .timestep import InstabilityError

__all__ = ["BreakLog", "InstabilityError", "Platens", "Simulation", "sphere_mass_inertia"]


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


def sphere_mass_inertia(radius: np.ndarray, density: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Mass m = 4/3 pi r^3 rho [kg] and moment of inertia I = 2/5 m r^2 [kg m^2]
    of solid spheres; r^3 with the C library's pow (`libm`), as on every CPU."""
    mass = 4.0 / 3.0 * math.pi * power(radius, 3.0) * density
    return mass, 0.4 * mass * radius ** 2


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
    radius, mass, inertia, inv_mass, inv_inertia: (N,) float64 (a held particle,
        `hold`, has inv_mass = inv_inertia = 0); phase: (N,) int8.
    family_params: (2, kernels.N_FAMILY_COLUMNS) the bond families' parameters
        (kernels.FAM_*), indexed by each bond's family id ``bonds.family``.
    bonds: the `BondSet` (i, j sorted; l0 and rb are views of bond_geom).
    bond_geom: (B, 8) each bond's constants (kernels.GEOM_*: d_ij(0), L0, rho_i,
        k_n, Rb, onset opening, which is the family's (sigma_t / E_b) L0 times the
        bond's strength factor), column-major (Fortran order: the bond law reads
        each constant of a block of bonds as contiguous numbers); once a bond
        breaks, its d_ij(0) columns hold the tangential history of the contact it
        has become.
    bond_strength: (B,) each bond's strength factor f (`BondSet.strength`,
        `bonds.strength_factors`): its sigma_t and c are f times its family's.
    bond_stiffness_factor: (B,) each bond's stiffness factor s (`BondSet.stiffness`,
        `bonds.surface_factors`; in k_n already), or None: 1 for every bond.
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
    The kernels take these arrays grouped as kernels.Particles, Bonds (the live
    bonds, see `_compact_bonds`), Pairs, Chunks, PlatenState, Law and
    BreakRecords, built from the attributes at each call (`_particles`, ...).
    """

    def __init__(self, x: np.ndarray, radius: np.ndarray, phase: np.ndarray, bonds: BondSet,
                 params: ModelParameters, platens: Platens | None = None,
                 threads: int | None = None, log_capacity: int = 4096,
                 chunk_particles: int = 2048, list_skin_ratio: float | None = None,
                 translation_only: bool = False, search_skin_ratio: float | None = None):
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
        self._set_masses()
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
        self.family_params = params.family_table()
        self.bond_strength = (np.ones(nb) if bonds.strength is None else
                              np.array(bonds.strength, dtype=np.float64))
        if self.bond_strength.shape != (nb,) or not np.all(self.bond_strength > 0):
            raise ValueError("bond strength factors must be one number > 0 per bond")
        self.bond_stiffness_factor = (None if bonds.stiffness is None else
                                      np.array(bonds.stiffness, dtype=np.float64))
        if self.bond_stiffness_factor is not None and (
                self.bond_stiffness_factor.shape != (nb,)
                or not np.all(np.isfinite(self.bond_stiffness_factor))
                or not np.all(self.bond_stiffness_factor > 0)):
            raise ValueError("bond stiffness factors must be one finite number > 0 per bond")
        self.bond_geom = self._bond_geometry(bonds)
        # keep one copy of L0 and Rb: the bond set's arrays become views of the constants
        self.bonds = BondSet(bonds.i, bonds.j, self.bond_geom[:, kernels.GEOM_L0],
                             self.bond_geom[:, kernels.GEOM_RB], bonds.family,
                             self.bond_strength, self.bond_stiffness_factor)
        self.pstate = np.zeros((n, kernels.N_PS))
        self.bond_kappa = np.zeros(nb)
        self.bond_state = np.zeros(nb, dtype=np.int8)
        self.bond_start = bond_csr(n, self.bonds)
        # the bonds the kernels loop over ("live" bonds): all of them at first (the
        # same arrays); `rebuild` drops the broken ones (`compact_fraction`)
        self._live = np.arange(nb, dtype=np.int64)  # index of each live bond in `bonds`
        self._live_i, self._live_j = self.bonds.i, self.bonds.j
        self._live_family = self.bonds.family
        self._live_strength = self.bond_strength
        self._live_geom, self._live_kappa = self.bond_geom, self.bond_kappa
        self._live_state, self._live_start = self.bond_state, self.bond_start
        # the rolling histories of the contacts (`kernels.N_ROLL` columns), kept
        # only where the law has a rolling resistance
        self.rolling = params.rolling_friction > 0.0
        self._live_roll = np.zeros((nb if self.rolling else 0, kernels.N_ROLL))
        self.n_compactions = 0
        self.n_bond_drops = 0  # times `_drop_far_broken` took bonds out
        self.n_handovers = 0  # rebuilds `_hand_over_broken` made
        self._dropped_since_build = 0  # bonds it took out since the last rebuild
        self._near_broken = 0  # broken live bonds it found within reach

        self.phase_modulus = params.phase_modulus()
        self.phase_friction = params.phase_friction()
        if list_skin_ratio is not None and not list_skin_ratio >= params.verlet_skin_ratio:
            raise ValueError(f"list_skin_ratio must be >= verlet_skin_ratio "
                             f"({params.verlet_skin_ratio:g}), got {list_skin_ratio}")
        self.list_skin_ratio = list_skin_ratio
        # a wider list that the neighbour search makes and each rebuild takes its
        # list from, while no particle has moved half the difference of the two
        # skins since (`_list_candidates`); for a scene without bonds only, whose
        # neighbour list nothing else changes between rebuilds
        if search_skin_ratio is not None:
            if len(bonds):
                raise ValueError("search_skin_ratio is for a scene without bonds")
            least = params.verlet_skin_ratio if list_skin_ratio is None else list_skin_ratio
            if not search_skin_ratio >= least:
                raise ValueError(f"search_skin_ratio must be >= the list's skin ratio "
                                 f"({least:g}), got {search_skin_ratio}")
        self.search_skin_ratio = search_skin_ratio
        self.search_skin = 0.0
        self._outer = None  # (positions, pair_start, pair_j) of the wider list
        self.n_searches = 0  # neighbour searches made for the list
        if translation_only and (len(bonds) or params.contact_shear_ratio != 0.0):
            raise ValueError("translation_only is for a scene without bonds and with "
                             "frictionless contacts (contact_shear_ratio 0)")
        self.translation_only = bool(translation_only)
        self._fire = None  # FIRE's state (`minimize`), kernels.FIRE_*
        self._slots, self._slots_built, self._slot_buffer = None, -1, np.zeros((0, 3))
        self.skin = 0.0
        self.time_step_skin = 0.0
        self._set_skin()

        p = platens or Platens(z_bottom=-math.inf, z_top=math.inf)
        self.platens = p
        self.platen_slots = np.zeros(kernels.N_PLATEN_SLOTS)
        self.platen_slots[kernels.PLATEN_Z_BOTTOM] = p.z_bottom
        self.platen_slots[kernels.PLATEN_Z_TOP] = p.z_top
        self.platen_slots[kernels.PLATEN_WALL_RADIUS] = p.wall_radius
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
        # the neighbour list, the platen and wall candidates and the chunks of the
        # force sums (all set by `rebuild`)
        self.pair_start = np.zeros(n + 1, dtype=np.int64)
        self.pair_i = np.zeros(0, dtype=np.int64)
        self.pair_j = np.zeros(0, dtype=np.int64)
        self.pair_us = np.zeros((0, 3))
        self.pair_roll = np.zeros((0, kernels.N_ROLL))
        self.bottom_candidates = np.zeros(0, dtype=np.int64)
        self.top_candidates = np.zeros(0, dtype=np.int64)
        self.wall_candidates = np.zeros(0, dtype=np.int64)
        # the membrane of a triaxial test (`set_membrane`): none
        self.membrane_particles = np.zeros(0, dtype=np.int64)
        self.membrane_force = np.zeros((0, 3))
        self._membrane_x = np.zeros((0, 3))
        self._membrane_work = 0.0
        self.chunk_first = np.zeros(1, dtype=np.int64)
        self.chunk_end = np.zeros(0, dtype=np.int64)
        self.chunk_cover = np.zeros(0, dtype=np.int64)
        self.chunk_offset = np.zeros(1, dtype=np.int64)
        self.chunk_buffer = np.zeros((0, 8))
        self.dissipation = np.zeros((0, kernels.N_DISSIPATION))
        # a particle that leaves the specimen's box by more than half its size is
        # parked where it is (`_park_escaped`)
        lo, hi = (self.x - self.radius[:, None]).min(axis=0), (self.x + self.radius[:, None]).max(axis=0)
        margin = 0.5 * float(np.max(hi - lo)) if n else 0.0
        self._escape_lo, self._escape_hi = lo - margin, hi + margin
        self.parked = np.zeros(n, dtype=bool)
        self.ejected_energy = 0.0
        self.initial_energy = 0.0
        self.dt_crit = math.inf
        self.dt = 0.0
        self.rebuild()

        self._set_time_step()
        self.evaluate_forces()
        # start the leapfrog from rest: v_{1/2} = v_0 + dt F_0 / (2 m)
        self.v += 0.5 * self.dt * self.force * self.inv_mass[:, None]
        self.w += 0.5 * self.dt * self.torque * self.inv_inertia[:, None]
        self.reset_energy_reference()
        #: the specimen's size [m]: a particle that moves further is a blow-up
        self.extent = float(np.max(np.ptp(self.x, axis=0))) + 2.0 * float(self.radius.max())

    def _set_masses(self) -> None:
        """mass, inertia and their inverses from the radii (`sphere_mass_inertia`)."""
        self.mass, self.inertia = sphere_mass_inertia(
            self.radius, self.params.phase_density()[self.phase])
        self.inv_mass = 1.0 / self.mass
        self.inv_inertia = 1.0 / self.inertia

    def _set_skin(self) -> None:
        r_min = float(self.radius.min())
        self.time_step_skin = self.params.verlet_skin_ratio * r_min
        self.skin = (self.time_step_skin if self.list_skin_ratio is None
                     else self.list_skin_ratio * r_min)
        self.search_skin = (self.skin if self.search_skin_ratio is None
                            else self.search_skin_ratio * r_min)
        self._outer = None  # the radii changed: the wider list no longer holds

    def _set_time_step(self) -> None:
        """dt = dt_safety dt_crit at the current stiffnesses (`timestep`)."""
        self.dt_crit = self.critical_time_step()
        self.dt = self.params.dt_safety * self.dt_crit

    def evaluate_forces(self) -> int:
        """Forces and torques of every interaction at the current state into
        ``force``/``torque`` (undamped), as the step would compute them; updates
        the history (damage, breaks, tangential springs) like a step does.
        Returns the number of bonds that broke."""
        n_broken = self._with_threads(lambda: kernels.all_forces(
            self._particles(), self._live_bonds(), self._pairs(), self._chunks(),
            self._platen_state(), self._law(), self.dt))
        if n_broken:
            self._log_all_breaks()
        self._sync_bonds()
        return n_broken

    def _log_all_breaks(self) -> None:
        """Move every bond marked as just broken into the break log, draining the
        log as often as it fills."""
        while True:
            self.n_logged = kernels.collect_breaks(self._particles(), self._live_bonds(),
                                                   self.step_count, self._break_records(),
                                                   self.n_logged)
            full = self.n_logged >= self.log_step.shape[0]
            self._drain_log()
            if not full:
                return

    def _bond_geometry(self, bonds: BondSet) -> np.ndarray:
        """The constants of every bond, one row each (kernels.GEOM_*), stored
        column by column (Fortran order), as the bond law reads them."""
        g = np.zeros((len(bonds), kernels.N_GEOM), order="F")
        d = self.x[bonds.j] - self.x[bonds.i]
        g[:, kernels.GEOM_D0:kernels.GEOM_D0 + 3] = d
        # L0 with the kernels' arithmetic, so that u_n is 0 at creation (to an ulp)
        l0 = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
        g[:, kernels.GEOM_L0] = l0
        ri, rj = self.radius[bonds.i], self.radius[bonds.j]
        g[:, kernels.GEOM_RHO] = ri / (ri + rj)
        rb = np.minimum(ri, rj)
        g[:, kernels.GEOM_KN] = (self.family_params[:, kernels.FAM_MODULUS][bonds.family]
                                 * math.pi * rb ** 2 / l0)
        if self.bond_stiffness_factor is not None:
            # every spring scales with k_n and the openings stay: the strength
            # as a force scales with it too (`bonds.surface_factors`)
            g[:, kernels.GEOM_KN] *= self.bond_stiffness_factor
        g[:, kernels.GEOM_RB] = rb
        tensile_strain = self.family_params[:, kernels.FAM_TENSILE_STRAIN]
        g[:, kernels.GEOM_U0] = tensile_strain[bonds.family] * l0 * self.bond_strength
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
        self._set_masses()
        self._set_skin()
        self.rebuild()
        self._set_time_step()
        self.evaluate_forces()
        self.reset_energy_reference()

    def reset_energy_reference(self) -> None:
        """Take the energy now as the start of the energy budget (and of the
        stability check): the platen work and the dissipated energies restart
        from zero."""
        self.platen_slots[kernels.PLATEN_WORK] = 0.0
        self.platen_slots[kernels.PLATEN_FRICTION_WORK] = 0.0
        self.damping_work[:] = 0.0
        self.dissipation[:] = 0.0
        self.ejected_energy = 0.0
        self._membrane_x = self.x[self.membrane_particles]
        self._membrane_work = 0.0
        self.initial_energy = energy.total_energy(self)

    def set_velocity(self, v: np.ndarray, w: np.ndarray | None = None) -> None:
        """Give the particles velocities v [m/s] and w [rad/s] at the current step
        (the mid-step values are derived from them) and take the energy now as
        the reference of the stability check and the energy budget."""
        self.v[:] = v + 0.5 * self.dt * self.force * self.inv_mass[:, None]
        if w is not None:
            self.w[:] = w + 0.5 * self.dt * self.torque * self.inv_inertia[:, None]
        self.reset_energy_reference()

    # ------------------------------------------------------------------
    # The neighbour list and the chunks of the force sums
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
        timestep.check_finite_positions(self)
        self._park_escaped()
        old_start, old_j, old_us = self.pair_start, self.pair_j, self.pair_us
        old_roll = self.pair_roll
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
            if self.rolling:
                old_roll = np.concatenate([old_roll, moved[3]])[order]
            old_start = np.concatenate([[0], np.cumsum(np.bincount(old_i, minlength=n))])
        start, pj, bottom, top, wall = self._list_candidates()
        us = np.empty((pj.shape[0], 3))
        kernels.carry_history(start, pj, old_start, old_j, old_us, us)
        self.pair_start, self.pair_j, self.pair_us = start, pj, us
        if self.rolling:
            roll = np.empty((pj.shape[0], kernels.N_ROLL))
            kernels.carry_history(start, pj, old_start, old_j, old_roll, roll)
            self.pair_roll = roll
        self.pair_i = np.repeat(np.arange(n, dtype=np.int64), np.diff(start))
        self._build_chunks()
        self.x_ref[:] = self.x
        self.platen_slots[kernels.PLATEN_Z_BOTTOM_AT_BUILD] = self.platen_slots[
            kernels.PLATEN_Z_BOTTOM]
        self.platen_slots[kernels.PLATEN_Z_TOP_AT_BUILD] = self.platen_slots[
            kernels.PLATEN_Z_TOP]
        self.bottom_candidates, self.top_candidates, self.wall_candidates = bottom, top, wall
        self.n_rebuilds += 1

    def _list_candidates(self):
        """`_candidates` within the list's skin. With a search skin wider than it
        (``search_skin_ratio``), the pairs are taken from the wider list that the
        last neighbour search made (`kernels.pairs_within`) while no particle
        has moved more than half the difference of the skins since then: every
        pair within r_i + r_j + skin now was within r_i + r_j + search skin
        then, so the list is the one the search would make now (the same
        arrays); otherwise the search makes the wider list again first."""
        if self.search_skin == self.skin:
            self.n_searches += 1
            return self._candidates(self.skin)
        outer = self._outer
        if outer is not None:
            limit = 0.5 * (self.search_skin - self.skin) * (1.0 - 1e-9)
            if not kernels.largest_displacement2(self.x, outer[0]) <= limit * limit:
                outer = None
        if outer is None:
            start, pj = kernels.neighbour_pairs(self.x, self.radius, 1.0, self.search_skin,
                                                self._live_start, self._live_j)
            outer = self._outer = (self.x.copy(), start, pj)
            self.n_searches += 1
        start, pj = kernels.pairs_within(self.x, self.radius, self.skin, outer[1], outer[2])
        return (start, pj, *self._boundary_candidates(self.skin))

    def _candidates(self, skin: float):
        """The candidate contacts within ``skin`` at the current positions:
        (pair_start, pair_j) of the unbonded pairs, and the particles near the
        bottom platen, the top platen and the wall."""
        start, pj = kernels.neighbour_pairs(self.x, self.radius, 1.0, skin,
                                            self._live_start, self._live_j)
        return (start, pj, *self._boundary_candidates(skin))

    def _boundary_candidates(self, skin: float):
        """The particles within ``skin`` of the bottom platen, the top platen and
        the wall at the current positions."""
        slots = self.platen_slots
        return kernels.boundary_candidates(
            self.x, self.radius, slots[kernels.PLATEN_Z_BOTTOM], slots[kernels.PLATEN_Z_TOP],
            slots[kernels.PLATEN_WALL_RADIUS], skin)

    # ------------------------------------------------------------------
    # Parking of escaped particles (at a rebuild)
    # ------------------------------------------------------------------
    def _park_escaped(self) -> None:
        """Stop the particles that have flown out of the specimen's box by more
        than half its size (fragments thrown off after failure; a free particle
        feels no damping and would fly on for ever, stretching the cell grid and
        asking for a rebuild every few hundred steps). Their kinetic energy is
        booked as ``ejected_j`` in the energy budget."""
        p = kernels.escaped(self.x, self._escape_lo, self._escape_hi, self.parked)
        if not p.shape[0]:
            return
        kinetic = 0.5 * (self.mass[p] * (self.v[p] ** 2).sum(axis=1)
                         + self.inertia[p] * (self.w[p] ** 2).sum(axis=1))
        self.ejected_energy += float(kinetic.sum())
        self.v[p] = 0.0
        self.w[p] = 0.0
        self.parked[p] = True

    # ------------------------------------------------------------------
    # Bond compaction: the live bonds (at a rebuild)
    # ------------------------------------------------------------------
    #: `rebuild` takes the broken bonds out of the bond loop once they are more
    #: than this fraction of the bonds in it (math.inf: never; BENCHMARKS.md,
    #: "Skips", measures the gain). Set it before a run: a rebuild that follows
    #: a drop by `_drop_far_broken` compacts whatever it is then
    compact_fraction = 0.01

    def _compact_bonds(self):
        """Drop the broken bonds (those already in the break log) from the live
        bond arrays if they are more than `compact_fraction` of them (counting
        those `_drop_far_broken` took out since the last rebuild, which are then
        the same set as without them). Returns their pairs and tangential and
        rolling histories (i, j, us, roll) for the neighbour list, or None if
        nothing was dropped."""
        gone = self._live_state > 0
        n_gone = int(np.count_nonzero(gone))
        dropped = self._dropped_since_build
        self._dropped_since_build = 0
        self._near_broken = 0
        # (a drop since the last build is made only where `_compacts` holds, and it
        # keeps holding as bonds break: a rebuild after one always compacts, as it
        # would have without the drop, whatever `compact_fraction` is by then)
        if dropped == 0 and (n_gone == 0 or not self._compacts(n_gone, gone.shape[0], 0)):
            return None
        self.n_compactions += 1
        if n_gone == 0:  # every broken bond left before: nothing more to move
            return None
        return self._take_out(gone)

    def _compacts(self, n_gone: int, n_live: int, dropped: int) -> bool:
        """Whether a rebuild now compacts, had the ``dropped`` bonds taken out
        since the last one stayed in the loop (they were all broken)."""
        return n_gone + dropped > self.compact_fraction * (n_live + dropped)

    def _take_out(self, gone: np.ndarray):
        """Remove the live bonds where ``gone`` (a mask over them) from the live
        arrays, keeping the order of the rest; returns their (i, j, us, roll)."""
        self._sync_bonds()
        self._drain_log()  # the log holds live indices: translate them while they hold
        d0 = kernels.GEOM_D0
        moved = (self._live_i[gone], self._live_j[gone],
                 np.ascontiguousarray(self._live_geom[gone, d0:d0 + 3]),
                 self._live_roll[gone] if self.rolling else self._live_roll)
        keep = ~gone
        self._live = self._live[keep]
        self._live_i = np.ascontiguousarray(self._live_i[keep])
        self._live_j = np.ascontiguousarray(self._live_j[keep])
        self._live_family = np.ascontiguousarray(self._live_family[keep])
        self._live_strength = np.ascontiguousarray(self._live_strength[keep])
        self._live_geom = np.asfortranarray(self._live_geom[keep])
        self._live_kappa = np.ascontiguousarray(self._live_kappa[keep])
        self._live_state = np.ascontiguousarray(self._live_state[keep])
        if self.rolling:
            self._live_roll = np.ascontiguousarray(self._live_roll[keep])
        self._live_start = np.concatenate(
            [[0], np.cumsum(np.bincount(self._live_i, minlength=self.n))]).astype(np.int64)
        return moved

    #: between rebuilds (each time `kernels.run_chunk` returns, at most
    #: `check_interval` steps apart), `_drop_far_broken` takes the broken bonds
    #: whose spheres cannot touch before the next rebuild out of the bond loop
    #: (False: never)
    drop_far_broken = True
    #: ... once the broken bonds it has not yet looked at are this share of the
    #: loop's rows and at least `drop_min` of them (a look costs a pass over them)
    drop_share = 0.005
    drop_min = 64

    def _drop_far_broken(self) -> None:
        """Take out of the bond loop, between two rebuilds, the broken bonds whose
        spheres cannot touch before the next rebuild, so that the steps until
        then do not evaluate them (BENCHMARKS.md, "What a step of a real run
        costs as its specimen breaks").

        A pair whose centres were more than r_i + r_j + skin apart when the
        neighbour list was built cannot touch before the next rebuild: a force
        is evaluated only while every particle is within half the skin of where
        it was then (`kernels.run_chunk`). Such a broken bond is a contact out of
        reach, which adds exact zeros to the force sums and keeps a zero
        tangential (and rolling) history, so taking it out changes no number.
        It is taken out only where the next rebuild would drop it with the other
        broken bonds anyway (`_compacts`), so that rebuild moves the same pairs
        into the neighbour list and gives the same state, bit for bit, as
        without this. The chunks of the force sums stay as built (they cover a
        superset of the pairs left).

        Bit for bit also needs the bond law to give a bond the same numbers
        wherever it falls in its block (`kernels.BLOCK`): in the vectorised body
        or in the remainder, whose fused multiply-adds (``fastmath contract``)
        the compiler forms alike. Shown here by the tests and by whole runs
        compared array by array (BENCHMARKS.md, "The broken bonds out of
        reach"), not proven for every compiler and CPU."""
        if not self.drop_far_broken:
            return
        st = self._live_state
        n_live = st.shape[0]
        gone = st > 0
        n_gone = int(np.count_nonzero(gone))
        if (n_gone - self._near_broken < max(self.drop_min, self.drop_share * n_live)
                or not self._compacts(n_gone, n_live, self._dropped_since_build)):
            return
        i, j = self._live_i[gone], self._live_j[gone]
        d = self.x_ref[j] - self.x_ref[i]
        reach = (self.radius[i] + self.radius[j] + self.skin) * (1.0 + 1e-9)
        far = np.einsum("ij,ij->i", d, d) > reach * reach
        n_far = int(np.count_nonzero(far))
        self._near_broken = n_gone - n_far
        if n_far == 0:
            return
        out = np.zeros(n_live, dtype=bool)
        out[np.flatnonzero(gone)[far]] = True
        self._take_out(out)
        self._dropped_since_build += n_far
        self.n_bond_drops += 1

    #: every this many steps (counted from the run's first step), a rebuild is
    #: made if it would compact (`_compacts`: the bonds broken since the last
    #: compaction are more than `compact_fraction` of the loop's rows), so that
    #: broken bonds within reach of their spheres do not wait in the bond loop
    #: for the skin to call a rebuild (`_hand_over_broken`; 0: never, as up to
    #: model version 4)
    handover_interval = 200

    def _hand_over_broken(self) -> None:
        """At a step count that is a multiple of `handover_interval`, rebuild if
        the rebuild would compact: it moves the broken bonds out of the bond loop
        into the neighbour list as contact candidates, with their tangential and
        rolling springs (`rebuild`, `_compact_bonds`). Before the peak the
        particles move too little for the skin to call a rebuild, and with its
        broken bonds still in the bond loop a D 50 run's step at 33-37 MPa took
        1.5-2.0 times as long as the same scene rebuilt (BENCHMARKS.md, "The
        broken bonds out of reach").

        The forces are the same up to the order of their sums: the pair's force
        is now added after the chunk's bonds instead of among them, so the
        numbers differ from model version 4's in their last bits, and the run
        from then on as any change of rounding makes it (BENCHMARKS.md). (A
        rebuild also parks the particles that have flown out of the box,
        `_park_escaped`: with more rebuilds, a fragment thrown off after failure
        is stopped sooner.) The decision depends on the step count and on the
        bonds broken since the
        last compaction, whether or not `_drop_far_broken` has taken some out,
        and `_run` ends a chunk of steps at every multiple of the interval: so
        the numbers do not depend on how the steps are split into calls of
        `run` (nor on the drop, nor on when the break log is drained). Called
        where a chunk of steps has ended with its last drift not yet made (the
        state x_n, v_{n+1/2}, F_n)."""
        interval = self.handover_interval
        if not interval or self.step_count % interval:
            return
        n_live = self._live_state.shape[0]
        n_gone = int(np.count_nonzero(self._live_state > 0))
        dropped = self._dropped_since_build
        if not self._compacts(n_gone, n_live, dropped):  # (never with nothing broken)
            return
        self.rebuild()
        self.n_handovers += 1

    def _sync_bonds(self) -> None:
        """Copy the damage and states of the live bonds into `bond_kappa` and
        `bond_state`, which cover every bond (nothing to do while the live arrays
        are those arrays)."""
        if self._live_state is not self.bond_state:
            self.bond_kappa[self._live] = self._live_kappa
            self.bond_state[self._live] = self._live_state

    # ------------------------------------------------------------------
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
        if self.chunk_buffer.shape[0] != offset[-1]:
            # force and torque of a particle side by side, padded to 64 bytes
            self.chunk_buffer = np.zeros((offset[-1], 8))
        old = self.dissipation
        if old.shape[0] != end.shape[0]:
            # (the chunks are fixed by N alone, so this happens once, at the first build)
            self.dissipation = np.zeros((end.shape[0], kernels.N_DISSIPATION))
            if old.shape[0]:
                self.dissipation[0] = old.sum(axis=0)

    # ------------------------------------------------------------------
    # The kernels' view of the state (kernels.Particles, ...): built at each
    # call from the attributes, which `rebuild` and compaction replace
    # ------------------------------------------------------------------
    def _particles(self) -> kernels.Particles:
        return kernels.Particles(self.x, self.v, self.theta, self.w, self.force, self.torque,
                                 self.x_ref, self.radius, self.inv_mass, self.inv_inertia,
                                 self.phase, self.damping_work, self.pstate)

    def _live_bonds(self) -> kernels.Bonds:
        return kernels.Bonds(self._live_i, self._live_j, self._live_geom.T, self._live_family,
                             self._live_kappa, self._live_state, self._live_start,
                             self._live_strength, self._live_roll)

    def _pairs(self) -> kernels.Pairs:
        return kernels.Pairs(self.pair_i, self.pair_j, self.pair_us, self.pair_start,
                             self.pair_roll)

    def _chunks(self) -> kernels.Chunks:
        return kernels.Chunks(self.chunk_first, self.chunk_end, self.chunk_cover,
                              self.chunk_offset, self.chunk_buffer, self.dissipation)

    def _platen_state(self) -> kernels.PlatenState:
        return kernels.PlatenState(self.platen_slots, self.platen_us, self.bottom_candidates,
                                   self.top_candidates, self.wall_candidates,
                                   self.membrane_particles, self.membrane_force)

    def _law(self) -> kernels.Law:
        prm = self.params
        return kernels.Law(self.phase_modulus, self.phase_friction, self.family_params,
                           prm.contact_shear_ratio, prm.rotational_stiffness_factor,
                           self.end_friction, prm.rolling_friction)

    def _break_records(self) -> kernels.BreakRecords:
        return kernels.BreakRecords(self.log_step, self.log_bond, self.log_position)

    # ------------------------------------------------------------------
    # The step loop, the time step and the stability check (`timestep`)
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
        if self.translation_only:
            self._run_translation(n_steps)
            return
        prm = self.params
        remaining = int(n_steps)
        interval = self.handover_interval
        if not (isinstance(interval, (int, np.integer)) and interval >= 0):
            raise ValueError(f"handover_interval must be a whole number of steps >= 0 "
                             f"(0: never), got {interval!r}")
        while remaining > 0:
            # (a chunk ends at each multiple of the handover interval)
            n = min(remaining, interval - self.step_count % interval) if interval else remaining
            done, code, self.n_logged = kernels.run_chunk(
                n, self.step_count, self._drifted, self.dt, prm.local_damping,
                0.5 * self.skin, self.platen_speed, self._particles(), self._live_bonds(),
                self._pairs(), self._chunks(), self._platen_state(), self._law(),
                self._break_records(), self.n_logged)
            self._drifted = False
            self.step_count += done
            remaining -= done
            if code == kernels.CHUNK_NEEDS_REBUILD:
                self.rebuild()
                self._drifted = True
            elif code == kernels.CHUNK_LOG_FULL:
                self._drain_log()
                self._log_all_breaks()
                self._hand_over_broken()
            else:
                self._drop_far_broken()
                self._hand_over_broken()
        self._drain_log()
        self._sync_bonds()

    def _run_translation(self, n_steps: int) -> None:
        """`_run` of a ``translation_only`` scene (`kernels.run_chunk_normal`):
        no bond, no friction, so every force lies along a contact normal and the
        rotations cannot move a particle; the steps leave them as they are and
        give the positions, velocities and forces of the full step bit for bit."""
        remaining = int(n_steps)
        while remaining > 0:
            done, code = kernels.run_chunk_normal(
                remaining, self._drifted, self.dt, self.params.local_damping, 0.5 * self.skin,
                self.platen_speed, self._particles(), self._pairs(), self.chunk_first,
                self._normal_slots(), self._platen_state(), self._law())
            self._drifted = False
            self.step_count += done
            remaining -= done
            if code == kernels.CHUNK_NEEDS_REBUILD:
                self.rebuild()
                self._drifted = True

    def minimize(self, n_steps: int, dt_max_factor: float = 2.0,
                 dt_min_factor: float = 0.02) -> None:
        """n_steps steps of FIRE (`kernels.run_chunk_fire`) on a
        ``translation_only`` scene whose platens stand still: the particles
        move downhill in the contacts' elastic energy until the forces vanish,
        as the packing generator's version 2 relaxes a packing. Its step starts
        at ``dt`` and stays between dt_min_factor and dt_max_factor times it;
        the first call starts from rest and FIRE's state carries over to the
        next (`reset_minimizer` starts it again). The step count and the
        neighbour list advance as in `run`; the checks of `check_stability`
        run every `check_interval` steps (FIRE only takes energy out)."""
        if not self.translation_only:
            raise ValueError("minimize is for a translation_only scene (no bonds, no friction)")
        if self.platen_speed != 0.0:
            raise ValueError("minimize needs the platens at rest")
        if self.threads is None:
            self.threads = choose_threads(self)
        if self._fire is None:
            self.reset_minimizer()
        dt_max, dt_min = dt_max_factor * self.dt, dt_min_factor * self.dt
        remaining = int(n_steps)
        while remaining > 0:
            chunk = min(remaining, self.check_interval)
            while chunk > 0:
                done, code = self._with_threads(lambda: kernels.run_chunk_fire(
                    chunk, dt_max, dt_min, 0.5 * self.skin, self._particles(), self._pairs(),
                    self.chunk_first, self._normal_slots(), self._platen_state(),
                    self._law(), self._fire))
                self.step_count += done
                chunk -= done
                remaining -= done
                if code == kernels.CHUNK_NEEDS_REBUILD:
                    self.rebuild()
            self.check_stability()
        # the positions are FIRE's, with no drift pending: a `run` after it
        # starts with the forces, from FIRE's velocities
        self._drifted = True

    def reset_minimizer(self) -> None:
        """Start FIRE (`minimize`) again from rest, at the step ``dt``."""
        self._fire = np.array([self.dt, kernels.FIRE_ALPHA_START, 0.0])
        self.v[:] = 0.0

    def _normal_slots(self) -> kernels.NormalSlots:
        """The slots of `kernels.normal_forces` for the current neighbour list,
        and its pairs' k_n and r_i + r_j (made at the first call after each
        rebuild: change the radii through `scale_radii`, which rebuilds; a
        direct write of ``radius`` must be followed by it, as the packing
        generator's is)."""
        if self._slots_built != self.n_rebuilds:
            *index, = kernels.normal_slots(self.pair_i, self.pair_j, self.pair_start,
                                           self.chunk_first, self.n)
            rows = int(index[2][-1])
            if self._slot_buffer.shape[0] < rows:
                self._slot_buffer = np.zeros((max(rows, 2 * self._slot_buffer.shape[0]), 3))
            stiffness, reach = kernels.normal_pair_constants(
                self.pair_i, self.pair_j, self.radius, self.phase, self.phase_modulus)
            self._slots = kernels.NormalSlots(*index, self._slot_buffer, stiffness, reach)
            self._slots_built = self.n_rebuilds
        return self._slots

    def _drain_log(self) -> None:
        k = self.n_logged
        if k:
            # the log holds indices of live bonds; the record, indices of `bonds`
            self._breaks.append((self.log_step[:k].copy(), self._live[self.log_bond[:k]],
                                 self.log_position[:k].copy()))
        self.n_logged = 0

    def critical_time_step(self) -> float:
        """dt_crit at the current state (`timestep.critical_time_step`), over the
        candidates within the skin of ``params.verlet_skin_ratio``: a wider
        neighbour list (``list_skin_ratio``, the packing DEM's) only saves
        rebuilds, and leaves the time step, and so every step, as they were."""
        if self.time_step_skin == self.skin:
            return timestep.critical_time_step(self)
        start, pj, bottom, top, wall = self._candidates(self.time_step_skin)
        pi = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(start))
        return timestep.critical_time_step(self, (pi, pj, bottom, top, wall))

    def check_stability(self) -> None:
        """Raise InstabilityError if the state is non-finite, the energy budget
        holds more than the platens and the initial state supplied (by
        `energy_tolerance`), or particles have flown off
        (`timestep.check_stability`)."""
        timestep.check_stability(self, self.energy_tolerance)

    # ------------------------------------------------------------------
    # The energy budget (`energy`)
    # ------------------------------------------------------------------
    def kinetic_energy(self) -> float:
        """Translational + rotational kinetic energy at the current step [J]."""
        return energy.kinetic_energy(self)

    def elastic_energy(self) -> float:
        """Energy stored in the bonds, contacts and platen contacts [J]."""
        return energy.elastic_energy(self)

    def total_energy(self) -> float:
        return energy.total_energy(self)

    def energy_budget(self) -> dict[str, float]:
        """Where the energy went since the reference state [J]
        (`energy.energy_budget`, docs/model.md, Energy)."""
        return energy.energy_budget(self)

    def unbalanced_force_ratio(self) -> float:
        """How far the scene is from equilibrium (YADE's ``unbalancedForce``,
        PFC's mean force ratio): the mean over the free particles (not held,
        not parked) of the magnitude of the force that moved each in the last
        step, over the mean magnitude of the interaction forces
        (`kernels.interaction_force_sum`: intact bonds, touching contacts).
        The force that moved a particle is the one after the local damping
        (its mass times its acceleration), the one the leapfrog keeps; 0 in
        equilibrium, and 0 where no interaction carries a force."""
        total, count = kernels.interaction_force_sum(self._particles(), self._live_bonds(),
                                                     self._pairs(), self._law())
        free = (self.inv_mass > 0.0) & ~self.parked
        if total <= 0.0 or not free.any():
            return 0.0
        f = self.force[free]
        unbalanced = float(np.mean(np.sqrt(np.einsum("ij,ij->i", f, f))))
        return unbalanced / (total / count)

    @property
    def platen_work(self) -> float:
        """Work done by the platens on the particles so far [J], the grips'
        (held particles, `hold`) included."""
        return energy.platen_work(self)

    # ------------------------------------------------------------------
    # Grips (tension test)
    # ------------------------------------------------------------------
    def hold(self, mask: np.ndarray, velocity) -> None:
        """Hold the particles of ``mask`` (a grip, as in a tension test): from now
        on they move at ``velocity`` [m/s] and do not rotate, whatever the forces
        on them; ``force[mask]`` is then their reaction, and the work they do on
        the rest counts as platen work. Call again to change the velocity."""
        if self.translation_only:
            raise ValueError("a translation_only scene cannot hold particles")
        mask = np.asarray(mask, dtype=bool)
        self.inv_mass[mask] = 0.0
        self.inv_inertia[mask] = 0.0
        self.v[mask] = velocity
        self.w[mask] = 0.0

    # ------------------------------------------------------------------
    # Membrane (triaxial test)
    # ------------------------------------------------------------------
    def set_membrane(self, particles: np.ndarray, force: np.ndarray) -> None:
        """From now on, push each particle of ``particles`` (M,) with the
        constant force of its row of ``force`` (M, 3) [N] at every step, on top
        of the interactions (a membrane's pressure, `experiment.triaxial`); an
        empty set removes the membrane. The work of the forces counts as
        supplied energy (`membrane_work`)."""
        if self.translation_only:
            raise ValueError("a translation_only scene has no membrane")
        particles = np.ascontiguousarray(particles, dtype=np.int64)
        force = np.ascontiguousarray(force, dtype=np.float64).reshape(-1, 3)
        if force.shape[0] != particles.shape[0] or not np.all(np.isfinite(force)):
            raise ValueError("a membrane needs one finite force per particle")
        self._membrane_work = self.membrane_work
        self.membrane_particles, self.membrane_force = particles, force
        self._membrane_x = self.x[particles]

    @property
    def membrane_work(self) -> float:
        """Work done by the membrane forces on the particles so far [J]: each
        force is constant between two `set_membrane` calls, so its work is the
        force times the displacement of its particle since then."""
        moved = self.x[self.membrane_particles] - self._membrane_x
        return self._membrane_work + float(np.sum(self.membrane_force * moved))

    # ------------------------------------------------------------------
    # Read-outs (so that callers need not index the kernels' columns)
    # ------------------------------------------------------------------
    @property
    def family(self) -> np.ndarray:
        """Old name of `family_params`, the parameter table (the per-bond id is
        ``bonds.family``)."""
        return self.family_params

    def bond_damage(self) -> np.ndarray:
        """(B,) damage of every bond in [0, 1]: 1 if broken, else D of the
        softening law at its largest opening (docs/model.md, Bonds)."""
        return kernels.bond_damage(self.bond_kappa, self.bond_geom, self.bonds.family,
                                   self.bond_state, self.family_params)

    @property
    def bond_normal_stiffness(self) -> np.ndarray:
        """(B,) k_n = E_b pi Rb^2 / L0 of every bond [N/m] (a view)."""
        return self.bond_geom[:, kernels.GEOM_KN]

    @property
    def bond_onset_opening(self) -> np.ndarray:
        """(B,) u0 = (sigma_t / E_b) L0, the opening at which a bond starts to
        soften [m] (a view)."""
        return self.bond_geom[:, kernels.GEOM_U0]

    @property
    def bond_intact(self) -> np.ndarray:
        """(B,) bool: the bonds not broken."""
        return self.bond_state == kernels.BOND_INTACT

    @property
    def platen_z_bottom(self) -> float:
        """Height of the bottom platen now [m]."""
        return float(self.platen_slots[kernels.PLATEN_Z_BOTTOM])

    @property
    def platen_z_top(self) -> float:
        """Height of the top platen now [m]."""
        return float(self.platen_slots[kernels.PLATEN_Z_TOP])

    @property
    def wall_radius(self) -> float:
        """Radius of the rigid cylindrical wall about z [m] (inf: none)."""
        return float(self.platen_slots[kernels.PLATEN_WALL_RADIUS])

    @property
    def platen_reactions(self) -> tuple[float, float]:
        """(bottom, top) compressive reactions of the last step [N]."""
        return (float(self.platen_slots[kernels.PLATEN_FORCE_BOTTOM]),
                float(self.platen_slots[kernels.PLATEN_FORCE_TOP]))

    @property
    def platen_gap(self) -> float:
        """Distance between the platens now [m]."""
        return float(self.platen_slots[kernels.PLATEN_Z_TOP] - self.platen_slots[kernels.PLATEN_Z_BOTTOM])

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
