"""Numba kernels of the bonded-particle DEM (MODEL.md sections 3-6).

Every jitted function of the project lives in this module, because Numba's
on-disk cache does not notice when a helper in another module changes: a
kernel's whole call graph must sit in one file. Nothing here does I/O or knows
about YAML; the Python layer (`simulation.py`) owns the arrays and calls these.

Conventions (shared by every kernel):
- N particles, arrays C-contiguous; vectors as (N, 3) float64.
- Bonds are stored with ``bond_i < bond_j`` and sorted by ``bond_i``, so the bonds
  whose first particle is p are ``bond_start[p]:bond_start[p + 1]``; contact
  pairs the same way (``pair_start``).
- No loop writes where another iteration of a parallel loop may write: forces
  are summed per fixed chunk of particles, then per particle in a fixed order
  (see `interaction_forces`), so results are bit-for-bit identical on any
  number of threads.
- A rotation of a point at arm ``a`` by the small rotation vector ``dtheta`` moves
  it by ``dtheta x a`` (MODEL.md section 3 convention; the paper prints the
  reverse order of the cross product).
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

# Bond states. Negative values: broken during the current step and not yet
# written to the break log; the bond loop treats every non-zero state as broken.
BOND_INTACT = 0
BOND_BROKEN_TENSION = 1
BOND_BROKEN_SHEAR = 2
BOND_JUST_BROKEN_TENSION = -1
BOND_JUST_BROKEN_SHEAR = -2

# Columns of the per-family bond parameter table ``family_params`` (n_families, 9);
# ``bond_family`` (B,) int8 is each bond's row in it.
FAM_MODULUS = 0  # E_b [Pa]
FAM_SHEAR_RATIO = 1  # alpha = k_s / k_n [-]
FAM_TENSILE_STRENGTH = 2  # sigma_t [Pa]
FAM_COHESION = 3  # c [Pa]
FAM_TAN_FRICTION = 4  # tan(phi) [-]
FAM_SOFTENING_RATIO = 5  # opening at full damage / onset opening - 1 [-]
FAM_MOMENT_FACTOR = 6  # beta in [0, 1]
FAM_TENSILE_STRAIN = 7  # sigma_t / E_b [-]
FAM_COHESION_STRAIN = 8  # c / E_b [-]
N_FAMILY_COLUMNS = 9

# Codes a step chunk returns with.
CHUNK_DONE = 0
CHUNK_NEEDS_REBUILD = 1
CHUNK_LOG_FULL = 2

# Slots of the small ``platen`` state array.
PLATEN_Z_BOTTOM = 0
PLATEN_Z_TOP = 1
PLATEN_Z_BOTTOM_AT_BUILD = 2
PLATEN_Z_TOP_AT_BUILD = 3
PLATEN_FORCE_BOTTOM = 4  # compressive reaction on the bottom platen [N], >= 0
PLATEN_FORCE_TOP = 5
PLATEN_WORK = 6  # accumulated work done by both platens on the particles [J]
PLATEN_WALL_RADIUS = 7  # radius of a rigid cylindrical wall about the z axis [m] (inf: none)
PLATEN_FRICTION_WORK = 8  # energy dissipated by slip of the particle-platen contacts [J]
N_PLATEN_SLOTS = 9

# Columns of the per-chunk energy ledger ``dissipation`` (n_chunks, N_DISSIPATION),
# each row written only by the chunk that owns it (see `interaction_forces`).
DISS_FRICTION = 0  # slip of the particle contacts (and of broken bonds) [J]
DISS_SOFTENING = 1  # stiffness lost by bond damage at the current deformation [J]
DISS_BREAKAGE = 2  # energy in a bond when it broke, less that of the contact it became [J]
N_DISSIPATION = 3


# --------------------------------------------------------------------------
# The state the step kernels take, as a few named structures (namedtuples of
# arrays, which Numba unboxes field by field; N particles, B bonds in the bond
# loop, P contact candidates, C chunks, K the break log's capacity)
# --------------------------------------------------------------------------
Particles = namedtuple("Particles", [
    "x",             # (N, 3) position [m]
    "v",             # (N, 3) mid-step velocity v_{n+1/2} [m/s]
    "theta",         # (N, 3) rotation since the bonds were made [rad]
    "w",             # (N, 3) mid-step angular velocity [rad/s]
    "force",         # (N, 3) damped force of the last step [N] (undamped on a held particle)
    "torque",        # (N, 3) damped torque of the last step [N m]
    "x_ref",         # (N, 3) positions when the neighbour list was built [m]
    "radius",        # (N,) [m]
    "inv_mass",      # (N,) 1 / m [1/kg], 0 for a held particle
    "inv_inertia",   # (N,) 1 / I [1/(kg m^2)], 0 for a held particle
    "phase",         # (N,) int8, MORTAR or AGGREGATE: row of the phase tables
    "damping_work",  # (N,) energy the local damping took out of each particle [J]
    "pstate",        # (N, N_PS) scratch: x and theta packed for the bond gather
])
Bonds = namedtuple("Bonds", [
    "i", "j",   # (B,) int64, i < j, sorted by i
    "geom",     # (N_GEOM, B) constants (GEOM_*), one row per constant, C-contiguous
                # (`Simulation.bond_geom` is its (B, N_GEOM) transpose); once broken,
                # d_ij(0) holds the contact's tangential history
    "family",   # (B,) int8 family id: row of ``Law.family_params``
    "kappa",    # (B,) largest equivalent opening reached [m]
    "state",    # (B,) int8 BOND_*
    "start",    # (N + 1,) int64: the bonds of particle p are start[p]:start[p + 1]
    "strength",  # (B,) strength factor f: sigma_t (in GEOM_U0) and c are f times the family's
    "roll",     # (B, N_ROLL) rolling history of the contact a broken bond became (ROLL_*);
                # (0, N_ROLL) when the law has no rolling resistance
])
Pairs = namedtuple("Pairs", [
    "i", "j",   # (P,) int64 candidate contacts of unbonded particles, i < j, sorted by i
    "us",       # (P, 3) tangential spring of each [m]
    "start",    # (N + 1,) int64: the pairs of particle p are start[p]:start[p + 1]
    "roll",     # (P, N_ROLL) rolling history of each (ROLL_*); (0, N_ROLL) without
                # rolling resistance
])
Chunks = namedtuple("Chunks", [
    "first",        # (C + 1,) int64: chunk c owns particles first[c]..first[c + 1] - 1
    "end",          # (C,) int64: its buffer covers particles up to end[c] (exclusive)
    "cover",        # (C,) int64: first chunk whose buffer reaches into chunk c
    "offset",       # (C + 1,) int64: chunk c's buffer rows start at offset[c]
    "buffer",       # (offset[C], 8) force and torque per covered particle
    "dissipation",  # (C, N_DISSIPATION) energy dissipated by chunk c's interactions [J]
])
PlatenState = namedtuple("PlatenState", [
    "slots",   # (N_PLATEN_SLOTS,) PLATEN_*: positions, reactions, work
    "us",      # (N, 2) tangential spring of each particle's platen contact [m]
    "bottom",  # int64 candidates for the bottom platen
    "top",     # int64 candidates for the top platen
    "wall",    # int64 candidates for the cylindrical wall
    "membrane",        # (M,) int64 particles a membrane pushes (the triaxial test)
    "membrane_force",  # (M, 3) the constant force on each of them [N]
])
BreakRecords = namedtuple("BreakRecords", [
    "step",      # (K,) int64 step of each break
    "bond",      # (K,) int64 index of the bond in the bond loop
    "position",  # (K, 3) its contact point [m]
])
Law = namedtuple("Law", [
    "phase_modulus",        # (2,) contact modulus E of each phase [Pa]
    "phase_friction",       # (2,) friction coefficient of each phase [-]
    "family_params",        # (2, N_FAMILY_COLUMNS) bond family parameters (FAM_*)
    "contact_shear_ratio",  # k_t / k_n of the contacts [-]
    "rotational_factor",    # scale of k_b and k_t of the bonds [-]
    "end_friction",         # Coulomb coefficient of the platen contacts (inf: no slip)
    "rolling_friction",     # eta of the contacts' rolling/twisting resistance (0: none) [-]
])

# Columns of a contact's rolling history (``Pairs.roll``, ``Bonds.roll``): the
# relative rotation theta_j - theta_i accumulated while the spheres touch, split
# into its bending part (in the tangent plane, carried into the current one
# like the tangential spring) and its twist about the normal.
ROLL_BEND = 0  # 3 columns [rad]
ROLL_TWIST = 3  # [rad]
N_ROLL = 4


# --------------------------------------------------------------------------
# Cohesive bonds (Eqs. 1-6, MODEL.md section 3)
# --------------------------------------------------------------------------
# The bond law runs block by block: a gather pass copies what a block of bonds
# needs from the particle arrays into a small scratch array, a compute pass
# evaluates the law over the block (branch-free, so the compiler vectorises it),
# and a final pass applies the results. The scratch is flat, each quantity a
# row of BLOCK numbers, so that the compiler sees every access as a fixed
# offset from one pointer. The bond constants need no copy: they are stored
# one row per constant (``Bonds.geom``, (N_GEOM, B)), so the law reads each
# constant of the block as contiguous numbers (scripts/roofline.py measured the
# copy at a third of the gather's time).
BLOCK = 64
# rows of the gather scratch ``tin``
IN_DX = 0  # d_ij = x_j - x_i, 3 rows
IN_THI = 3  # theta_i, 3 rows
IN_THJ = 6  # theta_j, 3 rows
N_IN = 9
# rows of ``Bonds.geom`` (N_GEOM, B), columns of its transpose ``bond_geom`` (B, 8):
GEOM_D0 = 0  # d_ij(0) at creation, 3 columns
GEOM_L0 = 3  # L0 = |d_ij(0)|
GEOM_RHO = 4  # r_i / (r_i + r_j)
GEOM_KN = 5  # k_n = E_b pi Rb^2 / L0
GEOM_RB = 6  # Rb = min(r_i, r_j) (Eq. 3)
GEOM_U0 = 7  # onset opening of softening, (sigma_t / E_b) L0
N_GEOM = 8
# columns of the packed particle mirror ``pstate`` (N, 8) that the bond gather reads
# (one cache line per particle instead of one per array)
PS_X = 0
PS_THETA = 3
N_PS = 8
# rows of the result scratch ``tout``
OUT_CODE = 0  # 0 intact, BOND_JUST_BROKEN_* breaking now, OUT_WAS_BROKEN broken before
OUT_FJ = 1  # force on j, 3 rows
OUT_TI = 4  # torque on i, 3 rows
OUT_TJ = 7  # torque on j, 3 rows
OUT_KAPPA = 10  # updated largest equivalent opening (kept only where the code is 0)
OUT_SOFTENS = 11  # 1 where an intact bond's damage grows in this step, else 0
N_OUT = 12
OUT_WAS_BROKEN = 1.0  # the code of a bond already broken (state != 0)


@njit(cache=True, error_model="numpy", inline="always")
def _normal_and_arms(dx, dy, dz, dist, rho_i):
    """Unit normal n = d / |d| and the contact-point arms d_ci = rho_i d and
    d_cj = -rho_j d, rho_j = 1 - rho_i (Eqs. 2, 5), of a bond or contact with
    d = x_j - x_i; returns (n, d_ci, d_cj) as 9 numbers."""
    rho_j = 1.0 - rho_i
    inv = 1.0 / dist
    return (dx * inv, dy * inv, dz * inv, rho_i * dx, rho_i * dy, rho_i * dz,
            -rho_j * dx, -rho_j * dy, -rho_j * dz)


@njit(cache=True, error_model="numpy")
def _gather_bond_block(start, n, pstate, bond_i, bond_j, tin):
    for k in range(n):
        b = start + k
        i = bond_i[b]
        j = bond_j[b]
        for c in range(3):
            tin[(IN_DX + c) * BLOCK + k] = pstate[j, PS_X + c] - pstate[i, PS_X + c]
            tin[(IN_THI + c) * BLOCK + k] = pstate[i, PS_THETA + c]
            tin[(IN_THJ + c) * BLOCK + k] = pstate[j, PS_THETA + c]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _bond_law_block(start, n, geom_rows, bond_family, bond_state, bond_kappa,
                    bond_strength, family_params, rotational_factor, tin, tout):
    """The bond law (total formulation) for the bonds start..start+n-1, whose
    constants are the columns start..start+n-1 of ``geom_rows`` (N_GEOM, B).
    Writes into ``tout`` (OUT_*) the code (0 for a bond that stays intact), the
    forces, the new kappa and whether the bond softens, so that the pass that
    applies them reads nothing else (it writes no array: a store into one of
    the bond arrays here would stop the compiler from vectorising the loop).

    Kinematics (Eqs. 2-6): d = x_j - x_i, n = d / |d|, arms d_ci = rho_i d and
    d_cj = -rho_j d with rho_i = r_i / (r_i + r_j); a rotation dtheta moves a
    point at arm a by dtheta x a (theta is counted from bond creation), so
    du = (dx_j + theta_j x d_cj) - (dx_i + theta_i x d_ci);
    u_n = |d| - L0 (objective, tension positive), u_s = du - (du . n) n;
    the relative rotation theta_j - theta_i splits into twist (along n) and
    bending.
    Elastic law: k_n = E_b pi Rb^2 / L0, k_s = alpha k_n, k_b = f_rot k_n Rb^2 / 4
    (= E_b I_b / L0), k_t = f_rot alpha k_n Rb^2 / 2 (= alpha E_b J_b / L0), each
    times (1 - D); F_j = -(F_n n + F_s), T_i = d_ci x (-F_j) + M,
    T_j = d_cj x F_j - M, M = M_b + M_t.
    Strength, per unit k_n (so it needs no division): sigma A / k_n =
    u_n + beta f_rot Rb |th_b| is the equivalent opening that drives the damage
    D (onset u0 = f (sigma_t / E_b) L0, full at (1 + softening_ratio) u0);
    tau A / k_n = (1 - D) alpha (|u_s| + beta f_rot Rb |th_t|) breaks the bond
    when it reaches tau_c A / k_n = max(0, (c / E_b) f L0 - (1 - D) u_n tan(phi)),
    f the bond's strength factor (in u0 already; 1 for uniform strength, which
    leaves every product exact).
    Bonds of state != 0 are evaluated too; the caller ignores their forces
    (code OUT_WAS_BROKEN), and their kappa is kept.
    """
    # two families: their parameters are picked per bond with a select
    a0 = family_params[0, FAM_SHEAR_RATIO]
    a1 = family_params[1, FAM_SHEAR_RATIO]
    m0 = family_params[0, FAM_MOMENT_FACTOR] * rotational_factor
    m1 = family_params[1, FAM_MOMENT_FACTOR] * rotational_factor
    s0 = 1.0 + family_params[0, FAM_SOFTENING_RATIO]
    s1 = 1.0 + family_params[1, FAM_SOFTENING_RATIO]
    c0 = family_params[0, FAM_COHESION_STRAIN]
    c1 = family_params[1, FAM_COHESION_STRAIN]
    p0 = family_params[0, FAM_TAN_FRICTION]
    p1 = family_params[1, FAM_TAN_FRICTION]
    # the block's bonds as views indexed from 0 (a known non-negative index lets the
    # compiler load 4 bonds at once instead of gathering them one by one)
    end = start + n
    d0x, d0y, d0z = (geom_rows[GEOM_D0, start:end], geom_rows[GEOM_D0 + 1, start:end],
                     geom_rows[GEOM_D0 + 2, start:end])
    g_l0, g_rho, g_kn = (geom_rows[GEOM_L0, start:end], geom_rows[GEOM_RHO, start:end],
                         geom_rows[GEOM_KN, start:end])
    g_rb, g_u0 = geom_rows[GEOM_RB, start:end], geom_rows[GEOM_U0, start:end]
    family, state = bond_family[start:end], bond_state[start:end]
    kappa_in, strength = bond_kappa[start:end], bond_strength[start:end]
    for k in range(n):
        first = family[k] == 0
        dx = tin[(IN_DX + 0) * BLOCK + k]
        dy = tin[(IN_DX + 1) * BLOCK + k]
        dz = tin[(IN_DX + 2) * BLOCK + k]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        nx, ny, nz, aix, aiy, aiz, ajx, ajy, ajz = _normal_and_arms(
            dx, dy, dz, dist, g_rho[k])
        tix = tin[(IN_THI + 0) * BLOCK + k]
        tiy = tin[(IN_THI + 1) * BLOCK + k]
        tiz = tin[(IN_THI + 2) * BLOCK + k]
        tjx = tin[(IN_THJ + 0) * BLOCK + k]
        tjy = tin[(IN_THJ + 1) * BLOCK + k]
        tjz = tin[(IN_THJ + 2) * BLOCK + k]
        # dx_j - dx_i = d - d(0)
        dux = (dx - d0x[k]) + (tjy * ajz - tjz * ajy) - (
            tiy * aiz - tiz * aiy)
        duy = (dy - d0y[k]) + (tjz * ajx - tjx * ajz) - (
            tiz * aix - tix * aiz)
        duz = (dz - d0z[k]) + (tjx * ajy - tjy * ajx) - (
            tix * aiy - tiy * aix)
        l0 = g_l0[k]
        rb = g_rb[k]
        un = dist - l0
        dun = dux * nx + duy * ny + duz * nz
        usx = dux - dun * nx
        usy = duy - dun * ny
        usz = duz - dun * nz
        rx = tjx - tix
        ry = tjy - tiy
        rz = tjz - tiz
        rn = rx * nx + ry * ny + rz * nz
        ttx = rn * nx
        tty = rn * ny
        ttz = rn * nz
        tbx = rx - ttx
        tby = ry - tty
        tbz = rz - ttz
        kn = g_kn[k]
        alpha = a0 if first else a1
        beta_rb = (m0 if first else m1) * rb
        # tension softening, irreversible through kappa
        kappa_old = kappa_in[k]
        kappa = max(kappa_old, un + beta_rb * math.sqrt(tbx * tbx + tby * tby + tbz * tbz))
        u0 = g_u0[k]
        uf = (s0 if first else s1) * u0
        g = _integrity(kappa, u0, uf)
        # Mohr-Coulomb shear strength, raised by compression (u_n < 0)
        tau = g * alpha * (math.sqrt(usx * usx + usy * usy + usz * usz) + beta_rb * abs(rn))
        cl0 = l0 * strength[k]  # f L0
        tau_c = max((c0 if first else c1) * cl0 - g * un * (p0 if first else p1), 0.0)
        sheared = (tau > 0.0) & (tau >= tau_c)
        intact = state[k] == BOND_INTACT
        code = OUT_WAS_BROKEN if not intact else (
            BOND_JUST_BROKEN_TENSION if kappa >= uf else (
                BOND_JUST_BROKEN_SHEAR if sheared else 0.0))
        softens = (code == 0.0) & (kappa > kappa_old) & (kappa > u0)
        gkn = g * kn
        gks = gkn * alpha
        rb2 = rotational_factor * rb * rb
        gkb = gkn * rb2 * 0.25
        gkt = gks * rb2 * 0.5
        fn = gkn * un
        fjx = -(fn * nx + gks * usx)
        fjy = -(fn * ny + gks * usy)
        fjz = -(fn * nz + gks * usz)
        mx = gkb * tbx + gkt * ttx
        my = gkb * tby + gkt * tty
        mz = gkb * tbz + gkt * ttz
        tout[OUT_CODE * BLOCK + k] = code
        tout[OUT_KAPPA * BLOCK + k] = kappa
        tout[OUT_SOFTENS * BLOCK + k] = 1.0 if softens else 0.0
        tout[(OUT_FJ + 0) * BLOCK + k] = fjx
        tout[(OUT_FJ + 1) * BLOCK + k] = fjy
        tout[(OUT_FJ + 2) * BLOCK + k] = fjz
        tout[(OUT_TI + 0) * BLOCK + k] = -(aiy * fjz - aiz * fjy) + mx
        tout[(OUT_TI + 1) * BLOCK + k] = -(aiz * fjx - aix * fjz) + my
        tout[(OUT_TI + 2) * BLOCK + k] = -(aix * fjy - aiy * fjx) + mz
        tout[(OUT_TJ + 0) * BLOCK + k] = (ajy * fjz - ajz * fjy) - mx
        tout[(OUT_TJ + 1) * BLOCK + k] = (ajz * fjx - ajx * fjz) - my
        tout[(OUT_TJ + 2) * BLOCK + k] = (ajx * fjy - ajy * fjx) - mz




@njit(cache=True, error_model="numpy", inline="always")
def _integrity(kappa, u0, uf):
    """g = 1 - D of the linear softening law at the largest opening kappa:
    1 up to the onset opening u0, then u0 (uf - kappa) / (kappa (uf - u0)),
    which is 0 at the full opening uf (the secant stiffness of the triangle).
    Written as a select, without a branch, so that the bond law vectorises."""
    softened = u0 * (uf - kappa) / (kappa * (uf - u0))
    return 1.0 if kappa <= u0 else softened


@njit(cache=True, error_model="numpy", inline="always")
def _damage(kappa, u0, uf):
    """Damage D = 1 - g of the linear softening law at the largest opening kappa
    (`_integrity`): 0 up to u0, 1 at uf."""
    return 1.0 - _integrity(kappa, u0, uf)


@njit(cache=True, error_model="numpy")
def bond_damage(bond_kappa, bond_geom, bond_family, bond_state, family_params):
    """(B,) damage of every bond in [0, 1] (for the output, not the law): a broken
    bond counts 1, an intact one its softening damage `_damage` (0 for a bond
    that has not passed its onset opening, or whose family is brittle)."""
    out = np.zeros(bond_kappa.shape[0])
    for b in range(bond_kappa.shape[0]):
        if bond_state[b] != BOND_INTACT:
            out[b] = 1.0
            continue
        kappa = bond_kappa[b]
        u0 = bond_geom[b, GEOM_U0]
        uf = (1.0 + family_params[bond_family[b], FAM_SOFTENING_RATIO]) * u0
        if kappa > u0 and uf > u0:
            out[b] = min(max(_damage(kappa, u0, uf), 0.0), 1.0)
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _bond_deformation(dx, dy, dz, d0x, d0y, d0z, rho_i, l0, tix, tiy, tiz, tjx, tjy, tjz):
    """The scalar deformation measures of a bond (for its energy; the vectorised
    bond law `_bond_law_block` keeps its own component form): u_n = |d| - L0,
    |u_s|^2 and |th_b|^2 (clamped at 0 against rounding) and the twist th_t,
    with du = (d - d0) + theta_j x (-rho_j d) - theta_i x (rho_i d) and
    th = theta_j - theta_i."""
    rho_j = 1.0 - rho_i
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    un = dist - l0
    dux = (dx - d0x) - rho_j * (tjy * dz - tjz * dy) - rho_i * (tiy * dz - tiz * dy)
    duy = (dy - d0y) - rho_j * (tjz * dx - tjx * dz) - rho_i * (tiz * dx - tix * dz)
    duz = (dz - d0z) - rho_j * (tjx * dy - tjy * dx) - rho_i * (tix * dy - tiy * dx)
    rx = tjx - tix
    ry = tjy - tiy
    rz = tjz - tiz
    dun = (dux * dx + duy * dy + duz * dz) / dist
    us2 = dux * dux + duy * duy + duz * duz - dun * dun
    rn = (rx * dx + ry * dy + rz * dz) / dist
    tb2 = rx * rx + ry * ry + rz * rz - rn * rn
    return un, max(us2, 0.0), rn, max(tb2, 0.0)


@njit(cache=True, error_model="numpy")
def bond_elastic_energy(x, theta, bond_i, bond_j, bond_geom, bond_family, bond_kappa,
                        bond_state, family_params, rotational_factor):
    """Elastic energy stored in the intact bonds [J] (serial, for diagnostics):
    (1 - D) (k_n u_n^2 + k_s |u_s|^2 + k_b |th_b|^2 + k_t th_t^2) / 2
    (`_bond_deformation`)."""
    energy = 0.0
    for b in range(bond_i.shape[0]):
        if bond_state[b] != BOND_INTACT:
            continue
        i = bond_i[b]
        j = bond_j[b]
        un, us2, rn, tb2 = _bond_deformation(
            x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2],
            bond_geom[b, GEOM_D0], bond_geom[b, GEOM_D0 + 1], bond_geom[b, GEOM_D0 + 2],
            bond_geom[b, GEOM_RHO], bond_geom[b, GEOM_L0],
            theta[i, 0], theta[i, 1], theta[i, 2], theta[j, 0], theta[j, 1], theta[j, 2])
        f = bond_family[b]
        alpha = family_params[f, FAM_SHEAR_RATIO]
        rb = bond_geom[b, GEOM_RB]
        kn = bond_geom[b, GEOM_KN]
        kb = rotational_factor * kn * rb * rb * 0.25
        kt = rotational_factor * alpha * kn * rb * rb * 0.5
        u0 = bond_geom[b, GEOM_U0]
        uf = (1.0 + family_params[f, FAM_SOFTENING_RATIO]) * u0
        g = 1.0 - _damage(bond_kappa[b], u0, uf)
        energy += 0.5 * g * (kn * un * un + alpha * kn * us2 + kb * tb2 + kt * rn * rn)
    return energy


@njit(cache=True, error_model="numpy")
def _block_bond_energy(k, b, tin, bond_geom, alpha, rotational_factor):
    """Undamaged elastic energy (k_n u_n^2 + k_s |u_s|^2 + k_b |th_b|^2 +
    k_t th_t^2) / 2 of bond k of a gathered block (`_bond_deformation`). Serial
    and scalar: it runs only for the few bonds that soften or break in a step
    (energy bookkeeping)."""
    un, us2, rn, tb2 = _bond_deformation(
        tin[(IN_DX + 0) * BLOCK + k], tin[(IN_DX + 1) * BLOCK + k], tin[(IN_DX + 2) * BLOCK + k],
        bond_geom[b, GEOM_D0], bond_geom[b, GEOM_D0 + 1], bond_geom[b, GEOM_D0 + 2],
        bond_geom[b, GEOM_RHO], bond_geom[b, GEOM_L0],
        tin[(IN_THI + 0) * BLOCK + k], tin[(IN_THI + 1) * BLOCK + k],
        tin[(IN_THI + 2) * BLOCK + k], tin[(IN_THJ + 0) * BLOCK + k],
        tin[(IN_THJ + 1) * BLOCK + k], tin[(IN_THJ + 2) * BLOCK + k])
    kn = bond_geom[b, GEOM_KN]
    rb = bond_geom[b, GEOM_RB]
    rb2 = rotational_factor * rb * rb
    return 0.5 * kn * (un * un + alpha * us2 + 0.25 * rb2 * tb2 + 0.5 * alpha * rb2 * rn * rn)


@njit(cache=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


# --------------------------------------------------------------------------
# Contacts (MODEL.md section 4)
# --------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _slip_dissipation(kt, scale, sx, sy, sz, px, py, pz):
    """Energy dissipated when a tangential spring is cut back to the Coulomb
    limit: with s_prev the spring at the start of the step (in the current
    tangent plane), s_trial = s_prev + the step's tangential displacement and
    s = scale s_trial the capped spring, k_t (s_trial - s) . (s_prev + s) / 2.
    That is the step's work of the spring force (trapezoidal, the force going
    from k_t s_prev to k_t s) less the change of its elastic energy, so the
    energy balance closes step by step: mu F_n times the slip for steady
    sliding, and the released spring energy when the normal force drops."""
    g = 0.5 * kt * (1.0 - scale)
    return g * (sx * (px + scale * sx) + sy * (py + scale * sy) + sz * (pz + scale * sz))


@njit(cache=True, error_model="numpy", inline="always")
def _contact_stiffness(ri, rj, ei, ej):
    """Normal stiffness of a particle-particle contact, the two spheres' springs
    in series: k_n = pi Rb^2 / (r_i / E_i + r_j / E_j), Rb = min(r_i, r_j)."""
    rb = min(ri, rj)
    return math.pi * rb * rb / (ri / ei + rj / ej)


@njit(cache=True, error_model="numpy", inline="always")
def _platen_stiffness(r, e):
    """Normal stiffness of a sphere against a rigid plane or wall: pi r E."""
    return math.pi * r * e


# inlined (at Numba's IR level) into `_chunk_forces` (broken bonds) and
# `_pair_forces` (contact candidates), where it was a call with 9 array arguments
# for each (BENCHMARKS.md, "What a step of a real run costs"): inside the step it
# is compiled with the options of those two (the same: error_model numpy, no
# fastmath), not its own, so a fastmath or error_model set here would not reach
# the step, and one set on either of them would reach this law
@njit(cache=True, error_model="numpy", inline="always")
def _contact_law(i, j, x, v, w, radius, phase_modulus, phase_friction, phase, shear_ratio, dt,
                 us_hist, p, roll_hist, rolling):
    """Linear spring-Coulomb contact between spheres i and j.

    Normal force k_n delta (no tension), k_n = pi Rb^2 / (r_i / E_i + r_j / E_j);
    tangential spring k_t = shear_ratio k_n on the accumulated tangential
    displacement ``us_hist[p]`` (updated here), carried into the current tangent
    plane with its length kept, and capped at mu |F_n|, mu the smaller friction
    of the two phases. Contact-point arms as for bonds (Eq. 2).
    With ``rolling`` = eta > 0, a rolling/twisting resistance acts besides
    (`_rolling_moment`, its history in ``roll_hist[p]``).
    Returns (F_j, T_i, T_j) as 9 numbers, like the bond law, and the energy
    dissipated by slip in this step (see `_slip_dissipation`)."""
    ri = radius[i]
    rj = radius[j]
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    d2 = dx * dx + dy * dy + dz * dz
    reach = ri + rj
    if d2 >= reach * reach:
        us_hist[p, 0] = 0.0
        us_hist[p, 1] = 0.0
        us_hist[p, 2] = 0.0
        if rolling > 0.0:
            for k in range(N_ROLL):
                roll_hist[p, k] = 0.0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dist = math.sqrt(d2)
    delta = reach - dist
    nx, ny, nz, aix, aiy, aiz, ajx, ajy, ajz = _normal_and_arms(dx, dy, dz, dist, ri / reach)
    kn = _contact_stiffness(ri, rj, phase_modulus[phase[i]], phase_modulus[phase[j]])
    kt = shear_ratio * kn
    mu = min(phase_friction[phase[i]], phase_friction[phase[j]])
    # relative velocity of the contact points
    dvx = (v[j, 0] + w[j, 1] * ajz - w[j, 2] * ajy) - (v[i, 0] + w[i, 1] * aiz - w[i, 2] * aiy)
    dvy = (v[j, 1] + w[j, 2] * ajx - w[j, 0] * ajz) - (v[i, 1] + w[i, 2] * aix - w[i, 0] * aiz)
    dvz = (v[j, 2] + w[j, 0] * ajy - w[j, 1] * ajx) - (v[i, 2] + w[i, 0] * aiy - w[i, 1] * aix)
    dvn = dvx * nx + dvy * ny + dvz * nz
    sx = us_hist[p, 0]
    sy = us_hist[p, 1]
    sz = us_hist[p, 2]
    s2 = sx * sx + sy * sy + sz * sz
    if s2 > 0.0:
        sn = sx * nx + sy * ny + sz * nz
        sx -= sn * nx
        sy -= sn * ny
        sz -= sn * nz
        st2 = sx * sx + sy * sy + sz * sz
        if st2 > 0.0:
            scale = math.sqrt(s2 / st2)
            sx *= scale
            sy *= scale
            sz *= scale
    px = sx
    py = sy
    pz = sz
    sx += (dvx - dvn * nx) * dt
    sy += (dvy - dvn * ny) * dt
    sz += (dvz - dvn * nz) * dt
    fn = kn * delta
    ft = kt * math.sqrt(sx * sx + sy * sy + sz * sz)
    cap = mu * fn
    slip = 0.0
    if ft > cap:
        scale = cap / ft
        slip = _slip_dissipation(kt, scale, sx, sy, sz, px, py, pz)
        sx *= scale
        sy *= scale
        sz *= scale
    us_hist[p, 0] = sx
    us_hist[p, 1] = sy
    us_hist[p, 2] = sz
    fjx = fn * nx - kt * sx
    fjy = fn * ny - kt * sy
    fjz = fn * nz - kt * sz
    mx = my = mz = 0.0
    if rolling > 0.0:
        mx, my, mz, roll_slip = _rolling_moment(
            w[j, 0] - w[i, 0], w[j, 1] - w[i, 1], w[j, 2] - w[i, 2], nx, ny, nz,
            kt * (ri * rj / reach) ** 2, rolling * (ri * rj / reach) * fn, dt, roll_hist, p)
        slip += roll_slip
    return (fjx, fjy, fjz,
            -(aiy * fjz - aiz * fjy) + mx, -(aiz * fjx - aix * fjz) + my,
            -(aix * fjy - aiy * fjx) + mz,
            ajy * fjz - ajz * fjy - mx, ajz * fjx - ajx * fjz - my, ajx * fjy - ajy * fjx - mz,
            slip)


@njit(cache=True, error_model="numpy", inline="always")
def _rolling_moment(dwx, dwy, dwz, nx, ny, nz, kr, m_max, dt, roll_hist, p):
    """Rolling and twisting resistance of a touching contact (elastic-plastic,
    as PFC's rolling-resistance linear model, with a twist added; not YADE's
    CohFrictPhys, whose spring and cap differ): the relative rotation theta_j - theta_i since the
    spheres touched is accumulated from the relative angular velocity (dw =
    w_j - w_i, times dt) in ``roll_hist[p]``, its bending part (ROLL_BEND, in
    the tangent plane, carried into the current one with its length kept, like
    the tangential spring) and its twist about n (ROLL_TWIST) each on a spring
    k_r = k_t Rbar^2 (Rbar = r_i r_j / (r_i + r_j)), each moment capped at
    m_max = eta Rbar F_n. Returns the moment M (on i +M, on j -M, as for the
    bonds' bending and twisting springs) and the energy the caps dissipated in
    this step (`_slip_dissipation`'s form, for each spring)."""
    bx = roll_hist[p, ROLL_BEND]
    by = roll_hist[p, ROLL_BEND + 1]
    bz = roll_hist[p, ROLL_BEND + 2]
    b2 = bx * bx + by * by + bz * bz
    if b2 > 0.0:
        bn = bx * nx + by * ny + bz * nz
        bx -= bn * nx
        by -= bn * ny
        bz -= bn * nz
        bt2 = bx * bx + by * by + bz * bz
        if bt2 > 0.0:
            scale = math.sqrt(b2 / bt2)
            bx *= scale
            by *= scale
            bz *= scale
    px = bx
    py = by
    pz = bz
    dwn = dwx * nx + dwy * ny + dwz * nz
    bx += (dwx - dwn * nx) * dt
    by += (dwy - dwn * ny) * dt
    bz += (dwz - dwn * nz) * dt
    t_prev = roll_hist[p, ROLL_TWIST]
    t = t_prev + dwn * dt
    diss = 0.0
    mb = kr * math.sqrt(bx * bx + by * by + bz * bz)
    if mb > m_max:
        scale = m_max / mb
        diss += _slip_dissipation(kr, scale, bx, by, bz, px, py, pz)
        bx *= scale
        by *= scale
        bz *= scale
    mt = kr * abs(t)
    if mt > m_max:
        scale = m_max / mt
        diss += 0.5 * kr * (1.0 - scale) * t * (t_prev + scale * t)
        t *= scale
    roll_hist[p, ROLL_BEND] = bx
    roll_hist[p, ROLL_BEND + 1] = by
    roll_hist[p, ROLL_BEND + 2] = bz
    roll_hist[p, ROLL_TWIST] = t
    return kr * (bx + t * nx), kr * (by + t * ny), kr * (bz + t * nz), diss


@njit(cache=True, error_model="numpy")
def contact_elastic_energy(x, radius, phase_modulus, phase, shear_ratio, pair_i, pair_j,
                           pair_us, pair_roll):
    """Elastic energy of the contact springs [J]: (k_n delta^2 + k_t |u_s|^2) / 2,
    plus k_r (|bend|^2 + twist^2) / 2 of the rolling springs where ``pair_roll``
    has rows (k_r = k_t Rbar^2, `_rolling_moment`)."""
    energy = 0.0
    rolling = pair_roll.shape[0] > 0
    for p in range(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        d = x[j] - x[i]
        delta = radius[i] + radius[j] - math.sqrt(_dot(d, d))
        if delta <= 0.0:
            continue
        kn = _contact_stiffness(radius[i], radius[j], phase_modulus[phase[i]],
                                phase_modulus[phase[j]])
        energy += 0.5 * kn * (delta * delta + shear_ratio * _dot(pair_us[p], pair_us[p]))
        if rolling:
            rbar = radius[i] * radius[j] / (radius[i] + radius[j])
            r2 = 0.0
            for k in range(N_ROLL):
                r2 += pair_roll[p, k] * pair_roll[p, k]
            energy += 0.5 * shear_ratio * kn * rbar * rbar * r2
    return energy


# --------------------------------------------------------------------------
# All interaction forces: fixed chunks, each summed on its own
# --------------------------------------------------------------------------
# The particles are cut into fixed chunks of consecutive indices (the cut does
# not depend on the number of threads). A chunk owns the bonds and contacts
# whose first particle i lies in it (both lists are sorted by i, with j > i) and
# adds their forces, as it goes, into a buffer of its own that covers the
# particles from its first one to the largest j it touches. The chunks run in
# parallel; then each particle sums, in chunk order, the buffers that cover it.
# Every particle therefore receives the same numbers in the same order on any
# number of threads: results are bit-for-bit identical with 1 or many.

# inlined into `_chunk_forces`, as `_contact_law` (see there)
@njit(cache=True, error_model="numpy", inline="always")
def _broken_pair(b, code, x, v, w, radius, phase, phase_modulus, phase_friction,
                 contact_shear_ratio, dt, bond_i, bond_j, bond_state, bond_us, bond_roll,
                 rolling):
    """The interaction of a bond pair that is broken, or just failed (code != 0):
    mark it broken, and evaluate the contact law instead (a broken bond is a
    contact from that step on). ``bond_us[b, :3]`` holds its tangential
    history; the caller passes the bond constants there, whose d_ij(0) columns
    a broken bond no longer needs. Returns (newly broken, F_j, T_i, T_j, slip
    dissipation)."""
    fresh = 0
    if bond_state[b] == BOND_INTACT:
        bond_state[b] = np.int8(code)
        fresh = 1
        # the new contact starts with no tangential spring
        bond_us[b, 0] = 0.0
        bond_us[b, 1] = 0.0
        bond_us[b, 2] = 0.0
        if rolling > 0.0:
            for k in range(N_ROLL):
                bond_roll[b, k] = 0.0
    c = _contact_law(bond_i[b], bond_j[b], x, v, w, radius, phase_modulus, phase_friction,
                     phase, contact_shear_ratio, dt, bond_us, b, bond_roll, rolling)
    return fresh, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9]


@njit(cache=True, error_model="numpy")
def _softening_dissipation(k, b, kappa, kappa_old, tin, bond_geom, bond_family,
                           family_params, rotational_factor):
    """(g_old - g_new) E_0: the elastic energy a bond loses when its damage grows
    from D(kappa_old) to D(kappa) at the current deformation, E_0 being its
    undamaged energy there and g = 1 - D (kappa = inf: all of it, the bond
    breaks). Summed over the steps, this is the area of the softening triangle
    k_n u0 uf / 2 for a bond pulled apart (secant unloading stores the rest)."""
    f = bond_family[b]
    u0 = bond_geom[b, GEOM_U0]
    uf = (1.0 + family_params[f, FAM_SOFTENING_RATIO]) * u0
    g_old = 1.0 - _damage(kappa_old, u0, uf)
    g_new = 0.0 if kappa >= uf else 1.0 - _damage(kappa, u0, uf)
    if g_old <= g_new:
        return 0.0
    return (g_old - g_new) * _block_bond_energy(k, b, tin, bond_geom,
                                                family_params[f, FAM_SHEAR_RATIO],
                                                rotational_factor)


@njit(cache=True, error_model="numpy")
def _contact_normal_energy(i, j, x, radius, phase_modulus, phase):
    """k_n delta^2 / 2 of the contact law for the pair (i, j) at x (0 apart)."""
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    delta = radius[i] + radius[j] - math.sqrt(dx * dx + dy * dy + dz * dz)
    if delta <= 0.0:
        return 0.0
    kn = _contact_stiffness(radius[i], radius[j], phase_modulus[phase[i]],
                            phase_modulus[phase[j]])
    return 0.5 * kn * delta * delta


@njit(cache=True)
def _add6(buf, p, fx, fy, fz, tx, ty, tz):
    buf[p, 0] += fx
    buf[p, 1] += fy
    buf[p, 2] += fz
    buf[p, 3] += tx
    buf[p, 4] += ty
    buf[p, 5] += tz


@njit(cache=True, inline="always")
def _add_interaction(buf, base, owner, fx, fy, fz, tx, ty, tz, i, j,
                     fjx, fjy, fjz, tix, tiy, tiz, tjx, tjy, tjz):
    """Add one interaction (F_j, T_i, T_j) to a chunk's buffer: -F_j and T_i to
    the running sums (fx..tz) of the particle i whose interactions are being
    visited (``owner``; its sums go into the buffer when i changes), F_j and
    T_j to row j at once. Returns the owner and its sums."""
    if i != owner:
        if owner >= 0:
            _add6(buf, base + owner, fx, fy, fz, tx, ty, tz)
        owner = i
        fx = fy = fz = tx = ty = tz = 0.0
    fx -= fjx
    fy -= fjy
    fz -= fjz
    tx += tix
    ty += tiy
    tz += tiz
    _add6(buf, base + j, fjx, fjy, fjz, tjx, tjy, tjz)
    return owner, fx, fy, fz, tx, ty, tz


# inlined into `_pair_forces`: a candidate contact out of reach is skipped there.
# `_contact_law` would zero its history and return zeros; adding exact zeros leaves
# every sum as it is (a sum that starts at +0 never becomes -0, and x + 0 = x for
# every other x), so the skip changes no number, as in the packing's
# `normal_forces`. (The same skip in the bond loop, for broken bonds, made its
# intact bonds 15-35 % slower in the four ways it was written; `Simulation._drop_far_broken`
# takes most of those out of the loop instead.)
@njit(cache=True, error_model="numpy", inline="always")
def _out_of_reach(dx, dy, dz, reach):
    """`_contact_law`'s test, the same operations in the same order: the
    spheres at d = x_j - x_i, reach = r_i + r_j apart, do not touch."""
    return dx * dx + dy * dy + dz * dz >= reach * reach


@njit(cache=True, error_model="numpy", inline="always")
def _clear_history(us_hist, p, roll_hist, rolling):
    """What `_contact_law` does to a contact out of reach: its tangential (and
    rolling) history set to +0, stored whatever it holds (a test for zero would
    leave a -0 there, which the law overwrites). (`_contact_law` keeps its own
    copy of these lines as it was: it is inlined into the bond loop too, where
    every change tried made the intact bonds slower; see the comment above.)"""
    us_hist[p, 0] = 0.0
    us_hist[p, 1] = 0.0
    us_hist[p, 2] = 0.0
    if rolling > 0.0:
        for k in range(N_ROLL):
            roll_hist[p, k] = 0.0


@njit(cache=True, error_model="numpy")
def _pair_forces(q0, q1, particles, pairs, law, chunk_buffer, base, dt, friction):
    """The contact candidates q0..q1-1 of a chunk into its buffer, after its bonds
    (`_chunk_forces`; a function of its own, so that its code does not change how
    the compiler lays out the bond loop: inside it, it made the loop over intact
    bonds 6-9 % slower). A candidate out of reach is skipped (`_out_of_reach`).
    Returns ``friction`` (the chunk's slip energy so far) with theirs added, one
    by one in their order, as the sum was always taken."""
    x, v, w, radius, phase = particles.x, particles.v, particles.w, particles.radius, \
        particles.phase
    pair_i, pair_j, pair_us = pairs.i, pairs.j, pairs.us
    owner = -1
    fx = fy = fz = tx = ty = tz = 0.0
    for q in range(q0, q1):
        i = pair_i[q]
        j = pair_j[q]
        if _out_of_reach(x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2],
                         radius[i] + radius[j]):
            _clear_history(pair_us, q, pairs.roll, law.rolling_friction)
            continue
        r = _contact_law(i, j, x, v, w, radius, law.phase_modulus, law.phase_friction, phase,
                         law.contact_shear_ratio, dt, pair_us, q, pairs.roll,
                         law.rolling_friction)
        owner, fx, fy, fz, tx, ty, tz = _add_interaction(
            chunk_buffer, base, owner, fx, fy, fz, tx, ty, tz, i, j,
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8])
        friction += r[9]
    if owner >= 0:
        _add6(chunk_buffer, base + owner, fx, fy, fz, tx, ty, tz)
    return friction


