#!/usr/bin/env python
"""Mutation check of the verification tests (issue 19): does the suite catch a
one-term error in each law of MODEL.md sections 3-6?

Each mutation changes one term of the package (a sign, a dropped term, rho_i
and rho_j swapped, a stiffness or strength off by 1-2 %, ...) by exact text
replacement in a fresh copy of dem_size/ (with tests/ and pyproject.toml beside
it), asserting that the old text occurs exactly once (a pattern gone stale after
a refactor is reported as STALE, never silently skipped). The verification tests
then run against the copy (PYTHONPATH and the working directory point at it,
with a Numba cache of its own, so no kernel compiled from the original is
reused); a mutation is killed when they fail. The first run is the unmutated
copy, which must pass, and every run first prints where `dem_size` was
imported from, which must be the copy.

    python scripts/mutation_check.py                 # every mutation, 2 at a time
    python scripts/mutation_check.py --only mm_bond_kn_1pct,contact_mu_max
    python scripts/mutation_check.py --list

To re-target a mutation after the kernels change, edit its `old`/`new` text
(and `file`) in MUTATIONS below. Not part of CI: each mutant recompiles the
kernels (about a minute).
"""

from __future__ import annotations

import argparse
import datetime
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the verification tests each mutant runs (-x: stops at the first failure)
TESTS = [
    "tests/test_laws_bonds.py",
    "tests/test_laws_contacts_motion.py",
    "tests/test_laws_energy.py",
    "tests/test_bond_law.py",
    "tests/test_contacts_platens.py",
    "tests/test_strength_scatter.py",
]

K = "dem_size/core/kernels.py"
S = "dem_size/core/simulation.py"
P = "dem_size/core/params.py"
T = "dem_size/core/timestep.py"
B = "dem_size/core/bonds.py"


@dataclass(frozen=True)
class Mutation:
    name: str
    law: str
    file: str
    old: str
    new: str


