#!/usr/bin/env python
"""Numerical stability under extreme but legal parameters (issue 6).

Runs the compression test of one small specimen with the default material and
then with one setting pushed to an extreme at a time (phase modulus ratio 1000,
gamma near 0, friction 0 and 1, particles 10 times smaller and larger, very fast
loading, bonds that never break, ...), and sweeps dt_safety upwards. Each case
either finishes (finite curve, the run file written) or stops with the error
that names the cause; a case that runs past --timeout is reported as such. The
table gives the outcome, the peak stress, the energy balance error of the run
(Simulation.energy_budget) and the wall time; the sweep gives the predicted
critical time step and the largest dt_safety that still runs.

    python scripts/stress_stability.py                  # 24 x 24 mm cylinder, about 4 min
    python scripts/stress_stability.py --diameter-mm 50 --aspect-ratio 2
    python scripts/stress_stability.py --lattice --json # a 200-sphere block, seconds
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dem_size.config import Grading, load_material
from dem_size.core import InstabilityError
from dem_size.core.params import AGGREGATE, MORTAR
from dem_size.experiment.compression import Loading, run_compression
from dem_size.specimen.packing import Packing
from dem_size.store.runfile import ResultError, write_run

# the grading of the test suite's small cylinders: about 1,100 spheres in 24 x 24 mm
SMALL_GRADING = Grading(aggregate_diameters=(3e-3, 5e-3), fuller_exponent=0.5,
                        aggregate_volume_fraction=0.3, mortar_diameters=(1.6e-3, 2.4e-3))
NEVER = 1e9  # MPa: a strength no bond reaches

DT_SWEEP = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 10.0)


@dataclass(frozen=True)
class Case:
    name: str
    what: str
    overrides: dict  # material keys (dem-size --set), validated like a material file
    loading: dict  # Loading fields
    scale: float = 1.0  # particle positions and radii multiplied by this


def strength(value):
    return {f"bonds.{f}.{k}": value for f in ("mm", "itz")
            for k in ("tensile_strength_mpa", "cohesion_mpa")}


CASES = (
    Case("baseline", "default material (gamma 0.5), end friction 0.2", {}, {}),
    Case("soft_mortar_x1000", "aggregate/mortar contact modulus 1000 (mortar 0.06 GPa)",
         {"phases.mortar.contact_modulus_gpa": 0.06}, {}),
    Case("stiff_aggregate_x1000", "aggregate/mortar contact modulus 1000 (aggregate 25 TPa)",
         {"phases.aggregate.contact_modulus_gpa": 25000.0}, {}),
    Case("gamma_0.001", "bond distance factor near 0: only touching pairs bonded",
         {"bonds.gamma": 0.001}, {}),
    Case("friction_0", "particle and end friction 0",
         {"phases.mortar.friction": 0.0, "phases.aggregate.friction": 0.0},
         {"end_friction": 0.0}),
    Case("friction_1", "particle and end friction 1",
         {"phases.mortar.friction": 1.0, "phases.aggregate.friction": 1.0},
         {"end_friction": 1.0}),
    Case("fixed_ends", "end friction 'fixed' (no slip)", {}, {"end_friction": math.inf}),
    Case("particles_x0.1", "specimen and particles 10 times smaller", {}, {}, scale=0.1),
    Case("particles_x10", "specimen and particles 10 times larger", {}, {}, scale=10.0),
    Case("fast_loading", f"peak reached in 1 P-wave transit (default "
         f"{Loading().transits_to_peak:g})", {},
         {"transits_to_peak": 1.0}),
    Case("unbreakable_bonds", "bond strengths 1e9 MPa: runs to the strain limit",
         strength(NEVER), {}),
    Case("no_damping", "local damping 0", {"numerics.local_damping": 0.0}, {}),
    Case("heavy_damping", "local damping 0.95", {"numerics.local_damping": 0.95}, {}),
)


class CaseTimeout(Exception):
    pass


def _alarm(signum, frame):
    raise CaseTimeout()


def lattice_packing(n=(5, 5, 8), r=1e-3, seed=3) -> Packing:
    """A jittered cubic block of spheres at spacing 2.1 r, 30 % aggregates."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3)
    x = (g * 2.1 * r + r) + rng.uniform(-0.02, 0.02, (len(g), 3)) * r
    phase = np.where(rng.random(len(g)) < 0.3, AGGREGATE, MORTAR).astype(np.int8)
    return Packing(np.ascontiguousarray(x), np.full(len(g), r), phase)