@njit(cache=True, error_model="numpy")
def _chunk_forces(c, particles, bonds, pairs, chunks, law, dt):
    """Forces of chunk c's bonds and contacts into its buffer (rows of force and
    torque side by side, one cache line per particle). Within the chunk,
    the contributions of a particle's own interactions (it is i) are summed in
    registers and added once; those where it is j are added one by one.
    Adds the energy its interactions dissipated in this step to row c of
    ``chunks.dissipation`` (DISS_*). Returns the number of bonds that broke."""
    x, v, w, radius, phase, pstate = (particles.x, particles.v, particles.w, particles.radius,
                                      particles.phase, particles.pstate)
    bond_i, bond_j, bond_family = bonds.i, bonds.j, bonds.family
    geom_rows = bonds.geom  # (N_GEOM, B): what the bond law reads
    bond_geom = geom_rows.T  # (B, N_GEOM), the view the scalar paths index by bond
    bond_kappa, bond_state, bond_start = bonds.kappa, bonds.state, bonds.start
    bond_us = bond_geom  # a broken bond keeps its contact history in its d_ij(0) columns
    pair_start = pairs.start
    chunk_first, chunk_offset, chunk_buffer = chunks.first, chunks.offset, chunks.buffer
    dissipation = chunks.dissipation
    phase_modulus, phase_friction, family_params = (law.phase_modulus, law.phase_friction,
                                                    law.family_params)
    contact_shear_ratio, rotational_factor = law.contact_shear_ratio, law.rotational_factor
    p0 = chunk_first[c]
    p1 = chunk_first[c + 1]
    base = chunk_offset[c] - p0  # buffer row of particle p: base + p
    for s in range(chunk_offset[c], chunk_offset[c + 1]):
        for k in range(6):
            chunk_buffer[s, k] = 0.0
    tin = np.empty(N_IN * BLOCK)
    tout = np.empty(N_OUT * BLOCK)
    n_broken = 0
    friction = 0.0
    softening = 0.0
    breakage = 0.0
    owner = -1
    fx = fy = fz = tx = ty = tz = 0.0
    b_end = bond_start[p1]
    for start in range(bond_start[p0], b_end, BLOCK):
        n = min(BLOCK, b_end - start)
        _gather_bond_block(start, n, pstate, bond_i, bond_j, tin)
        _bond_law_block(start, n, geom_rows, bond_family, bond_state, bond_kappa,
                        bonds.strength, family_params, rotational_factor, tin, tout)
        for k in range(n):
            b = start + k
            i = bond_i[b]
            j = bond_j[b]
            code = tout[OUT_CODE * BLOCK + k]
            if code == 0.0:
                if tout[OUT_SOFTENS * BLOCK + k] != 0.0:
                    # the bond softens: the stiffness it loses takes its share of the
                    # stored energy with it
                    softening += _softening_dissipation(
                        k, b, tout[OUT_KAPPA * BLOCK + k], bond_kappa[b], tin, bond_geom,
                        bond_family, family_params, rotational_factor)
                bond_kappa[b] = tout[OUT_KAPPA * BLOCK + k]
                fjx = tout[(OUT_FJ + 0) * BLOCK + k]
                fjy = tout[(OUT_FJ + 1) * BLOCK + k]
                fjz = tout[(OUT_FJ + 2) * BLOCK + k]
                tix = tout[(OUT_TI + 0) * BLOCK + k]
                tiy = tout[(OUT_TI + 1) * BLOCK + k]
                tiz = tout[(OUT_TI + 2) * BLOCK + k]
                tjx = tout[(OUT_TJ + 0) * BLOCK + k]
                tjy = tout[(OUT_TJ + 1) * BLOCK + k]
                tjz = tout[(OUT_TJ + 2) * BLOCK + k]
            else:
                if bond_state[b] == BOND_INTACT:
                    # it breaks: what it stored is lost, less what the contact it
                    # becomes stores at once
                    breakage += (_softening_dissipation(k, b, math.inf, bond_kappa[b], tin,
                                                        bond_geom, bond_family,
                                                        family_params, rotational_factor)
                                 - _contact_normal_energy(i, j, x, radius, phase_modulus, phase))
                fresh, fjx, fjy, fjz, tix, tiy, tiz, tjx, tjy, tjz, sl = _broken_pair(
                    b, code, x, v, w, radius, phase, phase_modulus, phase_friction,
                    contact_shear_ratio, dt, bond_i, bond_j, bond_state, bond_us, bonds.roll,
                    law.rolling_friction)
                n_broken += fresh
                friction += sl
            owner, fx, fy, fz, tx, ty, tz = _add_interaction(
                chunk_buffer, base, owner, fx, fy, fz, tx, ty, tz, i, j,
                fjx, fjy, fjz, tix, tiy, tiz, tjx, tjy, tjz)
    if owner >= 0:
        _add6(chunk_buffer, base + owner, fx, fy, fz, tx, ty, tz)
    friction = _pair_forces(pair_start[p0], pair_start[p1], particles, pairs, law,
                            chunk_buffer, base, dt, friction)
    dissipation[c, DISS_FRICTION] += friction
    dissipation[c, DISS_SOFTENING] += softening
    dissipation[c, DISS_BREAKAGE] += breakage
    return n_broken