MUTATIONS = [
    # bond springs (MODEL.md 3)
    Mutation("bond_kn_1pct", "bond normal spring k_n = E_b A / L0", S,
             "                                 * math.pi * rb ** 2 / l0)",
             "                                 * math.pi * rb ** 2 / l0 * 1.01)"),
    Mutation("bond_ks_2pct", "bond shear spring k_s = alpha k_n", K,
             "gks = gkn * alpha", "gks = gkn * alpha * 1.02"),
    Mutation("bond_kb_2pct", "bond bending spring k_b = E_b I_b / L0", K,
             "gkb = gkn * rb2 * 0.25", "gkb = gkn * rb2 * 0.255"),
    Mutation("bond_kt_2pct", "bond twisting spring k_t = alpha E_b J_b / L0", K,
             "gkt = gks * rb2 * 0.5", "gkt = gks * rb2 * 0.51"),
    Mutation("bond_shear_sign_y", "bond shear force F_j = -(F_n n + F_s)", K,
             "fjy = -(fn * ny + gks * usy)", "fjy = -(fn * ny - gks * usy)"),
    Mutation("bond_moment_on_j_sign", "bond moment on j -(M_b + M_t)", K,
             "tout[(OUT_TJ + 0) * BLOCK + k] = (ajy * fjz - ajz * fjy) - mx",
             "tout[(OUT_TJ + 0) * BLOCK + k] = (ajy * fjz - ajz * fjy) + mx"),
    # contact point and arms (Eq. 2, Eq. 4)
    # the arms of bonds and contacts come from one helper, `_normal_and_arms`
    Mutation("bond_rho_swapped", "contact point rho_i = r_i / (r_i + r_j) (bond arms)", K,
             "rho_i * dx, rho_i * dy, rho_i * dz,\n"
             "            -rho_j * dx, -rho_j * dy, -rho_j * dz)",
             "rho_j * dx, rho_j * dy, rho_j * dz,\n"
             "            -rho_i * dx, -rho_i * dy, -rho_i * dz)"),
    Mutation("bond_rho_from_rj", "contact point rho_i = r_i / (r_i + r_j) (bond geometry)", S,
             "g[:, kernels.GEOM_RHO] = ri / (ri + rj)", "g[:, kernels.GEOM_RHO] = rj / (ri + rj)"),
    Mutation("bond_rotation_cross_order_x", "contact point moves by dtheta_i x d_ci", K,
             "(dx - tin[(IN_GEOM + GEOM_D0) * BLOCK + k]) + (tjy * ajz - tjz * ajy) - (\n"
             "            tiy * aiz - tiz * aiy)",
             "(dx - tin[(IN_GEOM + GEOM_D0) * BLOCK + k]) + (tjy * ajz - tjz * ajy) - (\n"
             "            tiz * aiy - tiy * aiz)"),
    # tension softening (MODEL.md 3)
    Mutation("softening_onset_1pct", "softening onset u0 = (sigma_t / E_b) L0", P,
             "r[kernels.FAM_TENSILE_STRAIN] = self.tensile_strength / self.modulus",
             "r[kernels.FAM_TENSILE_STRAIN] = 1.01 * self.tensile_strength / self.modulus"),
    Mutation("softening_full_damage_2pct", "full damage at (1 + softening_ratio) u0 (mm)", K,
             "s0 = 1.0 + family_params[0, FAM_SOFTENING_RATIO]",
             "s0 = 1.0 + 1.02 * family_params[0, FAM_SOFTENING_RATIO]"),
    Mutation("softening_reversible", "damage never decreases (kappa kept)", K,
             "kappa = max(bond_kappa[b], un", "kappa = max(0.0 * bond_kappa[b], un"),
    Mutation("damage_spares_bending", "(1 - D) scales k_b", K,
             "gkb = gkn * rb2 * 0.25", "gkb = kn * rb2 * 0.25"),
    # strength (MODEL.md 3)
    Mutation("sigma_without_bending", "sigma = F_n / A + beta |M_b| Rb / I_b", K,
             "un + beta_rb * math.sqrt(tbx * tbx", "un + 0.0 * beta_rb * math.sqrt(tbx * tbx"),
    Mutation("tau_without_twist", "tau = |F_s| / A + beta |M_t| Rb / J_b", K,
             "+ beta_rb * abs(rn))", "+ 0.0 * beta_rb * abs(rn))"),
    Mutation("tau_twist_1pct", "tau = |F_s| / A + beta |M_t| Rb / J_b", K,
             "+ beta_rb * abs(rn))", "+ 1.01 * beta_rb * abs(rn))"),
    Mutation("tau_c_without_tan_phi", "tau_c = max(0, c - (F_n / A) tan(phi))", K,
             "tau_c = max((c0 if first else c1) * cl0 - g * un * (p0 if first else p1), 0.0)",
             "tau_c = max((c0 if first else c1) * cl0, 0.0)"),
    Mutation("tau_c_tan_phi_sign", "tau_c = max(0, c - (F_n / A) tan(phi))", K,
             "- g * un * (p0 if first else p1)", "+ g * un * (p0 if first else p1)"),
    Mutation("tau_c_tan_phi_2pct", "tau_c = max(0, c - (F_n / A) tan(phi))", P,
             "r[kernels.FAM_TAN_FRICTION] = math.tan(math.radians(self.friction_angle_deg))",
             "r[kernels.FAM_TAN_FRICTION] = 1.02 * math.tan(math.radians(self.friction_angle_deg))"),
    Mutation("cohesion_2pct", "Mohr-Coulomb cohesion c", P,
             "r[kernels.FAM_COHESION_STRAIN] = self.cohesion / self.modulus",
             "r[kernels.FAM_COHESION_STRAIN] = 1.02 * self.cohesion / self.modulus"),
    # heterogeneous strengths (issue 16): one factor f per bond scales sigma_t and c
    Mutation("cohesion_without_strength_factor", "tau_c = f c - (F_n / A) tan(phi)", K,
             "cl0 = l0 * bond_strength[b]  # f L0", "cl0 = l0  # f L0"),
    Mutation("onset_without_strength_factor", "onset u0 = f (sigma_t / E_b) L0", S,
             "tensile_strain[bonds.family] * l0 * self.bond_strength",
             "tensile_strain[bonds.family] * l0"),
    Mutation("strength_factor_mean_not_one", "f = W / Gamma(1 + 1/m), E[f] = 1", B,
             "/ math.gamma(1.0 + 1.0 / m)", "/ math.gamma(1.0 + 0.9 / m)"),
    Mutation("tau_without_damage", "tau of a damaged bond, (1 - D) F_s", K,
             "tau = g * alpha * (", "tau = alpha * ("),
    # contacts (MODEL.md 4)
    # the contact law and its energies share one helper, `_contact_stiffness`
    Mutation("contact_moduli_swapped", "contact k_n = pi Rb^2 / (r_i / E_i + r_j / E_j)", K,
             "return math.pi * rb * rb / (ri / ei + rj / ej)",
             "return math.pi * rb * rb / (ri / ej + rj / ei)"),
    Mutation("contact_rb_max", "contact k_n with Rb = min(r_i, r_j)", K,
             "    rb = min(ri, rj)\n", "    rb = max(ri, rj)\n"),
    Mutation("contact_kt_2pct", "contact tangential spring alpha_c k_n", K,
             "kt = shear_ratio * kn\n    mu = min(", "kt = 1.02 * shear_ratio * kn\n    mu = min("),
    Mutation("contact_mu_max", "contact Coulomb cap mu |F_n|, mu of the two phases", K,
             "mu = min(phase_friction[phase[i]], phase_friction[phase[j]])",
             "mu = max(phase_friction[phase[i]], phase_friction[phase[j]])"),
    Mutation("contact_cap_2pct", "contact Coulomb cap mu |F_n|", K,
             "cap = mu * fn", "cap = 1.02 * mu * fn"),
    Mutation("contact_rho_from_rj", "contact arms d_ci = rho_i d", K,
             "dx, dy, dz, dist, ri / reach)", "dx, dy, dz, dist, rj / reach)"),
    Mutation("contact_spin_sign_j", "contact-point velocity v + w x d_c", K,
             "dvx = (v[j, 0] + w[j, 1] * ajz - w[j, 2] * ajy)",
             "dvx = (v[j, 0] + w[j, 1] * ajz + w[j, 2] * ajy)"),
    # platens (MODEL.md 5)
    # platens, wall and their energies share one helper, `_platen_stiffness`
    Mutation("platen_kn_2pct", "platen normal stiffness pi r E_i", K,
             "return math.pi * r * e\n", "return 1.02 * math.pi * r * e\n"),
    Mutation("platen_cap_2pct", "platen Coulomb cap mu_end |F_n|", K,
             "cap = end_friction * fn", "cap = 1.02 * end_friction * fn"),
    Mutation("platen_kt_2pct", "platen tangential spring alpha_c k_n", K,
             "kt = shear_ratio * kn\n        ft = kt", "kt = 1.02 * shear_ratio * kn\n        ft = kt"),
    Mutation("platen_arm_sign", "platen contact point at -/+ r", K,
             "arm_z = -side * r", "arm_z = side * r"),
    # motion (MODEL.md 6)
    Mutation("damping_no_torque", "local damping of the torques", K,
             "t, w1 = _kick(t0, w0, ii, damping, half, dt)",
             "t, w1 = _kick(t0, w0, ii, 0.0, half, dt)"),
    Mutation("damping_sign", "local damping F_d = F - alpha_d |F| sign(v)", K,
             "return f - math.copysign(damping * abs(f), v_mid)",
             "return f + math.copysign(damping * abs(f), v_mid)"),
    Mutation("damping_2pct", "local damping alpha_d", K,
             "return f - math.copysign(damping * abs(f), v_mid)",
             "return f - math.copysign(1.02 * damping * abs(f), v_mid)"),
    # the critical time step lives in core/timestep.py
    Mutation("dt_without_platen", "dt_crit: K_i includes the platen", T,
             "        k_trans[cand] += kn\n", "        k_trans[cand] += 0.0 * kn\n"),
    Mutation("dt_formula_2pct", "dt_crit = min_i sqrt(m_i / K_i)", T,
             "dt_t = np.sqrt(sim.mass / k_trans)", "dt_t = np.sqrt(1.02 * sim.mass / k_trans)"),
    Mutation("dt_rot_without_arm", "dt_crit rotational: k_s arm^2 of a bond", T,
             "np.add.at(k_rot, b.j, kbt + ks * arm_j ** 2)", "np.add.at(k_rot, b.j, kbt)"),
    Mutation("dt_safety_ignored", "dt = dt_safety dt_crit", S,
             "self.dt = self.params.dt_safety * self.dt_crit", "self.dt = self.dt_crit"),
    # energy (the absolute checks beside the invariant tests)
    Mutation("bond_energy_without_twist", "bond elastic energy k_t th_t^2 / 2", K,
             "+ kb * tb2 + kt * rn * rn)", "+ kb * tb2)"),
    Mutation("contact_energy_without_tangential", "contact energy k_t |u_s|^2 / 2", K,
             "energy += 0.5 * kn * (delta * delta + shear_ratio * _dot(pair_us[p], pair_us[p]))",
             "energy += 0.5 * kn * (delta * delta)"),
    Mutation("kinetic_energy_without_spin", "kinetic energy m v^2 / 2 + I w^2 / 2", K,
             "energy += 0.5 * (m * vn * vn + inertia * wn * wn)",
             "energy += 0.5 * (m * vn * vn)"),
]