def warm_up(threads: int) -> None:
    """Compile the kernels on a tiny block, so that no case's deadline counts the
    first Numba compile."""
    prm = load_material().model_parameters()
    run_compression(lattice_packing((3, 3, 4)), prm, Loading(strain_limit=1e-4),
                    threads=threads)


def run_case(case: Case, packing: Packing, threads: int, timeout: float,
             dt_safety: float | None = None, transits: float | None = None) -> dict:
    """One case; `transits`, where given, is the transits to the expected peak
    of every case that does not set its own."""
    overrides = dict(case.overrides)
    if dt_safety is not None:
        overrides["numerics.dt_safety"] = dt_safety
    out = {"case": case.name, "what": case.what, "dt_safety": dt_safety}
    t0 = time.perf_counter()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        prm = load_material(overrides=overrides).model_parameters()
        out["dt_safety"] = prm.dt_safety
        kw = dict(case.loading)
        if transits is not None:
            kw.setdefault("transits_to_peak", transits)
        loading = Loading(**kw)
        out["transits_to_peak"] = loading.transits_to_peak
        pk = packing if case.scale == 1.0 else Packing(packing.x * case.scale,
                                                       packing.radius * case.scale,
                                                       packing.phase)
        res = run_compression(pk, prm, loading, threads=threads)
    except InstabilityError as exc:
        out.update(outcome="unstable", message=str(exc))
    except ValueError as exc:
        out.update(outcome="refused", message=f"{type(exc).__name__}: {exc}")
    except CaseTimeout:
        out.update(outcome="timeout", message=f"still running after {timeout:g} s")
    else:
        a = res.attrs
        # a run stopped at its strain limit never fell to half of its peak: its
        # post-peak slope is unmeasured by definition (left out of the file), as
        # are the strain gauges' figures where the gauge could not read them (a
        # volume that never turned, a 4-layer lattice whose middle lags its ends
        # until 40 % of the peak; the platen modulus is still required); any
        # other non-finite figure is a defect
        bad = sorted(k for k, v in a.items()
                     if isinstance(v, float) and not math.isfinite(v)
                     and not (k == "post_peak_slope_gpa" and a["stop_reason"] == "strain limit")
                     and k not in ("modulus_gpa", "poisson_ratio", "dilation_onset_stress_mpa"))
        out.update(outcome="finished", peak_stress_mpa=a["peak_stress_mpa"],
                   peak_strain=a["peak_strain"], energy_balance_error=a["energy_balance_error"],
                   max_sample_energy_error=float(np.max(res.curve["energy_balance_error"])),
                   steps=a["steps"], dt_s=a["dt_s"], stop_reason=a["stop_reason"],
                   broken_bonds=int(res.breaks["step"].shape[0]), n_bonds=a["n_bonds"],
                   non_finite_attrs=bad)
        with tempfile.TemporaryDirectory() as tmp:
            try:
                write_run(Path(tmp) / "run.h5", res, "{}", seed=0)
                out["written"] = True
            except ResultError as exc:
                out.update(written=False, message=str(exc))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    out["wall_s"] = time.perf_counter() - t0
    return out


def predicted_dt(packing: Packing, threads: int) -> tuple[float, float, float]:
    """(dt_crit, dt at the default dt_safety, that dt_safety) of the bonded specimen."""
    from dem_size.core import Platens, Simulation, create_bonds
    prm = load_material().model_parameters()
    zb, zt = packing.bounds_z()
    sim = Simulation(packing.x, packing.radius, packing.phase,
                     create_bonds(packing.x, packing.radius, packing.phase, prm.gamma), prm,
                     platens=Platens(zb, zt), threads=threads)
    return sim.dt_crit, sim.dt, prm.dt_safety