@njit(cache=True, parallel=True, error_model="numpy")
def interaction_forces(particles, bonds, pairs, chunks, law, dt):
    """Bond and contact forces and torques into ``particles.force``/``torque``
    (overwritten). Chunk c covers particles first[c] <= p < end[c] in buffer
    rows from offset[c]; cover[c] is the first chunk whose buffer reaches into
    chunk c (`Chunks`). Chunk c adds the energy its interactions dissipate to
    ``chunks.dissipation[c]``. Returns the number of bonds that broke."""
    x, theta, pstate = particles.x, particles.theta, particles.pstate
    force, torque = particles.force, particles.torque
    chunk_first, chunk_end, chunk_cover = chunks.first, chunks.end, chunks.cover
    chunk_offset, chunk_buffer = chunks.offset, chunks.buffer
    n = x.shape[0]
    for p in prange(n):
        for k in range(3):
            pstate[p, PS_X + k] = x[p, k]
            pstate[p, PS_THETA + k] = theta[p, k]
    n_chunks = chunk_end.shape[0]
    n_broken = 0
    for c in prange(n_chunks):
        n_broken += _chunk_forces(c, particles, bonds, pairs, chunks, law, dt)
    for c in prange(n_chunks):
        for p in range(chunk_first[c], chunk_first[c + 1]):
            fx = fy = fz = tx = ty = tz = 0.0
            for e in range(chunk_cover[c], c + 1):
                if p < chunk_end[e]:
                    s = chunk_offset[e] + p - chunk_first[e]
                    fx += chunk_buffer[s, 0]
                    fy += chunk_buffer[s, 1]
                    fz += chunk_buffer[s, 2]
                    tx += chunk_buffer[s, 3]
                    ty += chunk_buffer[s, 4]
                    tz += chunk_buffer[s, 5]
            force[p, 0] = fx
            force[p, 1] = fy
            force[p, 2] = fz
            torque[p, 0] = tx
            torque[p, 1] = ty
            torque[p, 2] = tz
    return n_broken


