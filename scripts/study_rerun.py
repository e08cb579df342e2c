"""A run of a study, redone outside the study with observers of its own (the
module that scripts/end_slip.py, platen_pressure.py and profile_run.py share):
the run found by its id in the study file, its packing from the cache (made
where missing, as the study's run takes it), and the compression test run on it
as the study runs it. Observers do not touch the integrator, so a rerun gives
the study's figures; `known_peak` reads the study's run file to compare."""

from __future__ import annotations

from pathlib import Path

from dem_size.batch.execute import capped, run_loading
from dem_size.config.study import load_study
from dem_size.experiment.compression import run_compression
from dem_size.specimen.cache import cached_packing
from dem_size.store.runfile import read_attrs


def rerun_parser(doc: str, many: bool = True):
    """The arguments every rerun script takes: the study, its run ids (one
    where ``many`` is False), --results, --threads and --cache-dir."""
    import argparse

    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("study")
    p.add_argument("run_ids", nargs="+" if many else 1)
    p.add_argument("--results", help="the study's results folder, to compare the peak with")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--cache-dir", help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache)")
    return p


def study_runs(study_path: str, run_ids: list[str]):
    """(study, [spec of each id]); SystemExit naming the study's runs for an
    id it does not have."""
    study = load_study(study_path)
    runs = {spec.run_id(study.material): spec for spec in study.runs}
    for rid in run_ids:
        if rid not in runs:
            raise SystemExit(f"{study_path}: no run {rid} (its runs: {', '.join(sorted(runs))})")
    return study, [runs[rid] for rid in run_ids]


def run_packing(study, spec, threads: int = 1, cache_dir: str | None = None):
    """The packing of one of the study's runs (`study_runs`), from the cache
    (made where missing), as the study's run takes it."""
    d = spec.diameter_mm * 1e-3
    packing, _ = cached_packing(d, spec.aspect_ratio * d, study.material.grading(),
                                spec.seed, cache_dir, threads=threads,
                                preparation=spec.preparation, generator=spec.generator)
    return packing


def rerun(study, spec, observers, threads: int = 1, cache_dir: str | None = None):
    """The compression test of one of the study's runs (`study_runs`) with
    ``observers``: its `TestResult`."""
    d = spec.diameter_mm * 1e-3
    packing = run_packing(study, spec, threads, cache_dir)
    return run_compression(packing, study.material.model_parameters(), run_loading(spec),
                           threads=threads, diameter=d, seed=spec.seed,
                           capped=capped(spec.preparation), observers=observers)


def describe(spec) -> str:
    return (f"D {spec.diameter_mm:g} mm, H/D {spec.aspect_ratio:g}, end friction "
            f"{spec.end_friction}, seed {spec.seed}")


def known_peak(results: str | None, rid: str) -> str:
    """', the study's run file <peak>' where the results folder holds the run's
    file, else ''."""
    if results:
        path = Path(results) / "runs" / f"{rid}.h5"
        if path.exists():
            return f", the study's run file {read_attrs(path)['peak_stress_mpa']:.6f}"
    return ""