def table(rows: list[dict], first: str) -> str:
    lines = [f"| {first} | outcome | peak MPa | energy error (final / max over samples) "
             "| steps | wall s |", "|---|---|---:|---:|---:|---:|"]
    for r in rows:
        label = r["case"] if first == "case" else f"{r['dt_safety']:g}"
        if r["outcome"] == "finished":
            outcome = f"finished ({r['stop_reason']}, {r['broken_bonds']} breaks)"
            if r["non_finite_attrs"]:
                outcome += f"; non-finite: {', '.join(r['non_finite_attrs'])}"
            if not r.get("written", False):
                outcome += f"; NOT WRITTEN: {r.get('message', '')}"
            lines.append(f"| {label} | {outcome} | {r['peak_stress_mpa']:.2f} | "
                         f"{100 * r['energy_balance_error']:.2f} % / "
                         f"{100 * r['max_sample_energy_error']:.2f} % | {r['steps']} | "
                         f"{r['wall_s']:.1f} |")
        else:
            cause = r["message"].split(". ")[0]
            lines.append(f"| {label} | {r['outcome']}: {cause} | | | | {r['wall_s']:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--diameter-mm", type=float, default=24.0)
    ap.add_argument("--aspect-ratio", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--lattice", action="store_true",
                    help="use a 5 x 5 x 8 block of 1 mm spheres instead of a packed cylinder")
    ap.add_argument("--cases", default="all", help="comma-separated case names, or 'none'")
    ap.add_argument("--sweep", default=",".join(f"{v:g}" for v in DT_SWEEP),
                    help="dt_safety values for the sweep (baseline case), or 'none'")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per case")
    ap.add_argument("--transits", type=float, default=None,
                    help="P-wave transits to the expected peak for the cases that do not "
                         f"set their own (default: the loading's, {Loading().transits_to_peak:g})")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--save", type=Path, help="also write the JSON object to this file")
    args = ap.parse_args(argv)
    if args.transits is not None and not args.transits > 0:
        ap.error(f"--transits must be > 0, got {args.transits:g}")

    t0 = time.perf_counter()
    if args.lattice:
        packing, specimen = lattice_packing(), "5 x 5 x 8 lattice block of 1 mm spheres"
    else:
        from dem_size.specimen.generate import pack_cylinder
        d = args.diameter_mm * 1e-3
        packing, _ = pack_cylinder(d, args.aspect_ratio * d, SMALL_GRADING, seed=args.seed,
                                   threads=args.threads)
        specimen = (f"cylinder {args.diameter_mm:g} x {args.aspect_ratio * args.diameter_mm:g}"
                    f" mm, seed {args.seed}, mortar 1.6-2.4 mm, aggregate 3-5 mm")
    specimen += f", {len(packing)} spheres"
    warm_up(args.threads)
    names = [c.name for c in CASES] if args.cases == "all" else (
        [] if args.cases == "none" else args.cases.split(","))
    by_name = {c.name: c for c in CASES}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; choose from {', '.join(by_name)}")
    cases = [run_case(by_name[n], packing, args.threads, args.timeout, transits=args.transits)
             for n in names]
    sweep_values = [] if args.sweep == "none" else [float(v) for v in args.sweep.split(",")]
    sweep = [run_case(by_name["baseline"], packing, args.threads, args.timeout, dt_safety=v,
                      transits=args.transits) for v in sweep_values]
    dt_crit, dt_default, default_safety = predicted_dt(packing, args.threads)
    stable = [r["dt_safety"] for r in sweep if r["outcome"] == "finished"]
    # the largest value below which every value of the sweep ran
    largest = None
    for r in sorted(sweep, key=lambda r: r["dt_safety"]):
        if r["outcome"] != "finished":
            break
        largest = r["dt_safety"]
    accurate = None
    for r in sorted(sweep, key=lambda r: r["dt_safety"]):
        if r["outcome"] != "finished" or r["max_sample_energy_error"] > 0.02:
            break
        accurate = r["dt_safety"]
    out = {"specimen": specimen, "threads": args.threads, "cases": cases, "sweep": sweep,
           "dt_crit_s": dt_crit, "dt_default_s": dt_default,
           "largest_stable_dt_safety": largest, "largest_dt_safety_within_2pct": accurate,
           "finished_dt_safety": stable, "wall_s": time.perf_counter() - t0}
    if args.save:
        args.save.write_text(json.dumps(out, indent=1) + "\n")
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"Specimen: {specimen}; {args.threads} thread(s)\n")
    if cases:
        print(table(cases, "case"))
        print()
    if sweep:
        print(table(sweep, "dt_safety"))
        print(f"\npredicted critical step dt_crit = {dt_crit:.3e} s (default dt = "
              f"{dt_default:.3e} s at dt_safety {default_safety:g}); largest stable dt_safety of the sweep: "
              f"{largest} (dt = {largest * dt_crit if largest else math.nan:.3e} s); "
              f"largest with the energy balance within 2 % at every sample: {accurate}")
    print(f"\ntotal {out['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