# --------------------------------------------------------------------------
# Platens (MODEL.md section 5)
# --------------------------------------------------------------------------
@njit(cache=True)
def _platen_overlap(z, r, side, z_platen):
    """Overlap of a sphere (centre height z, radius r) with the bottom (side +1)
    or top (side -1) platen at z_platen; > 0 in contact."""
    if side > 0:
        return z_platen - (z - r)
    return (z + r) - z_platen


@njit(cache=True)
def platen_forces(x, v, w, radius, phase_modulus, phase, shear_ratio, end_friction, dt,
                  candidates, side, z_platen, platen_us, force, torque):
    """Contacts of the particles in ``candidates`` with one rigid platen.

    ``side`` is +1 for the bottom platen (its normal points up, into the
    specimen) and -1 for the top one. Normal stiffness pi r E_i (rigid platen),
    tangential spring shear_ratio k_n capped at end_friction |F_n|;
    end_friction = inf means no slip and 0 means frictionless (no tangential
    history is kept). Adds to ``force``/``torque``; returns the compressive
    reaction on the platen [N] and the energy dissipated by slip in this step
    [J] (`_slip_dissipation`). Serial: the candidates are few, and the sums are
    then taken in a fixed order."""
    reaction = 0.0
    slip = 0.0
    frictional = end_friction > 0.0
    for c in range(candidates.shape[0]):
        i = candidates[c]
        r = radius[i]
        delta = _platen_overlap(x[i, 2], r, side, z_platen)
        if delta <= 0.0:
            platen_us[i, 0] = 0.0
            platen_us[i, 1] = 0.0
            continue
        kn = _platen_stiffness(r, phase_modulus[phase[i]])
        fn = kn * delta
        force[i, 2] += side * fn
        reaction += fn
        if not frictional:
            continue
        arm_z = -side * r  # from the centre to the contact point
        # velocity of the contact point, v + w x (0, 0, arm_z); the platen does not slide
        vcx = v[i, 0] + w[i, 1] * arm_z
        vcy = v[i, 1] - w[i, 0] * arm_z
        sx = platen_us[i, 0] + vcx * dt
        sy = platen_us[i, 1] + vcy * dt
        kt = shear_ratio * kn
        ft = kt * math.sqrt(sx * sx + sy * sy)
        cap = end_friction * fn
        if ft > cap:
            scale = cap / ft
            slip += _slip_dissipation(kt, scale, sx, sy, 0.0, platen_us[i, 0],
                                      platen_us[i, 1], 0.0)
            sx *= scale
            sy *= scale
        platen_us[i, 0] = sx
        platen_us[i, 1] = sy
        ftx = -kt * sx
        fty = -kt * sy
        force[i, 0] += ftx
        force[i, 1] += fty
        # (0, 0, arm_z) x (ftx, fty, 0)
        torque[i, 0] += -arm_z * fty
        torque[i, 1] += arm_z * ftx
    return reaction, slip