def make_copy(dest: Path, mutation: Mutation | None) -> str:
    """Copy the package, the tests, configs/ and pyproject.toml into dest and apply the
    mutation; returns '' or why it could not be applied."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis")
    shutil.copytree(ROOT / "dem_size", dest / "dem_size", ignore=ignore)
    shutil.copytree(ROOT / "tests", dest / "tests", ignore=ignore)
    shutil.copytree(ROOT / "configs", dest / "configs", ignore=ignore)  # the default material
    shutil.copy2(ROOT / "pyproject.toml", dest / "pyproject.toml")
    if mutation is None:
        return ""
    path = dest / mutation.file
    text = path.read_text()
    count = text.count(mutation.old)
    if count != 1:
        return f"STALE: old text found {count} times in {mutation.file}"
    path.write_text(text.replace(mutation.old, mutation.new))
    return ""


def run_one(mutation: Mutation | None, tests: list[str], timeout: float) -> dict:
    name = mutation.name if mutation else "(none: the unmutated copy)"
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="mutant_") as tmp:
        dest = Path(tmp)
        why = make_copy(dest, mutation)
        if why:
            return dict(name=name, outcome="STALE", detail=why, seconds=0.0)
        env = dict(os.environ, PYTHONPATH=str(dest), NUMBA_CACHE_DIR=str(dest / "numba_cache"),
                   PYTHONDONTWRITEBYTECODE="1")
        where = subprocess.run([sys.executable, "-c", "import dem_size; print(dem_size.__file__)"],
                               cwd=dest, env=env, capture_output=True, text=True)
        origin = where.stdout.strip()
        if not origin.startswith(str(dest)):
            return dict(name=name, outcome="ERROR", seconds=time.time() - t0,
                        detail=f"dem_size imported from {origin!r}, not the copy")
        try:
            proc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p",
                                   "no:cacheprovider", *tests], cwd=dest, env=env,
                                  capture_output=True, text=True, timeout=timeout)
            rc, out = proc.returncode, proc.stdout + proc.stderr
        except subprocess.TimeoutExpired:
            rc, out = -1, "timeout"
    lines = [l for l in out.splitlines() if l.startswith("FAILED") or l.startswith("ERROR")]
    if rc == 0:
        outcome = "survived" if mutation else "passed"
    elif rc == 1:
        outcome = "killed" if mutation else "FAILED"
    else:
        outcome = f"ERROR (rc {rc})"
    detail = lines[0] if lines else out.strip().splitlines()[-1] if out.strip() else ""
    return dict(name=name, outcome=outcome, detail=detail, origin=origin,
                seconds=time.time() - t0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default="", help="comma-separated mutation names")
    ap.add_argument("--jobs", type=int, default=2, help="mutants run at a time")
    ap.add_argument("--timeout", type=float, default=1200.0, help="seconds per mutant")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--out", default="", help="also write the report to this file")
    args = ap.parse_args()
    assert len({m.name for m in MUTATIONS}) == len(MUTATIONS), "mutation names must be unique"
    if args.list:
        for m in MUTATIONS:
            print(f"{m.name:36s} {m.law}  [{m.file}]")
        return 0
    chosen = MUTATIONS
    if args.only:
        want = set(args.only.split(","))
        unknown = want - {m.name for m in MUTATIONS}
        if unknown:
            ap.error(f"unknown mutations: {sorted(unknown)}")
        chosen = [m for m in MUTATIONS if m.name in want]
    # every pattern is checked before anything runs
    stale = []
    for m in chosen:
        count = (ROOT / m.file).read_text().count(m.old)
        if count != 1:
            stale.append(f"{m.name}: old text found {count} times in {m.file}")
    start = time.time()
    header = [f"# python {' '.join(sys.argv)}",
              f"# {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}, "
              f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}, "
              f"{args.jobs} at a time",
              f"# tests: {' '.join(TESTS)} (-x -q)"]
    print("\n".join(header), flush=True)
    with ThreadPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(run_one, None, TESTS, args.timeout)]
        futures += [pool.submit(run_one, m, TESTS, args.timeout) for m in chosen]
        results = []
        for f in futures:
            r = f.result()
            results.append(r)
            print(f"  {r['name']:36s} {r['outcome']:10s} {r['seconds']:6.0f} s  {r['detail'][:110]}",
                  flush=True)
    baseline = results[0]
    rows = results[1:]
    survivors = [r for r, m in zip(rows, chosen) if r["outcome"] != "killed"]
    lines = header + [
        f"# dem_size imported from the copy: {baseline.get('origin', '?')}",
        f"# unmutated copy: {baseline['outcome']}", "",
        f"{'mutation':36s} {'law':58s} result"]
    for r, m in zip(rows, chosen):
        lines.append(f"{m.name:36s} {m.law:58s} {r['outcome']}")
    lines += ["", f"{len(rows)} mutations, {len(rows) - len(survivors)} killed, "
              f"{len(survivors)} not killed (survived, stale or error)",
              f"wall time {time.time() - start:.0f} s"]
    if stale:
        lines += ["stale patterns:"] + [f"  {s}" for s in stale]
    report = "\n".join(lines)
    print(report)
    if args.out:
        Path(args.out).write_text(report + "\n")
    ok = baseline["outcome"] == "passed" and not survivors
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
