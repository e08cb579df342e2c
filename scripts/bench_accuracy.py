"""Run time against error of the numerical settings (issue 6).

One specimen (D, aspect ratio 2, the default material, one cached packing for
every point) is first run with the loading rate and `dt_safety` refined in turn
until its peak stress changes by less than 0.5 %; the finest run is the
reference. Then each numerical setting that trades speed for accuracy is
varied, one at a time from BASE (the settings before issue 6) and in
combinations: the loading rate (P-wave transits to the expected peak), `dt_safety`,
the local damping, the Verlet skin, the start ramp, the samples to the peak and
the elastic speed-up of the platens (`Loading.elastic_rate_factor`). Each point
records its wall time and its errors against the reference in peak stress, peak
strain, chord modulus and the curve (relative L2 of the stress over the strain
range that both curves cover, which ends 50 % after the peak).

Writes the table as CSV, the curves as .npz and the plot of error against run
time (.png), with the Pareto front marked. Examples (2 shared cores, 1 thread):

    # the reference specimen, D = 50 mm: reference to 640 transits, 13 points (1-2 h)
    python scripts/bench_accuracy.py --short --out benchmarks/accuracy.csv
    # every point on a 30 mm cylinder (about 1 h)
    python scripts/bench_accuracy.py --diameter-mm 30 --out benchmarks/accuracy_d30.csv
    # one more point against a reference already computed
    python scripts/bench_accuracy.py --diameter-mm 30 --append \
        --reference-npz benchmarks/accuracy_d30.npz --point transits_to_peak=100 \
        --out benchmarks/accuracy_d30.csv
    # the adaptive loading rate (issue 17) against today's defaults on one case:
    # a reference of two levels at elastic_rate_factor 1 (480 and 960 transits,
    # dt_safety 1), today's defaults, and the adaptive rate at ADAPTIVE_TOLERANCES
    python scripts/bench_accuracy.py --adaptive --diameter-mm 30 --aspect-ratio 1 \
        --end-friction 0.2 --out benchmarks/adaptive_d30_hd1.csv
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from dem_size.config import load_material
from dem_size.core import InstabilityError
from dem_size.experiment.compression import Loading, run_compression
from dem_size.specimen.cache import cached_packing
from dem_size.specimen.packing import read_packing_csv

NUMERICS = ("dt_safety", "local_damping", "verlet_skin_ratio", "unbalanced_force_tolerance")
LOADING = ("transits_to_peak", "ramp_transits", "samples_to_peak", "elastic_rate_factor",
           "rate", "min_rate_factor")
# every point is a change from this base, the settings before issue 6, so that
# the table does not move when the defaults do
BASE = {"transits_to_peak": 40.0, "dt_safety": 0.5, "local_damping": 0.4,
        "verlet_skin_ratio": 0.3, "ramp_transits": 3.0, "samples_to_peak": 200,
        "elastic_rate_factor": 1.0, "unbalanced_force_tolerance": 0.01, "rate": "fixed",
        "min_rate_factor": 0.5}
# the reference: loading rate and time step refined together, level by level
REFINEMENT = ({"transits_to_peak": 40.0, "dt_safety": 0.5},
              {"transits_to_peak": 80.0, "dt_safety": 0.35},
              {"transits_to_peak": 160.0, "dt_safety": 0.25},
              {"transits_to_peak": 320.0, "dt_safety": 0.25},
              {"transits_to_peak": 640.0, "dt_safety": 0.25})
NEW_DEFAULTS = {"transits_to_peak": 240.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0}
# one setting at a time around the base, then combinations
SWEEP = ([{}]
         + [{"transits_to_peak": v} for v in (10.0, 20.0, 60.0, 80.0, 120.0, 160.0, 240.0)]
         + [{"dt_safety": v} for v in (0.3, 0.7, 0.9, 1.5)]
         + [{"local_damping": v} for v in (0.1, 0.2, 0.3, 0.6, 0.8)]
         + [{"verlet_skin_ratio": v} for v in (0.1, 0.6, 1.0)]
         + [{"ramp_transits": v} for v in (0.0, 6.0)]
         + [{"samples_to_peak": v} for v in (50, 400)]
         + [{"elastic_rate_factor": v} for v in (2.0, 4.0)]
         + [{"transits_to_peak": 60.0, "elastic_rate_factor": 4.0},
            {"transits_to_peak": 80.0, "elastic_rate_factor": 4.0},
            {"transits_to_peak": 160.0, "elastic_rate_factor": 4.0},
            {"transits_to_peak": 240.0, "elastic_rate_factor": 4.0},
            {"transits_to_peak": 80.0, "dt_safety": 0.7},
            {"transits_to_peak": 160.0, "dt_safety": 0.7},
            {"transits_to_peak": 160.0, "dt_safety": 1.0},
            {"transits_to_peak": 80.0, "elastic_rate_factor": 4.0, "dt_safety": 0.7},
            {"transits_to_peak": 100.0, "elastic_rate_factor": 4.0, "dt_safety": 0.7},
            {"transits_to_peak": 240.0, "dt_safety": 0.7, "elastic_rate_factor": 4.0,
             "verlet_skin_ratio": 0.6},
            {"transits_to_peak": 80.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0},
            {"transits_to_peak": 120.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0},
            {"transits_to_peak": 160.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0},
            NEW_DEFAULTS,
            {"transits_to_peak": 240.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0}]
         # the damping changes the converged answer (see its slow limit)
         + [{"local_damping": 0.2, **extra} for extra in (
             {"transits_to_peak": 20.0}, {"transits_to_peak": 30.0},
             {"transits_to_peak": 80.0}, {"elastic_rate_factor": 2.0},
             {"elastic_rate_factor": 4.0}, {"dt_safety": 0.7},
             {"transits_to_peak": 640.0, "dt_safety": 0.25})]
         + [{"transits_to_peak": v, "local_damping": 0.8} for v in (80.0, 160.0)])
# the adaptive loading rate (issue 17, `--adaptive`): the reference is the fixed
# rate at 2 and 4 times today's transits, without the elastic speed-up, at
# today's dt_safety; the points are today's defaults and the adaptive rate at
# these tolerances of the unbalanced-force ratio
ADAPTIVE_REFINEMENT = ({"transits_to_peak": 480.0, "elastic_rate_factor": 1.0, "dt_safety": 1.0},
                       {"transits_to_peak": 960.0, "elastic_rate_factor": 1.0, "dt_safety": 1.0})
ADAPTIVE_TOLERANCES = (0.01, 0.02, 0.03)
ADAPTIVE_SWEEP = ([NEW_DEFAULTS]
                  + [{**NEW_DEFAULTS, "rate": "adaptive", "unbalanced_force_tolerance": tol}
                     for tol in ADAPTIVE_TOLERANCES])
# the quick pass for a large specimen: around the rates that the small one found
SHORT_SWEEP = ([{}]
               + [{"transits_to_peak": v} for v in (80.0, 120.0)]
               + [{"transits_to_peak": 80.0, "elastic_rate_factor": 2.0},
                  {"transits_to_peak": 120.0, "elastic_rate_factor": 3.0},
                  {"transits_to_peak": 120.0, "dt_safety": 0.7},
                  {"transits_to_peak": 120.0, "verlet_skin_ratio": 0.6},
                  {"transits_to_peak": 120.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0},
                  {"transits_to_peak": 160.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0},
                  {"transits_to_peak": 160.0, "dt_safety": 1.0},
                  NEW_DEFAULTS,
                  {"transits_to_peak": 240.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0},
                  {"transits_to_peak": 320.0, "elastic_rate_factor": 4.0, "dt_safety": 1.0}])


def run_point(packing, diameter: float, settings: dict, threads: int | None,
              end_friction: float = Loading.end_friction):
    """One compression run with these settings (the rest as in BASE)."""
    full = {**BASE, **settings}
    overrides = {f"numerics.{k}": full[k] for k in NUMERICS}
    prm = load_material(None, overrides).model_parameters()
    loading = Loading(end_friction=end_friction, **{k: full[k] for k in LOADING})
    return run_compression(packing, prm, loading, threads=threads, diameter=diameter)


def curve_error(ref: dict, run: dict) -> float:
    """Relative L2 distance of two stress-strain curves, sqrt(int (s - s_ref)^2
    de / int s_ref^2 de), over the strains both cover (the reference ends when
    its stress has fallen to half the peak)."""
    e_end = min(ref["strain"][-1], run["strain"][-1])
    e = np.linspace(0.0, e_end, 2000)
    s_ref = np.interp(e, ref["strain"], ref["stress_mpa"])
    s = np.interp(e, run["strain"], run["stress_mpa"])
    return float(np.sqrt(np.trapezoid((s - s_ref) ** 2, e) / np.trapezoid(s_ref ** 2, e)))


def errors(ref, res) -> dict:
    a, r = res.attrs, ref.attrs
    rel = lambda k: abs(a[k] - r[k]) / abs(r[k])  # noqa: E731
    return {"err_peak_stress": rel("peak_stress_mpa"), "err_peak_strain": rel("peak_strain"),
            "err_modulus": rel("modulus_gpa"), "err_curve_l2": curve_error(ref.curve, res.curve),
            "err_post_peak_slope": rel("post_peak_slope_gpa")}


def label(settings: dict) -> str:
    return " ".join(f"{k}={v:g}" if isinstance(v, (int, float)) else f"{k}={v}"
                    for k, v in settings.items()) or "base"


def row_of(settings: dict, res, walls: list[float], ref) -> dict:
    full = {**BASE, **settings}
    a = res.attrs
    return {"point": label(settings), **{k: full[k] for k in NUMERICS + LOADING},
            "wall_s": statistics.median(walls), "wall_s_all": " ".join(f"{w:.1f}" for w in walls),
            "steps": a["steps"], "peak_stress_mpa": a["peak_stress_mpa"],
            "peak_strain": a["peak_strain"], "modulus_gpa": a["modulus_gpa"],
            "post_peak_slope_gpa": a["post_peak_slope_gpa"],
            **(errors(ref, res) if ref is not None else {})}


def reference(packing, diameter, threads, log, curves, levels=len(REFINEMENT),
              refinement=REFINEMENT, end_friction=Loading.end_friction
              ) -> tuple[object, list[dict]]:
    """Refine the loading rate and the time step together until the peak stress
    changes by less than 0.5 %; returns the finest run and the refinement rows
    (each after the first with its changes from the coarser level)."""
    rows, prev = [], None
    for level in refinement[:levels]:
        res = run_point(packing, diameter, level, threads, end_friction)
        keep_curve(curves, "reference refinement: " + label(level), res)
        rows.append(row_of(level, res, [res.attrs["wall_s"]], None))
        log(f"reference {label(level)}: peak {res.attrs['peak_stress_mpa']:.3f} MPa, "
            f"{res.attrs['wall_s']:.1f} s")
        if prev is not None:
            change = abs(res.attrs["peak_stress_mpa"] / prev.attrs["peak_stress_mpa"] - 1)
            rows[-1]["change_from_coarser"] = change
            for k in ("peak_strain", "post_peak_slope_gpa"):
                rows[-1][f"change_{k}"] = abs(res.attrs[k] / prev.attrs[k] - 1)
            if change < 0.005:
                return res, rows
        prev = res
    log("warning: the reference did not converge to 0.5 % within the refinement levels")
    return res, rows


def keep_curve(curves: dict, point: str, res) -> None:
    """The curve of a point, kept for the .npz next to the table."""
    curves[f"{point}|strain"] = res.curve["strain"]
    curves[f"{point}|stress_mpa"] = res.curve["stress_mpa"]
    for k in ("step", "rate_factor", "unbalanced_force_ratio"):  # the adaptive rate's record
        if k in res.curve:
            curves[f"{point}|{k}"] = res.curve[k]


def saved_reference(path: Path, point: str):
    """A reference run read back from the curves of an earlier sweep (.npz)."""
    from types import SimpleNamespace

    from dem_size.experiment.compression import peak_and_modulus, post_peak_slope

    data = np.load(path)
    if point is None:  # the finest level of the refinement
        levels = [k[:-len("|strain")] for k in data.files
                  if k.startswith("reference refinement:") and k.endswith("|strain")]
        point = max(levels, key=lambda k: float(k.split("transits_to_peak=")[1].split()[0]))
    curve = {k: data[f"{point}|{k}"] for k in ("strain", "stress_mpa")}
    f_c, eps_c, modulus = peak_and_modulus(curve["strain"], curve["stress_mpa"])
    return SimpleNamespace(curve=curve, attrs={
        "peak_stress_mpa": f_c, "peak_strain": eps_c, "modulus_gpa": modulus / 1e3,
        "post_peak_slope_gpa": post_peak_slope(curve["strain"], curve["stress_mpa"]) / 1e3})


def parse_point(text: str) -> dict:
    """'transits_to_peak=80,local_damping=0.2' -> settings."""
    out = {}
    for item in filter(None, text.split(",")):
        key, value = item.split("=")
        if key not in NUMERICS + LOADING:
            raise SystemExit(f"unknown setting {key!r}: one of {', '.join(NUMERICS + LOADING)}")
        out[key] = (value if key == "rate" else
                    int(value) if key == "samples_to_peak" else float(value))
    return out


def number(text: str):
    """A CSV cell back as a number where it is one."""
    try:
        return float(text)
    except ValueError:
        return text


def pareto(times: np.ndarray, errs: np.ndarray) -> np.ndarray:
    """Indices of the points that no other point beats in both time and error."""
    order = np.argsort(times, kind="stable")
    front, best = [], math.inf
    for k in order:
        if errs[k] < best:
            front.append(k)
            best = errs[k]
    return np.array(front, dtype=int)


def plot(rows: list[dict], path: Path, diameter_mm: float, aspect_ratio: float = 2.0,
         end_friction: float = Loading.end_friction) -> None:
    """Error against run time, one panel for the peak stress and one for the
    curve. The run time is the steps times the median time per step of all
    points, which the shared machine's phases do not scatter (wall_s in the
    table is each run's own). Points at another local damping than the default
    are drawn hollow and left off the front: the damping changes the converged
    answer, not only how fast it is reached."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if isinstance(r.get("err_peak_stress"), float)
          and math.isfinite(r["err_peak_stress"])]
    per_step = statistics.median(r["wall_s"] / r["steps"] for r in ok)
    t = np.array([r["steps"] * per_step for r in ok])
    damping = BASE["local_damping"]
    model = np.array([abs(r["local_damping"] - damping) < 1e-12 for r in ok])
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    for ax, key, name in ((axes[0], "err_peak_stress", "peak stress"),
                          (axes[1], "err_curve_l2", "curve (relative L2)")):
        e = np.maximum(np.array([r[key] for r in ok]), 1e-5)
        idx = np.flatnonzero(model)
        front = idx[pareto(t[idx], e[idx])]
        ax.scatter(t[model], 100 * e[model], s=18, color="0.45", label="a point")
        if (~model).any():
            ax.scatter(t[~model], 100 * e[~model], s=18, facecolors="none",
                       edgecolors="0.45", label="another damping")
        ax.plot(t[front], 100 * e[front], "o-", color="C3", label="Pareto front")
        for k in front:
            ax.annotate(ok[k]["point"].replace("transits_to_peak", "transits")
                        .replace("elastic_rate_factor", "elastic x"), (t[k], 100 * e[k]),
                        fontsize=6, xytext=(3, 3), textcoords="offset points")
        chosen = [k for k, r in enumerate(ok) if r["point"] == label(NEW_DEFAULTS)]
        ax.scatter(t[chosen], 100 * e[chosen], marker="*", s=160, color="C2", zorder=3,
                   label="the defaults")
        adaptive = [k for k, r in enumerate(ok) if r.get("rate") == "adaptive"]
        if adaptive:
            ax.scatter(t[adaptive], 100 * e[adaptive], marker="D", s=50, color="C1", zorder=4,
                       label="adaptive rate")
            for k in adaptive:
                ax.annotate(f"tol {ok[k]['unbalanced_force_tolerance']:g}", (t[k], 100 * e[k]),
                            fontsize=7, color="C1", xytext=(3, -9), textcoords="offset points")
        if key == "err_peak_stress":
            ax.axhline(2.0, color="C0", lw=0.8, ls="--", label="2 % target")
        ax.set_xlabel(f"run time [s] (steps x {1e3 * per_step:.2f} ms, 1 thread)")
        ax.set_ylabel(f"error in {name} [%]")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.suptitle(f"Run time against error, D = {diameter_mm:g} mm, H/D = {aspect_ratio:g}, "
                 f"end friction {end_friction:g}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--diameter-mm", type=float, default=50.0)
    ap.add_argument("--aspect-ratio", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--end-friction", type=float, default=Loading.end_friction)
    ap.add_argument("--packing", type=Path, default=None,
                    help="a packing CSV (e.g. shared/bench/cylinder_d50_h100_r1.5mm.csv) "
                         "instead of the cached one of the default grading")
    ap.add_argument("--adaptive", action="store_true",
                    help="the adaptive loading rate's sweep (ADAPTIVE_SWEEP) against a "
                         "reference of ADAPTIVE_REFINEMENT")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=1, help="timed runs per point (median)")
    ap.add_argument("--points", type=int, default=None,
                    help="run only the first N sweep points (a quick pass)")
    ap.add_argument("--short", action="store_true",
                    help="the short sweep (for a large specimen)")
    ap.add_argument("--levels", type=int, default=len(REFINEMENT),
                    help="at most this many refinement levels for the reference")
    ap.add_argument("--point", action="append", type=parse_point, default=None,
                    help="run this point instead of the sweep (repeatable), "
                         "e.g. transits_to_peak=80,local_damping=0.2")
    ap.add_argument("--reference-npz", type=Path, default=None,
                    help="take the reference from the curves of an earlier run (.npz)")
    ap.add_argument("--reference-point", default=None,
                    help="its point (default: the finest refinement level in it)")
    ap.add_argument("--append", action="store_true",
                    help="add the points to the table and curves already at --out")
    ap.add_argument("--plot-only", action="store_true",
                    help="only draw the plot again from the table at --out")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/accuracy.csv"))
    args = ap.parse_args(argv)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    if args.plot_only:
        with open(args.out, newline="") as f:
            rows = [{k: number(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]
        plot(rows, args.out.with_suffix(".png"), args.diameter_mm, args.aspect_ratio,
             args.end_friction)
        return 0
    d = args.diameter_mm * 1e-3
    if args.packing:
        packing = read_packing_csv(args.packing).sorted_spatially()
        record = {"file": str(args.packing)}
    else:
        packing, record = cached_packing(d, args.aspect_ratio * d,
                                         load_material(None).grading(), args.seed)
    log(f"packing {record['file']}: {packing.x.shape[0]} particles")
    for warm in ({"transits_to_peak": 1.0}, {"transits_to_peak": 1.0, "rate": "adaptive"}):
        run_point(packing, d, warm, args.threads)  # compile, untimed
    mu = args.end_friction
    curves: dict[str, np.ndarray] = {}
    old_rows = []
    if args.append and args.out.exists():
        curves.update(np.load(args.out.with_suffix(".npz")))
        with open(args.out, newline="") as f:
            old_rows = [{k: number(v) for k, v in r.items() if v != ""}
                        for r in csv.DictReader(f)]
    if args.reference_npz:
        ref, rows = saved_reference(args.reference_npz, args.reference_point), []
        log(f"reference: {args.reference_point or 'the finest level'} from "
            f"{args.reference_npz}")
    else:
        ref, rows = reference(packing, d, args.threads, log, curves, args.levels,
                              ADAPTIVE_REFINEMENT if args.adaptive else REFINEMENT, mu)
        log(f"reference: {rows[-1]['point']}")
    for r in rows:
        r["point"] = "reference refinement: " + r["point"]
    sweep = ADAPTIVE_SWEEP if args.adaptive else SHORT_SWEEP if args.short else SWEEP
    sweep = sweep[:args.points] if args.points else sweep
    sweep = args.point or sweep
    for settings in sweep:
        walls, res = [], None
        try:
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                res = run_point(packing, d, settings, args.threads, mu)
                walls.append(time.perf_counter() - t0)
        except InstabilityError as exc:
            log(f"{label(settings)}: unstable ({str(exc)[:80]})")
            rows.append({"point": label(settings), "wall_s": math.nan, "note": "unstable"})
            continue
        row = row_of(settings, res, walls, ref)
        rows.append(row)
        keep_curve(curves, row["point"], res)
        np.savez_compressed(args.out.with_suffix(".npz"), **curves)
        log(f"{row['point']}: {row['wall_s']:.1f} s, peak {row['err_peak_stress']:.2%}, "
            f"strain {row['err_peak_strain']:.2%}, modulus {row['err_modulus']:.2%}, "
            f"curve {row['err_curve_l2']:.2%}, post-peak slope {row['err_post_peak_slope']:.2%}, "
            f"{row['steps']} steps")
    new = {r["point"] for r in rows}
    rows = [r for r in old_rows if r["point"] not in new] + rows
    args.out.parent.mkdir(parents=True, exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(args.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    plot(rows, args.out.with_suffix(".png"), args.diameter_mm, args.aspect_ratio, args.end_friction)
    log(f"wrote {args.out} and {args.out.with_suffix('.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