@njit(cache=True)
def wall_forces(x, radius, phase_modulus, phase, candidates, wall_radius, force):
    """Frictionless contact of the particles in ``candidates`` with a rigid
    cylindrical wall of radius ``wall_radius`` about the z axis (used to make
    packings): normal stiffness pi r E_i, force towards the axis."""
    for c in range(candidates.shape[0]):
        i = candidates[c]
        rho = math.sqrt(x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1])
        delta = rho + radius[i] - wall_radius
        if delta <= 0.0 or rho == 0.0:
            continue
        fn = _platen_stiffness(radius[i], phase_modulus[phase[i]]) * delta
        force[i, 0] -= fn * x[i, 0] / rho
        force[i, 1] -= fn * x[i, 1] / rho


@njit(cache=True)
def wall_elastic_energy(x, radius, phase_modulus, phase, candidates, wall_radius):
    """Elastic energy of the particle-wall contacts [J]."""
    energy = 0.0
    for c in range(candidates.shape[0]):
        i = candidates[c]
        delta = math.sqrt(x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1]) + radius[i] - wall_radius
        if delta > 0.0:
            energy += 0.5 * _platen_stiffness(radius[i], phase_modulus[phase[i]]) * delta * delta
    return energy


@njit(cache=True, error_model="numpy")
def membrane_cells(x, radius, n_theta, z_lo, dz, n_z):
    """The membrane of the triaxial test on a grid of n_theta x n_z cells of the
    lateral surface (angle d_theta = 2 pi / n_theta from -pi, height dz from
    z_lo): for each cell, the particle that the cell's inward ray (from far
    out, towards the axis at the cell centre's angle and height) meets first,
    and the distance from the axis where it meets it. Returns (owner, reach),
    (n_theta n_z,) each, cell a + n_theta b for angle a and height b; owner -1
    where the ray meets no particle. A sphere of radius r at distance rho from
    the axis meets a ray at angle offset delta and height offset h when
    d^2 = (rho sin delta)^2 + h^2 < r^2, at rho cos delta + sqrt(r^2 - d^2)."""
    n_cells = n_theta * n_z
    owner = np.full(n_cells, -1, dtype=np.int64)
    reach = np.full(n_cells, -np.inf)
    d_theta = 2.0 * math.pi / n_theta
    for p in range(x.shape[0]):
        r = radius[p]
        rho = math.sqrt(x[p, 0] * x[p, 0] + x[p, 1] * x[p, 1])
        if not rho > r:  # on the axis: inside the specimen, never the outermost
            continue
        theta = math.atan2(x[p, 1], x[p, 0])
        half = math.asin(r / rho)
        a_lo = int(math.floor((theta - half + math.pi) / d_theta - 0.5))
        a_hi = int(math.ceil((theta + half + math.pi) / d_theta - 0.5))
        b_lo = max(0, int(math.floor((x[p, 2] - r - z_lo) / dz - 0.5)))
        b_hi = min(n_z - 1, int(math.ceil((x[p, 2] + r - z_lo) / dz - 0.5)))
        for a in range(a_lo, a_hi + 1):
            delta = (a + 0.5) * d_theta - math.pi - theta
            s = rho * math.sin(delta)
            c = rho * math.cos(delta)
            if c <= 0.0:
                continue
            aa = a % n_theta
            for b in range(b_lo, b_hi + 1):
                h = z_lo + (b + 0.5) * dz - x[p, 2]
                d2 = s * s + h * h
                if d2 >= r * r:
                    continue
                hit = c + math.sqrt(r * r - d2)
                cell = aa + n_theta * b
                if hit > reach[cell]:
                    reach[cell] = hit
                    owner[cell] = p
    return owner, reach


@njit(cache=True)
def platen_elastic_energy(x, radius, phase_modulus, phase, shear_ratio, candidates, side,
                          z_platen, platen_us):
    """Elastic energy of one platen's contacts [J]."""
    energy = 0.0
    for c in range(candidates.shape[0]):
        i = candidates[c]
        r = radius[i]
        delta = _platen_overlap(x[i, 2], r, side, z_platen)
        if delta <= 0.0:
            continue
        kn = _platen_stiffness(r, phase_modulus[phase[i]])
        energy += 0.5 * kn * (delta * delta
                              + shear_ratio * (platen_us[i, 0] ** 2 + platen_us[i, 1] ** 2))
    return energy


# --------------------------------------------------------------------------
# Motion (MODEL.md section 6)
# --------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _damped(f, v_mid, damping):
    """Local non-viscous damping: F - alpha_d |F| sign(v'), v' the mid-step
    velocity estimate v + a dt / 2 (as in YADE's NewtonIntegrator). Written
    with copysign, which has no branch to mispredict (it takes the sign of a
    zero v' too, where the damping force is then alpha_d |F|; v' is exactly
    zero only at rest with F = 0)."""
    return f - math.copysign(damping * abs(f), v_mid)


@njit(cache=True, inline="always")
def _kick(f0, v0, inv_m, damping, half, dt):
    """One component of the kick: the damped force F_d (`_damped`; undamped on a
    held particle, inv_m = 0) and the new mid-step velocity v0 + dt F_d / m.
    The same for a torque and an angular velocity with 1 / I."""
    f = _damped(f0, v0 + half * f0 * inv_m, damping) if inv_m > 0.0 else f0
    return f, v0 + dt * f * inv_m


@njit(cache=True, parallel=True)
def kick_drift(particles, damping, dt, half_skin, do_kick, do_drift):
    """Leapfrog update of every particle: the kick v += dt F_d / m,
    w += dt T_d / I (with the damped force F_d written back into ``force`` and
    ``torque``: it is what the velocity really felt), then the drift x += dt v,
    theta += dt w. The kick adds to ``damping_work[p]`` the energy the damping
    took out of particle p, (F - F_d) . (v_old + v_new) / 2 dt and the same
    for the rotation: exactly the drop it caused in the mid-step kinetic
    energy. A particle with inv_mass and inv_inertia 0 is held (a grip of the
    tension test): it keeps its velocity, feels no damping, ``force`` keeps
    the undamped force on it (its reaction), and ``damping_work[p]`` takes
    F . v dt, the work the specimen does on the grip (minus the grip's work on
    the specimen; `Simulation` counts it as such). Returns how many particles are,
    after the drift, more than half the Verlet skin away from where the
    neighbour list was built."""
    x, theta, v, w = particles.x, particles.theta, particles.v, particles.w
    force, torque, x_ref = particles.force, particles.torque, particles.x_ref
    inv_mass, inv_inertia = particles.inv_mass, particles.inv_inertia
    damping_work = particles.damping_work
    half = 0.5 * dt
    limit = half_skin * half_skin
    n_moved = 0
    for p in prange(x.shape[0]):
        if do_kick:
            im = inv_mass[p]
            ii = inv_inertia[p]
            lost = 0.0
            grip = 2.0 if im == 0.0 else 0.0  # a held particle: count its reaction's work
            for k in range(3):
                f0 = force[p, k]
                v0 = v[p, k]
                f, v1 = _kick(f0, v0, im, damping, half, dt)
                force[p, k] = f
                v[p, k] = v1
                t0 = torque[p, k]
                w0 = w[p, k]
                t, w1 = _kick(t0, w0, ii, damping, half, dt)
                torque[p, k] = t
                w[p, k] = w1
                lost += (f0 - f) * (v0 + v1) + (t0 - t) * (w0 + w1) + grip * (
                    f0 * v0 + t0 * w0)
            damping_work[p] += half * lost
        if do_drift:
            d2 = 0.0
            for k in range(3):
                x[p, k] += dt * v[p, k]
                theta[p, k] += dt * w[p, k]
                d = x[p, k] - x_ref[p, k]
                d2 += d * d
            if not d2 <= limit:  # a NaN position asks for a rebuild too, which stops it
                n_moved += 1
    return n_moved


@njit(cache=True)
def kinetic_energy(v, w, force, torque, inv_mass, inv_inertia, dt):
    """Kinetic energy [J] at the synchronous time t_n, from the mid-step
    velocities v_{n+1/2} and the damped forces of step n:
    v_n = v_{n+1/2} - dt F_n / (2 m)."""
    energy = 0.0
    half = 0.5 * dt
    for p in range(v.shape[0]):
        if inv_mass[p] == 0.0:
            continue  # held: part of the grip, not of the specimen
        m = 1.0 / inv_mass[p]
        inertia = 1.0 / inv_inertia[p]
        for k in range(3):
            vn = v[p, k] - half * force[p, k] * inv_mass[p]
            wn = w[p, k] - half * torque[p, k] * inv_inertia[p]
            energy += 0.5 * (m * vn * vn + inertia * wn * wn)
    return energy


@njit(cache=True, error_model="numpy")
def _contact_force_magnitude(i, j, pstate, radius, phase, phase_modulus, shear_ratio,
                             sx, sy, sz):
    """|F| of the contact of spheres i and j at the positions of the last force
    evaluation (``pstate``), from its tangential spring (sx, sy, sz) as the last
    step left it: sqrt((k_n delta)^2 + (k_t |s|)^2); 0 where they do not touch."""
    ri = radius[i]
    rj = radius[j]
    dx = pstate[j, PS_X] - pstate[i, PS_X]
    dy = pstate[j, PS_X + 1] - pstate[i, PS_X + 1]
    dz = pstate[j, PS_X + 2] - pstate[i, PS_X + 2]
    d2 = dx * dx + dy * dy + dz * dz
    reach = ri + rj
    if d2 >= reach * reach:
        return 0.0
    kn = _contact_stiffness(ri, rj, phase_modulus[phase[i]], phase_modulus[phase[j]])
    fn = kn * (reach - math.sqrt(d2))
    ft = shear_ratio * kn * math.sqrt(sx * sx + sy * sy + sz * sz)
    return math.sqrt(fn * fn + ft * ft)


@njit(cache=True, error_model="numpy")
def interaction_force_sum(particles, bonds, pairs, law):
    """The sum of |F| over the interactions that carry a force, and their
    number, at the state of the last force evaluation (the denominator of the
    unbalanced-force ratio, `Simulation.unbalanced_force_ratio`): every intact
    bond (the bond law's force, its moments left out), and every touching
    contact, of a broken bond or of a candidate pair (`_contact_force_magnitude`).
    Reads the state and changes nothing; serial, so the sum is taken in one
    fixed order."""
    pstate, radius, phase = particles.pstate, particles.radius, particles.phase
    bond_i, bond_j, geom_rows, state = bonds.i, bonds.j, bonds.geom, bonds.state
    bond_geom = geom_rows.T
    tin = np.empty(N_IN * BLOCK)
    tout = np.empty(N_OUT * BLOCK)
    total = 0.0
    count = 0
    nb = bond_i.shape[0]
    for start in range(0, nb, BLOCK):
        n = min(BLOCK, nb - start)
        _gather_bond_block(start, n, pstate, bond_i, bond_j, tin)
        _bond_law_block(start, n, geom_rows, bonds.family, state, bonds.kappa,
                        bonds.strength, law.family_params, law.rotational_factor, tin, tout)
        for k in range(n):
            b = start + k
            if state[b] != BOND_INTACT:  # a contact now, its history in d_ij(0)
                f = _contact_force_magnitude(
                    bond_i[b], bond_j[b], pstate, radius, phase, law.phase_modulus,
                    law.contact_shear_ratio, bond_geom[b, GEOM_D0], bond_geom[b, GEOM_D0 + 1],
                    bond_geom[b, GEOM_D0 + 2])
                if f > 0.0:
                    total += f
                    count += 1
            elif tout[OUT_CODE * BLOCK + k] == 0.0:
                fx = tout[(OUT_FJ + 0) * BLOCK + k]
                fy = tout[(OUT_FJ + 1) * BLOCK + k]
                fz = tout[(OUT_FJ + 2) * BLOCK + k]
                total += math.sqrt(fx * fx + fy * fy + fz * fz)
                count += 1
    for q in range(pairs.i.shape[0]):
        f = _contact_force_magnitude(pairs.i[q], pairs.j[q], pstate, radius, phase,
                                     law.phase_modulus, law.contact_shear_ratio,
                                     pairs.us[q, 0], pairs.us[q, 1], pairs.us[q, 2])
        if f > 0.0:
            total += f
            count += 1
    return total, count


@njit(cache=True)
def collect_breaks(particles, bonds, step, log, n_logged):
    """Move the bonds that broke in this step into the break log (serial, in bond
    order), with the position of their contact point. Returns the new log
    length; stops early when the log is full, leaving the rest marked as just
    broken for the next call."""
    x, radius = particles.x, particles.radius
    bond_i, bond_j, bond_state = bonds.i, bonds.j, bonds.state
    log_step, log_bond, log_position = log.step, log.bond, log.position
    cap = log_step.shape[0]
    for b in range(bond_i.shape[0]):
        s = bond_state[b]
        if s >= 0:
            continue
        if n_logged >= cap:
            return n_logged
        i = bond_i[b]
        j = bond_j[b]
        rho_i = radius[i] / (radius[i] + radius[j])
        for k in range(3):
            log_position[n_logged, k] = x[i, k] + rho_i * (x[j, k] - x[i, k])
        log_step[n_logged] = step
        log_bond[n_logged] = b
        bond_state[b] = -s
        n_logged += 1
    return n_logged


@njit(cache=True)
def _any_just_broken(bond_state):
    for b in range(bond_state.shape[0]):
        if bond_state[b] < 0:
            return True
    return False


@njit(cache=True)
def all_forces(particles, bonds, pairs, chunks, platens, law, dt):
    """Forces and torques of every interaction at the current positions, and the
    platen reactions into ``platens.slots``; the energy dissipated by the
    interactions in ``chunks.dissipation`` and slots[PLATEN_FRICTION_WORK].
    Returns the number of bonds broken."""
    x, v, w = particles.x, particles.v, particles.w
    radius, phase = particles.radius, particles.phase
    force, torque = particles.force, particles.torque
    phase_modulus, shear_ratio, end_friction = (law.phase_modulus, law.contact_shear_ratio,
                                                law.end_friction)
    platen = platens.slots
    n_broken = interaction_forces(particles, bonds, pairs, chunks, law, dt)
    bottom, slip_bottom = platen_forces(
        x, v, w, radius, phase_modulus, phase, shear_ratio, end_friction, dt,
        platens.bottom, 1, platen[PLATEN_Z_BOTTOM], platens.us, force, torque)
    top, slip_top = platen_forces(
        x, v, w, radius, phase_modulus, phase, shear_ratio, end_friction, dt,
        platens.top, -1, platen[PLATEN_Z_TOP], platens.us, force, torque)
    platen[PLATEN_FORCE_BOTTOM] = bottom
    platen[PLATEN_FORCE_TOP] = top
    platen[PLATEN_FRICTION_WORK] += slip_bottom + slip_top
    wall_forces(x, radius, phase_modulus, phase, platens.wall, platen[PLATEN_WALL_RADIUS],
                force)
    membrane, membrane_force = platens.membrane, platens.membrane_force
    for c in range(membrane.shape[0]):
        p = membrane[c]
        for k in range(3):
            force[p, k] += membrane_force[c, k]
    return n_broken


@njit(cache=True)
def run_chunk(n_steps, step0, drifted, dt, damping, half_skin, platen_velocity,
              particles, bonds, pairs, chunks, platens, law, log, n_logged):
    """Advance the state by up to ``n_steps`` leapfrog steps.

    Between steps the state is (x_n, v_{n+1/2}, F_n): positions, mid-step
    velocities and the damped forces that produced them. One step: drift
    x_{n+1} = x_n + dt v_{n+1/2} (the platens move with it), forces at x_{n+1},
    kick v_{n+3/2} = v_{n+1/2} + dt F_{n+1} / m. Inside a chunk the kick of one
    step and the drift of the next run as one pass over the particles.

    Returns (steps done, code, log length). When a drift has moved a particle or
    a platen more than half the skin since the neighbour list was built, the
    chunk returns CHUNK_NEEDS_REBUILD with that step's drift done; the caller
    rebuilds the list and calls again with ``drifted=True`` to finish the step.
    After a step whose breaks overflowed the log it returns CHUNK_LOG_FULL."""
    platen = platens.slots
    dz = platen_velocity * dt
    n_moved = 0
    if not drifted:
        n_moved = kick_drift(particles, damping, dt, half_skin, False, True)
        platen[PLATEN_Z_BOTTOM] += dz
        platen[PLATEN_Z_TOP] -= dz
    for s in range(n_steps):
        if (n_moved > 0
                or abs(platen[PLATEN_Z_BOTTOM] - platen[PLATEN_Z_BOTTOM_AT_BUILD]) > half_skin
                or abs(platen[PLATEN_Z_TOP] - platen[PLATEN_Z_TOP_AT_BUILD]) > half_skin):
            return s, CHUNK_NEEDS_REBUILD, n_logged
        step = step0 + s + 1
        reaction = platen[PLATEN_FORCE_BOTTOM] + platen[PLATEN_FORCE_TOP]
        n_broken = all_forces(particles, bonds, pairs, chunks, platens, law, dt)
        # the platens advance into the specimen against their reactions; the
        # trapezoidal rule (reactions before and after the drift) makes the work
        # of a linear platen contact equal its change of energy, step by step
        platen[PLATEN_WORK] += 0.5 * (reaction + platen[PLATEN_FORCE_BOTTOM]
                                      + platen[PLATEN_FORCE_TOP]) * dz
        log_full = False
        if n_broken > 0:
            n_logged = collect_breaks(particles, bonds, step, log, n_logged)
            log_full = n_logged >= log.step.shape[0] and _any_just_broken(bonds.state)
        last = s == n_steps - 1 or log_full
        n_moved = kick_drift(particles, damping, dt, half_skin, True, not last)
        if log_full:
            return s + 1, CHUNK_LOG_FULL, n_logged
        if not last:
            platen[PLATEN_Z_BOTTOM] += dz
            platen[PLATEN_Z_TOP] -= dz
    return n_steps, CHUNK_DONE, n_logged


# --------------------------------------------------------------------------
# The packing DEM's step: frictionless contacts only (no bonds, no friction
# with the particles, the platens or the wall). Every force is then along a
# contact normal, so the rotations never act on the positions: these kernels
# skip them and give the positions, velocities and forces of `run_chunk`
# bit for bit (the same operations in the same order; a candidate out of
# contact, which adds exact zeros there, is skipped here).
# --------------------------------------------------------------------------
NormalSlots = namedtuple("NormalSlots", [
    "pair_slot",       # (P,) slot of each pair's j in its chunk's sums
    "owner_slot",      # (N,) slot of each particle's own sums in its chunk (-1: none)
    "chunk_slots",     # (C + 1,) chunk c's slots are chunk_slots[c]:chunk_slots[c + 1]
    "particle_start",  # (N + 1,) the slots of particle p are particle_slots[start[p]:start[p + 1]]
    "particle_slots",  # (S,) slot numbers, each particle's in chunk order
    "buffer",          # (S, 3) the sums of force [N]
    "stiffness",       # (P,) k_n of each pair (`_contact_stiffness`), as the list was made
    "reach",           # (P,) r_i + r_j of each pair
])

# pairs a chunk of `normal_forces` takes at a time: their distances and forces in
# one pass the compiler vectorizes, their sums in a second
NORMAL_BLOCK = 64


@njit(cache=True, error_model="numpy")
def normal_pair_constants(pair_i, pair_j, radius, phase, phase_modulus):
    """(k_n, r_i + r_j) of each pair of the list, computed as `_contact_law` and
    the full step compute them: they only change with the radii, which
    `Simulation.scale_radii` changes and then rebuilds the list (the packing
    generator's one direct write of the radii is followed by it at once)."""
    m = pair_i.shape[0]
    stiffness = np.empty(m)
    reach = np.empty(m)
    for q in range(m):
        i = pair_i[q]
        j = pair_j[q]
        stiffness[q] = _contact_stiffness(radius[i], radius[j], phase_modulus[phase[i]],
                                          phase_modulus[phase[j]])
        reach[q] = radius[i] + radius[j]
    return stiffness, reach


@njit(cache=True)
def normal_slots(pair_i, pair_j, pair_start, chunk_first, n):
    """The slots of `normal_forces`: one per particle that chunk c's pairs
    touch (as i or as j), numbered chunk by chunk. In `interaction_forces`
    chunk c's buffer has a row for every particle up to its largest j; rows no
    pair touches only ever hold zeros, which the sums over chunks add exactly,
    so one slot per touched row gives the same sums in the same order; in a
    packing whose particles lie in random order those rows were nearly all of
    them, in every chunk. Returns (pair_slot, owner_slot, chunk_slots,
    particle_start, particle_slots)."""
    n_chunks = chunk_first.shape[0] - 1
    mark = np.full(n, -1, dtype=np.int64)
    slot_of = np.empty(n, dtype=np.int64)
    pair_slot = np.empty(pair_j.shape[0], dtype=np.int64)
    owner_slot = np.full(n, -1, dtype=np.int64)
    chunk_slots = np.zeros(n_chunks + 1, dtype=np.int64)
    particle_of = np.empty(2 * pair_j.shape[0] + 1, dtype=np.int64)
    m = 0
    for c in range(n_chunks):
        for q in range(pair_start[chunk_first[c]], pair_start[chunk_first[c + 1]]):
            i = pair_i[q]
            j = pair_j[q]
            if mark[j] != c:
                mark[j] = c
                slot_of[j] = m
                particle_of[m] = j
                m += 1
            pair_slot[q] = slot_of[j]
            if mark[i] != c:
                mark[i] = c
                slot_of[i] = m
                particle_of[m] = i
                m += 1
            owner_slot[i] = slot_of[i]
        chunk_slots[c + 1] = m
    counts = np.zeros(n + 1, dtype=np.int64)
    for t in range(m):
        counts[particle_of[t] + 1] += 1
    particle_start = np.cumsum(counts)
    fill = particle_start[:-1].copy()
    particle_slots = np.empty(m, dtype=np.int64)
    for t in range(m):  # slots ascend chunk by chunk: each particle's in chunk order
        p = particle_of[t]
        particle_slots[fill[p]] = t
        fill[p] += 1
    return pair_slot, owner_slot, chunk_slots, particle_start, particle_slots


@njit(cache=True, error_model="numpy")
def _chunk_normal_forces(c, x, pairs, chunk_first, slots):
    """Chunk c's contact forces into its slots, summed as `_chunk_forces` sums
    them (the owner's in registers, added once; those on j one by one), with
    k_t = 0: the same numbers bit for bit, by blocks of NORMAL_BLOCK pairs, each
    in two passes (the forces, then the sums). The force of a pair in reach is
    k_n (r_i + r_j - d) d_ij / d, in the operations of `_contact_law`'s normal
    force, from the pair's k_n and r_i + r_j (`normal_pair_constants`). A pair
    out of reach (the same test) gets the force 0 instead of being skipped, with
    no branch: its +-0 components leave every sum as it is (a sum that starts at
    +0 never becomes -0, and x + 0 = x for every other x), and where the owner
    changes at such a pair, what is added in between is those zeros alone. Its
    distance is > 0 (d^2 >= (r_i + r_j)^2), so no 0 / 0 enters."""
    pair_i, pair_j, pair_start = pairs.i, pairs.j, pairs.start
    pair_slot, owner_slot, buf = slots.pair_slot, slots.owner_slot, slots.buffer
    stiffness, reach = slots.stiffness, slots.reach
    for s in range(slots.chunk_slots[c], slots.chunk_slots[c + 1]):
        buf[s, 0] = 0.0
        buf[s, 1] = 0.0
        buf[s, 2] = 0.0
    tx = np.empty(NORMAL_BLOCK)
    ty = np.empty(NORMAL_BLOCK)
    tz = np.empty(NORMAL_BLOCK)
    owner = -1
    fx = fy = fz = 0.0
    q0 = pair_start[chunk_first[c]]
    q1 = pair_start[chunk_first[c + 1]]
    for b0 in range(q0, q1, NORMAL_BLOCK):
        n = min(NORMAL_BLOCK, q1 - b0)
        for k in range(n):
            i = pair_i[b0 + k]
            j = pair_j[b0 + k]
            tx[k] = x[j, 0] - x[i, 0]
            ty[k] = x[j, 1] - x[i, 1]
            tz[k] = x[j, 2] - x[i, 2]
        kn = stiffness[b0:b0 + n]
        rr = reach[b0:b0 + n]
        for k in range(n):
            dx = tx[k]
            dy = ty[k]
            dz = tz[k]
            d2 = dx * dx + dy * dy + dz * dz
            dist = math.sqrt(d2)
            inv = 1.0 / dist
            fn = kn[k] * (rr[k] - dist) if d2 < rr[k] * rr[k] else 0.0
            tx[k] = fn * (dx * inv)
            ty[k] = fn * (dy * inv)
            tz[k] = fn * (dz * inv)
        for k in range(n):
            i = pair_i[b0 + k]
            if i != owner:
                if owner >= 0:
                    s = owner_slot[owner]
                    buf[s, 0] += fx
                    buf[s, 1] += fy
                    buf[s, 2] += fz
                owner = i
                fx = fy = fz = 0.0
            fx -= tx[k]
            fy -= ty[k]
            fz -= tz[k]
            s = pair_slot[b0 + k]
            buf[s, 0] += tx[k]
            buf[s, 1] += ty[k]
            buf[s, 2] += tz[k]
    if owner >= 0:
        s = owner_slot[owner]
        buf[s, 0] += fx
        buf[s, 1] += fy
        buf[s, 2] += fz


@njit(cache=True, parallel=True, error_model="numpy")
def normal_forces(particles, pairs, chunk_first, slots, platens, law):
    """The forces of `all_forces` on a frictionless, unbonded scene into
    ``particles.force`` (torques untouched): contacts (per chunk of
    ``chunk_first``, summed over the chunks in the order of
    `interaction_forces`, `normal_slots`), then the platens, then the wall."""
    x, radius, phase, force = particles.x, particles.radius, particles.phase, particles.force
    n_chunks = chunk_first.shape[0] - 1
    for c in prange(n_chunks):
        _chunk_normal_forces(c, x, pairs, chunk_first, slots)
    start, particle_slots, buf = slots.particle_start, slots.particle_slots, slots.buffer
    for p in prange(x.shape[0]):
        fx = fy = fz = 0.0
        for e in range(start[p], start[p + 1]):
            s = particle_slots[e]
            fx += buf[s, 0]
            fy += buf[s, 1]
            fz += buf[s, 2]
        force[p, 0] = fx
        force[p, 1] = fy
        force[p, 2] = fz
    platen = platens.slots
    v, w, torque = particles.v, particles.w, particles.torque
    platen[PLATEN_FORCE_BOTTOM] = platen_forces(
        x, v, w, radius, law.phase_modulus, phase, 0.0, 0.0, 0.0, platens.bottom, 1,
        platen[PLATEN_Z_BOTTOM], platens.us, force, torque)[0]
    platen[PLATEN_FORCE_TOP] = platen_forces(
        x, v, w, radius, law.phase_modulus, phase, 0.0, 0.0, 0.0, platens.top, -1,
        platen[PLATEN_Z_TOP], platens.us, force, torque)[0]
    wall_forces(x, radius, law.phase_modulus, phase, platens.wall, platen[PLATEN_WALL_RADIUS],
                force)


@njit(cache=True, parallel=True)
def kick_drift_translation(particles, damping, dt, half_skin, do_kick, do_drift):
    """`kick_drift` of the velocities and positions only (no particle held):
    the same damped kick and drift, the damping's work on the translation
    alone into ``damping_work``. Returns how many particles are more than half
    the skin from where the neighbour list was built."""
    x, v, force, x_ref = particles.x, particles.v, particles.force, particles.x_ref
    inv_mass, damping_work = particles.inv_mass, particles.damping_work
    half = 0.5 * dt
    limit = half_skin * half_skin
    n_moved = 0
    for p in prange(x.shape[0]):
        if do_kick:
            im = inv_mass[p]
            lost = 0.0
            for k in range(3):
                f0 = force[p, k]
                v0 = v[p, k]
                f, v1 = _kick(f0, v0, im, damping, half, dt)
                force[p, k] = f
                v[p, k] = v1
                lost += (f0 - f) * (v0 + v1)
            damping_work[p] += half * lost
        if do_drift:
            d2 = 0.0
            for k in range(3):
                x[p, k] += dt * v[p, k]
                d = x[p, k] - x_ref[p, k]
                d2 += d * d
            if not d2 <= limit:
                n_moved += 1
    return n_moved


@njit(cache=True)
def run_chunk_normal(n_steps, drifted, dt, damping, half_skin, platen_velocity, particles,
                     pairs, chunk_first, slots, platens, law):
    """`run_chunk` on a frictionless, unbonded scene (`normal_forces`,
    `kick_drift_translation`): returns (steps done, CHUNK_DONE or
    CHUNK_NEEDS_REBUILD), with the same rebuild protocol."""
    platen = platens.slots
    dz = platen_velocity * dt
    n_moved = 0
    if not drifted:
        n_moved = kick_drift_translation(particles, damping, dt, half_skin, False, True)
        platen[PLATEN_Z_BOTTOM] += dz
        platen[PLATEN_Z_TOP] -= dz
    for s in range(n_steps):
        if (n_moved > 0
                or abs(platen[PLATEN_Z_BOTTOM] - platen[PLATEN_Z_BOTTOM_AT_BUILD]) > half_skin
                or abs(platen[PLATEN_Z_TOP] - platen[PLATEN_Z_TOP_AT_BUILD]) > half_skin):
            return s, CHUNK_NEEDS_REBUILD
        reaction = platen[PLATEN_FORCE_BOTTOM] + platen[PLATEN_FORCE_TOP]
        normal_forces(particles, pairs, chunk_first, slots, platens, law)
        platen[PLATEN_WORK] += 0.5 * (reaction + platen[PLATEN_FORCE_BOTTOM]
                                      + platen[PLATEN_FORCE_TOP]) * dz
        last = s == n_steps - 1
        n_moved = kick_drift_translation(particles, damping, dt, half_skin, True, not last)
        if not last:
            platen[PLATEN_Z_BOTTOM] += dz
            platen[PLATEN_Z_TOP] -= dz
    return n_steps, CHUNK_DONE


# --------------------------------------------------------------------------
# FIRE, the packing generator's minimiser (generator version 2): the Fast
# Inertial Relaxation Engine of Bitzek et al., Phys. Rev. Lett. 97, 170201
# (2006), in the form of Guenole et al., Comput. Mater. Sci. 175, 109584
# (2020) (semi-implicit Euler, half a step back on an uphill move), on the
# forces of `normal_forces`. Its state is FIRE_* slots of one float array.
# --------------------------------------------------------------------------
FIRE_DT = 0         # the current step [s]
FIRE_ALPHA = 1      # the mixing of the velocities towards the force
FIRE_N_POSITIVE = 2  # downhill steps in a row
FIRE_N_DELAY = 5          # downhill steps before the step may grow
FIRE_DT_GROW = 1.1
FIRE_DT_SHRINK = 0.5
FIRE_ALPHA_START = 0.1
FIRE_ALPHA_SHRINK = 0.99


@njit(cache=True)
def fire_update(state, power, dt_max, dt_min):
    """FIRE's step and mixing after a step whose power F.v is ``power``:
    downhill (power > 0) for more than FIRE_N_DELAY steps in a row, the step
    grows by FIRE_DT_GROW up to dt_max and the mixing shrinks by
    FIRE_ALPHA_SHRINK; uphill, the step shrinks by FIRE_DT_SHRINK down to
    dt_min and the mixing restarts. Returns True on an uphill step (the
    caller then takes half a step back and stops the particles)."""
    if power > 0.0:
        state[FIRE_N_POSITIVE] += 1.0
        if state[FIRE_N_POSITIVE] > FIRE_N_DELAY:
            state[FIRE_DT] = min(state[FIRE_DT] * FIRE_DT_GROW, dt_max)
            state[FIRE_ALPHA] *= FIRE_ALPHA_SHRINK
        return False
    state[FIRE_N_POSITIVE] = 0.0
    state[FIRE_DT] = max(state[FIRE_DT] * FIRE_DT_SHRINK, dt_min)
    state[FIRE_ALPHA] = FIRE_ALPHA_START
    return True


@njit(cache=True)
def run_chunk_fire(n_steps, dt_max, dt_min, half_skin, particles, pairs, chunk_first, slots,
                   platens, law, state):
    """Up to n_steps FIRE steps on a frictionless, unbonded scene whose
    platens stand still. A step: the forces F at x (`normal_forces`); the
    power P = F.v; `fire_update` (uphill: x -= dt v / 2 with the new dt, v = 0);
    v += dt F / m; v = (1 - alpha) v + alpha |v| F / |F| (norms over the whole
    scene); x += dt v. The sums run over the particles in order, one thread,
    so a step is the same whatever the threads of the force sums. Returns
    (steps done, CHUNK_DONE or CHUNK_NEEDS_REBUILD): a step that moves a
    particle more than half the skin from where the list was built ends the
    call, the list is to be rebuilt before the next (which starts with the
    forces, so no step needs anything of the old list)."""
    x, v, force, x_ref, inv_mass = (particles.x, particles.v, particles.force,
                                    particles.x_ref, particles.inv_mass)
    n = x.shape[0]
    limit = half_skin * half_skin
    for s in range(n_steps):
        normal_forces(particles, pairs, chunk_first, slots, platens, law)
        power = 0.0
        for p in range(n):
            power += force[p, 0] * v[p, 0] + force[p, 1] * v[p, 1] + force[p, 2] * v[p, 2]
        uphill = fire_update(state, power, dt_max, dt_min)
        dt = state[FIRE_DT]
        if uphill:
            for p in range(n):
                for k in range(3):
                    x[p, k] -= 0.5 * dt * v[p, k]
                    v[p, k] = 0.0
        vv = 0.0
        ff = 0.0
        for p in range(n):
            im = inv_mass[p]
            for k in range(3):
                f = force[p, k]
                v[p, k] += dt * f * im
                vv += v[p, k] * v[p, k]
                ff += f * f
        alpha = state[FIRE_ALPHA]
        mix = alpha * math.sqrt(vv / ff) if ff > 0.0 else 0.0
        keep = 1.0 - alpha if ff > 0.0 else 1.0
        n_moved = 0
        for p in range(n):
            d2 = 0.0
            for k in range(3):
                v[p, k] = keep * v[p, k] + mix * force[p, k]
                x[p, k] += dt * v[p, k]
                d = x[p, k] - x_ref[p, k]
                d2 += d * d
            if not d2 <= limit:
                n_moved += 1
        if n_moved > 0:
            return s + 1, CHUNK_NEEDS_REBUILD
    return n_steps, CHUNK_DONE


# --------------------------------------------------------------------------
# Timing probe of the step's kernels (scripts/roofline.py)
# --------------------------------------------------------------------------
PROBE_INTERACTIONS = 0  # interaction_forces: bonds, contacts, the chunk sums
PROBE_PLATENS = 1  # platen_forces of both platens
PROBE_KICK_DRIFT = 2  # kick_drift, kick and drift
PROBE_BOND_GATHER = 3  # _gather_bond_block over every live bond
PROBE_BOND_LAW = 4  # _gather_bond_block and _bond_law_block over every live bond


@njit(cache=True)
def roofline_probe(part, n_repeats, particles, bonds, pairs, chunks, platens, law, dt,
                   damping):
    """Run one part of the step (PROBE_*) ``n_repeats`` times on the given
    state, so that its time can be taken without the cost of a call from
    Python. It changes the state as the parts do (the histories advance, the
    kick-drift moves the particles): for timing only. Returns a number computed
    from the results, so that none of the work can be left out."""
    check = 0.0
    tin = np.zeros(N_IN * BLOCK)
    tout = np.zeros(N_OUT * BLOCK)
    n_bonds = bonds.i.shape[0]
    x, v, w, radius, phase = (particles.x, particles.v, particles.w, particles.radius,
                              particles.phase)
    platen = platens.slots
    for _ in range(n_repeats):
        if part == PROBE_INTERACTIONS:
            check += interaction_forces(particles, bonds, pairs, chunks, law, dt)
            check += particles.force[0, 0]
        elif part == PROBE_PLATENS:
            r0, s0 = platen_forces(x, v, w, radius, law.phase_modulus, phase,
                                   law.contact_shear_ratio, law.end_friction, dt, platens.bottom,
                                   1, platen[PLATEN_Z_BOTTOM], platens.us, particles.force,
                                   particles.torque)
            r1, s1 = platen_forces(x, v, w, radius, law.phase_modulus, phase,
                                   law.contact_shear_ratio, law.end_friction, dt, platens.top,
                                   -1, platen[PLATEN_Z_TOP], platens.us, particles.force,
                                   particles.torque)
            check += r0 + r1 + s0 + s1
        elif part == PROBE_KICK_DRIFT:
            check += kick_drift(particles, damping, dt, math.inf, True, True)
        else:
            for start in range(0, n_bonds, BLOCK):
                n = min(BLOCK, n_bonds - start)
                _gather_bond_block(start, n, particles.pstate, bonds.i, bonds.j, tin)
                if part == PROBE_BOND_LAW:
                    _bond_law_block(start, n, bonds.geom, bonds.family, bonds.state,
                                    bonds.kappa, bonds.strength, law.family_params,
                                    law.rotational_factor, tin, tout)
                    check += tout[(OUT_FJ + 2) * BLOCK]
                else:
                    check += tin[IN_DX * BLOCK]
    return check


# --------------------------------------------------------------------------
# Neighbour search: cell lists (MODEL.md section 4)
# --------------------------------------------------------------------------
@njit(cache=True)
def _cell_index(coordinate, lo, size, dim):
    """Cell of a coordinate, clamped into the grid (callers reject non-finite
    positions first; the clamp keeps every index in bounds regardless)."""
    c = (coordinate - lo) / size
    if not c >= 0.0:
        return 0
    if c >= dim - 1:
        return dim - 1
    return int(c)


@njit(cache=True)
def _cell_grid(x, cell_size, max_cells):
    """Bin particles into a regular grid of cubic cells of at least ``cell_size``.

    Returns (origin, cell size, dims, cell_start, cell_particles) with the
    particles of cell c in ``cell_particles[cell_start[c]:cell_start[c + 1]]``."""
    n = x.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = x[:, k].min()
        hi[k] = x[:, k].max()
    size = cell_size
    dims = np.empty(3, dtype=np.int64)
    while True:
        total = 1
        for k in range(3):
            dims[k] = max(1, int((hi[k] - lo[k]) / size) + 1)
            total *= dims[k]
        if total <= max_cells:
            break
        size *= 1.25
    cell_of = np.empty(n, dtype=np.int64)
    counts = np.zeros(total + 1, dtype=np.int64)
    for p in range(n):
        cx = _cell_index(x[p, 0], lo[0], size, dims[0])
        cy = _cell_index(x[p, 1], lo[1], size, dims[1])
        cz = _cell_index(x[p, 2], lo[2], size, dims[2])
        c = (cz * dims[1] + cy) * dims[0] + cx
        cell_of[p] = c
        counts[c + 1] += 1
    cell_start = np.cumsum(counts)
    fill = cell_start[:-1].copy()
    cell_particles = np.empty(n, dtype=np.int64)
    for p in range(n):
        c = cell_of[p]
        cell_particles[fill[c]] = p
        fill[c] += 1
    return lo, size, dims, cell_start, cell_particles


@njit(cache=True)
def _scan_smaller(k, xs, ids, scale, skin, lo, size, dims, cell_start, out_i, out_j, n_out,
                  write):
    """Visit the particles q within scale (r_p + r_q) + skin of the particle p
    in slot k of the cell-ordered copy ``xs`` (rows x, y, z, r; ``ids`` their
    indices) that are smaller than p ((r_q, q) < (r_p, p)): each pair is found
    once, by its larger particle, which need look no further than
    scale 2 r_p + skin. Count them, and store each as (min(p, q), max(p, q)) in
    ``out_i``/``out_j`` from ``n_out`` if ``write``. The test is that of the
    pair (i, j), i < j, exactly: swapping i and j only changes the signs of the
    differences, not their squares, nor r_i + r_j."""
    p = ids[k]
    rp = xs[k, 3]
    # (a hair wider than the largest cut, so that no rounding loses a pair)
    reach = (scale * 2.0 * rp + skin) * (1.0 + 1e-9)
    c0x = _cell_index(xs[k, 0] - reach, lo[0], size, dims[0])
    c1x = _cell_index(xs[k, 0] + reach, lo[0], size, dims[0])
    c0y = _cell_index(xs[k, 1] - reach, lo[1], size, dims[1])
    c1y = _cell_index(xs[k, 1] + reach, lo[1], size, dims[1])
    c0z = _cell_index(xs[k, 2] - reach, lo[2], size, dims[2])
    c1z = _cell_index(xs[k, 2] + reach, lo[2], size, dims[2])
    count = 0
    for iz in range(c0z, c1z + 1):
        for iy in range(c0y, c1y + 1):
            row = (iz * dims[1] + iy) * dims[0]
            # the cells of a row of x are contiguous in the cell order
            for e in range(cell_start[row + c0x], cell_start[row + c1x + 1]):
                rq = xs[e, 3]
                q = ids[e]
                if not (rq < rp or (rq == rp and q < p)):
                    continue
                dx = xs[e, 0] - xs[k, 0]
                dy = xs[e, 1] - xs[k, 1]
                dz = xs[e, 2] - xs[k, 2]
                cut = scale * (rp + rq) + skin
                if dx * dx + dy * dy + dz * dz > cut * cut:
                    continue
                if write:
                    out_i[n_out + count] = min(p, q)
                    out_j[n_out + count] = max(p, q)
                count += 1
    return count


@njit(cache=True)
def _bonded(i, j, bond_start, bond_j):
    for b in range(bond_start[i], bond_start[i + 1]):
        if bond_j[b] == j:
            return True
    return False


@njit(cache=True, parallel=True)
def neighbour_pairs(x, radius, scale, skin, bond_start, bond_j):
    """Pairs (i < j) with |x_j - x_i| <= scale (r_i + r_j) + skin that are not
    bonded, grouped by i: returns (pair_start (N+1,), pair_j (P,)) with the
    partners of i in ``pair_j[pair_start[i]:pair_start[i + 1]]``, each group in
    increasing order of j. ``bond_start``/``bond_j`` give the pairs to exclude
    (pass an empty bond list to exclude nothing), each pair under its i.

    The cells are as small as the smallest pair's reach (scale 2 r_min + skin)
    and each pair is looked for by its larger particle only (`_scan_smaller`):
    in a graded packing most particles are small, and a grid sized for the
    largest made each look through hundreds of particles for its ten
    neighbours."""
    n = x.shape[0]
    r_min = radius.min()
    lo, size, dims, cell_start, cell_particles = _cell_grid(
        x, 2.0 * scale * r_min + skin, 4 * n + 64)
    # the particles copied in cell order: a search reads its neighbours in a row
    ids = cell_particles
    xs = np.empty((n, 4))
    for k in prange(n):
        q = ids[k]
        xs[k, 0] = x[q, 0]
        xs[k, 1] = x[q, 1]
        xs[k, 2] = x[q, 2]
        xs[k, 3] = radius[q]
    found = np.zeros(n + 1, dtype=np.int64)
    dummy = np.empty(0, dtype=np.int64)
    for k in prange(n):
        found[k + 1] = _scan_smaller(k, xs, ids, scale, skin, lo, size, dims, cell_start,
                                     dummy, dummy, 0, False)
    found_start = np.cumsum(found)
    m = found_start[n]
    found_i = np.empty(m, dtype=np.int64)
    found_j = np.empty(m, dtype=np.int64)
    for k in prange(n):
        _scan_smaller(k, xs, ids, scale, skin, lo, size, dims, cell_start, found_i, found_j,
                      found_start[k], True)
    counts = np.zeros(n + 1, dtype=np.int64)
    keep = np.empty(m, dtype=np.bool_)
    for e in prange(m):
        keep[e] = not _bonded(found_i[e], found_j[e], bond_start, bond_j)
    for e in range(m):
        if keep[e]:
            counts[found_i[e] + 1] += 1
    pair_start = np.cumsum(counts)
    fill = pair_start[:-1].copy()
    pair_j = np.empty(pair_start[n], dtype=np.int64)
    for e in range(m):
        if keep[e]:
            i = found_i[e]
            pair_j[fill[i]] = found_j[e]
            fill[i] += 1
    # sort each group so the list does not depend on the grid or the search order
    for p in prange(n):
        pair_j[pair_start[p]:pair_start[p + 1]].sort()
    return pair_start, pair_j


@njit(cache=True, parallel=True)
def pairs_within(x, radius, skin, outer_start, outer_j):
    """The pairs of a wider list (``outer_start``/``outer_j``, grouped by i, each
    group in increasing order of j) with |x_j - x_i| <= r_i + r_j + skin, the
    test of `neighbour_pairs` (scale 1) in its operations: (pair_start,
    pair_j) as `neighbour_pairs` gives them, the same list wherever the wider
    one holds every such pair (`Simulation`'s search_skin_ratio)."""
    n = x.shape[0]
    kept = np.empty(outer_j.shape[0], dtype=np.int64)
    counts = np.zeros(n + 1, dtype=np.int64)
    for p in prange(n):
        m = outer_start[p]
        for e in range(outer_start[p], outer_start[p + 1]):
            q = outer_j[e]
            dx = x[q, 0] - x[p, 0]
            dy = x[q, 1] - x[p, 1]
            dz = x[q, 2] - x[p, 2]
            cut = 1.0 * (radius[p] + radius[q]) + skin
            kept[m] = q
            m += not dx * dx + dy * dy + dz * dz > cut * cut
        counts[p + 1] = m - outer_start[p]
    pair_start = np.cumsum(counts)
    pair_j = np.empty(pair_start[n], dtype=np.int64)
    for p in prange(n):
        o = outer_start[p]
        for e in range(pair_start[p], pair_start[p + 1]):
            pair_j[e] = kept[o + e - pair_start[p]]
    return pair_start, pair_j


@njit(cache=True)
def largest_displacement2(x, x_then):
    """max_p |x_p - x_then_p|^2 (NaN if a position is not finite)."""
    most = 0.0
    for p in range(x.shape[0]):
        d2 = 0.0
        for k in range(3):
            d = x[p, k] - x_then[p, k]
            d2 += d * d
        if not d2 <= most:
            if d2 != d2:
                return d2
            most = d2
    return most


@njit(cache=True, inline="always")
def _near_wall(px, py, r, wall_radius, skin):
    """hypot(px, py) + r > wall_radius - skin, the test NumPy's hypot made, with
    the hypot (a slow call) taken only where the squares cannot tell: rho^2
    against (wall_radius - skin - r)^2 decides wherever they differ by more than
    a millionth."""
    lim = wall_radius - skin - r
    if not lim > 0.0:
        return math.hypot(px, py) + r > wall_radius - skin
    q = px * px + py * py
    if q > lim * lim * (1.0 + 1e-6):
        return True
    if q < lim * lim * (1.0 - 1e-6):
        return False
    return math.hypot(px, py) + r > wall_radius - skin


@njit(cache=True)
def boundary_candidates(x, radius, z_bottom, z_top, wall_radius, skin):
    """The particles within ``skin`` of the bottom platen, the top platen and the
    cylindrical wall (radius ``wall_radius`` about the z axis), each in
    increasing order."""
    n = x.shape[0]
    bottom = np.empty(n, dtype=np.int64)
    top = np.empty(n, dtype=np.int64)
    wall = np.empty(n, dtype=np.int64)
    nb = nt = nw = 0
    for p in range(n):
        z = x[p, 2]
        r = radius[p]
        bottom[nb] = p
        nb += z - r < z_bottom + skin
        top[nt] = p
        nt += z + r > z_top - skin
        wall[nw] = p
        nw += _near_wall(x[p, 0], x[p, 1], r, wall_radius, skin)
    return bottom[:nb].copy(), top[:nt].copy(), wall[:nw].copy()


@njit(cache=True)
def escaped(x, lo, hi, parked):
    """The particles not yet parked with a coordinate below ``lo`` or above ``hi``
    (`Simulation._park_escaped`), in increasing order."""
    out = np.empty(x.shape[0], dtype=np.int64)
    m = 0
    for p in range(x.shape[0]):
        if parked[p]:
            continue
        outside = False
        for k in range(3):
            outside |= x[p, k] < lo[k] or x[p, k] > hi[k]
        out[m] = p
        m += outside
    return out[:m].copy()


@njit(cache=True, parallel=True)
def carry_history(new_start, new_j, old_start, old_j, old_us, new_us):
    """Copy the tangential history of every pair that was in the old list into
    its slot of the new list (pairs not found start from zero)."""
    n = new_start.shape[0] - 1
    for p in prange(n):
        for e in range(new_start[p], new_start[p + 1]):
            q = new_j[e]
            for k in range(new_us.shape[1]):
                new_us[e, k] = 0.0
            for o in range(old_start[p], old_start[p + 1]):
                if old_j[o] == q:
                    for k in range(new_us.shape[1]):
                        new_us[e, k] = old_us[o, k]
                    break
