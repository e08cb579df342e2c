"""The `dem-size` command line."""

from __future__ import annotations

import math
import os
import sys
import time
import traceback
from pathlib import Path

import click

from . import MODEL_VERSION, __version__


def fail(message: str) -> None:
    """Print a configuration or input error and exit with status 2."""
    click.echo(f"error: {message}", err=True)
    sys.exit(2)


def material_options(material_help: str = "material YAML", set_help: str = "a material key"):
    """The --material FILE and --set KEY=VALUE options of every command that
    takes a material (read with `load_material_or_fail`)."""
    def add(command):
        command = click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
                               help=f"override {set_help} (repeatable)")(command)
        return click.option("--material", "material_path", type=click.Path(dir_okay=False),
                            help=f"{material_help} (default: configs/concrete.yaml)")(command)
    return add


def load_material_or_fail(material_path, overrides):
    """The material of --material with the --set overrides, or exit 2 naming the
    file and key that are wrong."""
    from .config import ConfigError, load_material, parse_sets

    try:
        return load_material(material_path, parse_sets(overrides))
    except ConfigError as exc:
        fail(str(exc))


def load_study_or_fail(study_file, no_limits: bool):
    """The study of STUDY_FILE, its runs expanded, or exit 2 naming the file and
    key that are wrong."""
    from .config import ConfigError
    from .config.study import load_study

    try:
        return load_study(study_file, limits_of(no_limits))
    except ConfigError as exc:
        fail(str(exc))


def end_friction_or_fail(text: str) -> float:
    """--end-friction as the coefficient the core takes (math.inf for 'fixed')."""
    from .config.loading import parse_end_friction

    try:
        return parse_end_friction(text)
    except ValueError as exc:
        fail(f"--end-friction {exc}")


def one_line(text: str, limit: int = 500) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def quoted(value) -> str:
    """A value a person gave, as messages quote it (`config.strict_yaml.quote`)."""
    from .config.strict_yaml import quote

    return quote(value)


def error_log_path() -> Path:
    """Where an unexpected failure's traceback goes: errors.log in the cache
    folder ($DEM_SIZE_CACHE, default ~/.cache/dem-size)."""
    return Path(os.environ.get("DEM_SIZE_CACHE", Path.home() / ".cache" / "dem-size")) / (
        "errors.log")


def input_errors() -> tuple[type, ...]:
    """The failures that are the input's fault: one line and exit 2."""
    from .store.folder import ResultsError
    from .config import ConfigError
    from .core import InstabilityError
    from .report import ExportError
    from .specimen.packing import PackingError
    from .store.runfile import ResultError, RunFileError

    return (ConfigError, PackingError, RunFileError, ResultError, ResultsError, ExportError,
            InstabilityError)


def report_failure(exc: Exception) -> None:
    """Exit 2 with one line for a bad input (or a file that cannot be read or
    written); exit 1 with one line naming the log that holds the traceback for
    anything else."""
    if isinstance(exc, input_errors()):
        fail(one_line(exc))
    if isinstance(exc, OSError) and exc.filename:
        fail(one_line(f"{exc.filename}: {exc.strerror or exc}"))
    log = error_log_path()
    try:
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "a") as f:
            f.write(f"--- {time.strftime('%Y-%m-%d %H:%M:%S %Z')} dem-size "
                    f"{' '.join(sys.argv[1:])}\n{traceback.format_exc()}")
        where = f"the traceback is in {log}"
    except OSError:
        traceback.print_exc()
        where = "the traceback is above"
    click.echo(f"error: unexpected {type(exc).__name__}: {one_line(exc, 300)}; {where} "
               "(please report it)", err=True)
    sys.exit(1)


class Main(click.Group):
    """The command group; no command ends in a traceback (`report_failure`)."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except (click.exceptions.ClickException, click.exceptions.Exit,
                click.exceptions.Abort):
            raise
        except BrokenPipeError as exc:
            if not stdout_reader_gone():
                report_failure(exc)
            # the reader of the output went away (`dem-size plan ... | head`): stop
            # quietly with the status of a command that SIGPIPE ended, and send what
            # is left in the buffer nowhere, so that the exit does not fail again
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            sys.exit(128 + 13)
        except Exception as exc:  # noqa: BLE001 - the one place that turns them into lines
            report_failure(exc)


def stdout_reader_gone() -> bool:
    """Whether standard output is a pipe or socket whose reading end is closed
    (poll reports an error on it), so that a BrokenPipeError is that and not a
    failure of some other pipe (a worker's)."""
    import select

    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return False


class FiniteFloat(click.ParamType):
    """A float option that refuses inf and nan (they would run forever)."""

    name = "number"

    def convert(self, value, param, ctx):
        if isinstance(value, float) and math.isfinite(value):
            return value
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(f"{quoted(value)} is not a number", param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value} is not a finite number", param, ctx)
        return number


NUMBER = FiniteFloat()
SEED = click.IntRange(0, 2 ** 63 - 1)
def generator_option(default: str | None, more: str = ""):
    """--generator: the packing generator's version (`generate.GENERATORS`,
    kept equal by tests/test_fire.py; not imported here, so that `--help`
    starts without Numba)."""
    return click.option("--generator", type=click.Choice(["1", "2"]), default=default,
                        show_default=default is not None,
                        help="the packing generator's version: 2 places the spheres at size "
                             "and relaxes them by FIRE; 1 (every packing before 2026-12-25) "
                             "grows them in the damped DEM, about 5 times slower" + more)


no_limits_option = click.option(
    "--no-limits", is_flag=True,
    help="lift the limits on a run's particles (1e7) and steps (1e8) and a study's runs "
         "(1e5) (README, Bad input)")


def limits_of(no_limits: bool):
    from .config.limits import DEFAULT_LIMITS, NO_LIMITS

    return NO_LIMITS if no_limits else DEFAULT_LIMITS


def check_out_file(path: str, option: str = "--out") -> None:
    """Refuse an output file that could not be written, before any work."""
    from .store.runfile import folder_problem

    p = Path(path)
    if p.is_dir():
        fail(f"{option} {path}: is a folder; give a file name")
    problem = folder_problem(p.parent)
    if problem:
        fail(f"{option} {path}: {problem}")


def check_results_folder(results: Path, what: str) -> None:
    """Refuse a results folder that could not be written (it or, when it does
    not exist yet, the folder it would be made in)."""
    from .store.runfile import folder_problem

    existing = Path(results)
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    for folder in (existing, Path(results) / "runs"):
        problem = folder_problem(folder) if folder.exists() else None
        if problem:
            fail(f"{what} {results}: {problem}")


@click.group(cls=Main, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="dem-size",
                      message=f"%(prog)s %(version)s (model {MODEL_VERSION})")
def main() -> None:
    """DEM batch studies of size effects in concrete cylinders under compression.

    \b
    Examples:
      dem-size material                           # the default concrete, resolved
      dem-size material --set bonds.mm.modulus_gpa=35
    """


@main.command()
@material_options(set_help="a key, dotted for nested ones")
def material(material_path, overrides):
    """Check a material file and print it, overrides applied, as the runs see it.

    \b
    Example:
      dem-size material --material my.yaml --set numerics.dt_safety=0.4
    """
    mat = load_material_or_fail(material_path, overrides)
    click.echo(f"# {mat.source}" + (f" with --set {' '.join(overrides)}" if overrides else ""))
    click.echo(mat.to_yaml(), nl=False)


@main.command()
@click.option("--diameter-mm", type=NUMBER, required=True, help="cylinder diameter [mm]")
@click.option("--aspect-ratio", type=NUMBER, required=True, help="height / diameter")
@click.option("--seed", type=SEED, default=0, show_default=True, help="packing seed")
@click.option("--preparation", type=click.Choice(["cast", "cored"]), default="cast",
              show_default=True, help="cast: packed in its mould; cored: cut from a larger "
                                      "packing")
@generator_option("2")
@material_options("material YAML whose grading is used")
@click.option("--out", type=click.Path(dir_okay=False), required=True,
              help="packing CSV to write (x,y,z,radius,phase in metres)")
@click.option("--cache-dir", type=click.Path(file_okay=False),
              help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache/dem-size)")
@no_limits_option
def pack(diameter_mm, aspect_ratio, seed, preparation, generator, material_path, overrides, out,
         cache_dir, no_limits):
    """Make (or take from the cache) a dense random packing of a cylinder.

    \b
    Example:
      dem-size pack --diameter-mm 50 --aspect-ratio 2 --seed 1 --out d50.csv
    """
    from .config import ConfigError
    from .config.limits import check_run
    from .specimen.cache import cached_packing, describe
    from .specimen.generate import CAST, coring_mould, expected_particles
    from .specimen.packing import write_packing_csv

    if not diameter_mm > 0:
        fail(f"--diameter-mm must be > 0, got {diameter_mm}")
    if not aspect_ratio > 0:
        fail(f"--aspect-ratio must be > 0, got {aspect_ratio}")
    check_out_file(out)
    mat = load_material_or_fail(material_path, overrides)
    d = diameter_mm * 1e-3
    size = (d, aspect_ratio * d)
    if preparation != CAST:  # the larger mould it is cut from
        size = coring_mould(*size, mat.grading())[:2]
    try:
        check_run(expected_particles(*size, mat.grading()), 0,
                  f"a D {diameter_mm:g} mm x H {aspect_ratio * diameter_mm:g} mm packing",
                  ("--diameter-mm", "--transits"), limits_of(no_limits))
    except ConfigError as exc:
        fail(str(exc))
    packing, record = cached_packing(d, aspect_ratio * d, mat.grading(), seed, cache_dir,
                                     preparation=preparation, generator=generator)
    write_packing_csv(packing, out)
    click.echo(f"{out}: {describe(record['report'])}")


@main.command()
@click.argument("study_file", type=click.Path(dir_okay=False))
@click.option("--workers", type=int, help="runs at a time (default: the cores, as `run`)")
@click.option("--remeasure", is_flag=True,
              help="measure this machine's throughput again (it is measured once and cached)")
@click.option("--cache-dir", type=click.Path(file_okay=False),
              help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache/dem-size)")
@click.option("--out", type=click.Path(file_okay=False),
              help="results folder whose done and failed runs `run` would skip (default: "
                   "results/<name> of the study, as `run`): the time of the runs left there "
                   "is printed too (by default only where it holds any)")
@no_limits_option
def plan(study_file, workers, remeasure, cache_dir, out, no_limits):
    """List the runs a study expands into, with their estimated cost and the
    wall time on this machine (from its throughput, measured once in a few
    seconds and cached; README, Running a study: How long it takes). Where its
    results folder holds done or failed runs, the runs left and their time too.

    \b
    Example:
      dem-size plan studies/quick.yaml
    """
    from .batch.estimate import machine_throughput, run_estimates, study_makespan
    from .batch.runner import cores, results_folder

    if workers is not None and workers < 1:
        fail(f"--workers must be >= 1, got {workers}")
    study = load_study_or_fail(study_file, no_limits)
    try:
        throughput, fresh = machine_throughput(
            remeasure, measure=_measure_with_note)
    except ValueError as exc:
        fail(str(exc))
    ordered = run_estimates(study, throughput, cache_dir)
    estimates = {e.spec: e for e in ordered}
    click.echo(f"study '{study.name}': {len(study.runs)} runs, material {study.material.source}")
    confined = any(run.confinement_mpa for run in study.runs)
    click.echo(f"{'run_id':16}  {'diameter_mm':>11} {'aspect_ratio':>12} {'height_mm':>9} "
               f"{'preparation':>11} {'end_friction':>12} "
               + (f"{'confinement_mpa':>15} " if confined else "")
               + f"{'seed':>4} {'particles':>9} {'steps':>8} {'est_min':>7}")
    total = 0
    for run in study.runs:
        e = estimates[run]
        total += e.particles * e.steps
        click.echo(f"{run.run_id(study.material):16}  {run.diameter_mm:11.1f} "
                   f"{run.aspect_ratio:12.2f} {run.height_mm:9.1f} {run.preparation:>11} "
                   f"{str(run.end_friction):>12} "
                   + (f"{run.confinement_mpa:15g} " if confined else "")
                   + f"{run.seed:4d} {e.particles:9d} {e.steps:8d} {e.seconds / 60:7.1f}")
    k = max(1, min(workers or cores(), len(study.runs)))
    hours = study_makespan(ordered, k) / 3600
    packing = sum(e.packing_s for e in estimates.values()) / 3600
    click.echo(f"about {total / 1e9:.2f} G particle-steps in all: about {hours:.1f} h on {k} "
               f"core{'s' if k > 1 else ''}" + (f" ({hours * 60:.0f} min)" if hours < 1 else ""))
    click.echo(f"  (from {throughput.particle_steps_per_s / 1e6:.2f} M particle-steps/s on one "
               f"thread, {throughput.note()}{', now' if fresh else ''}; packings not yet cached "
               f"add {packing:.2f} h of work; --remeasure to measure again)")
    runs_left_line(study, results_folder(study, out), throughput, workers, cache_dir,
                   always=out is not None)


def runs_left_line(study, results: Path, throughput, workers: int | None, cache_dir,
                   always: bool) -> None:
    """`plan`'s line on the runs `run` would still do in ``results`` (as its
    `_Study.to_do`: a run file there is done, a failed one is skipped), printed
    where it holds any, or ``always``. A run file that cannot be read counts as
    done here (`run` moves it aside and runs it again)."""
    import dataclasses

    from .batch.estimate import run_estimates, study_makespan
    from .batch.runner import cores
    from .store.folder import failed_path, run_path

    ids = {r: r.run_id(study.material) for r in study.runs}
    done = {r for r in study.runs if run_path(results, ids[r]).exists()}
    failed = {r for r in study.runs if r not in done and failed_path(results, ids[r]).exists()}
    if not (done or failed or always):
        return
    left = [r for r in study.runs if r not in done and r not in failed]
    rest = run_estimates(dataclasses.replace(study, runs=tuple(left)), throughput, cache_dir)
    k = max(1, min(workers or cores(), len(left) or 1))
    hours = study_makespan(rest, k) / 3600 if rest else 0.0
    click.echo(f"{results}: {len(done)} done"
               + (f", {len(failed)} failed (`run --retry-failed` runs them again)"
                  if failed else "")
               + f"; the {len(left)} left: about "
               f"{sum(e.particles * e.steps for e in rest) / 1e9:.2f} G particle-steps, "
               f"about {hours:.1f} h on {k} core{'s' if k > 1 else ''}"
               + (f" ({hours * 60:.0f} min)" if hours < 1 else ""))


def _measure_with_note():
    """`batch.estimate.measure_throughput`, saying so on stderr (it takes seconds)."""
    from .batch.estimate import measure_throughput

    click.echo("measuring this machine's throughput once (a few seconds)...", err=True)
    return measure_throughput()


@main.command()
@click.argument("study_file", type=click.Path(dir_okay=False))
@click.option("--out", type=click.Path(file_okay=False),
              help="results folder (default: results/<name> of the study)")
@click.option("--workers", type=int, help="runs at a time (default: cores / threads per run)")
@click.option("--threads-per-run", type=int, default=1, show_default=True,
              help="Numba threads of each run")
@click.option("--scheduler", metavar="ADDRESS",
              help="run on a Dask cluster: tcp://HOST:PORT, or 'local-dask' for a local one "
                   "(needs the [cluster] extra); default: a local process pool")
@click.option("--retry-failed", is_flag=True, help="run again the runs that failed before")
@click.option("--wait", is_flag=True,
              help="if another dem-size run writes the folder, wait for it instead of refusing")
@click.option("--quiet", is_flag=True, help="print nothing but errors (for cron); see run.log")
@click.option("--cache-dir", type=click.Path(file_okay=False),
              help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache/dem-size)")
@no_limits_option
def run(study_file, out, workers, threads_per_run, scheduler, retry_failed, wait, quiet,
        cache_dir, no_limits):
    """Run a study: every run not yet done, in parallel, into its results folder.

    Completed runs are kept whatever happens (Ctrl-C, kill, a crash); the same
    command again runs only what is left. Exit status: 0 when every run of the
    study is done, 1 when some failed, 2 for a bad study file, 3 when another
    dem-size run holds the results folder, 130 / 143 when interrupted.

    \b
    Examples:
      dem-size run studies/quick.yaml
      dem-size run studies/size_effect.yaml --quiet          # from cron
      dem-size run studies/size_effect.yaml --retry-failed
      dem-size run studies/size_effect.yaml --scheduler tcp://10.0.0.5:8786
    """
    from .batch.lock import FolderLocked
    from .batch.runner import (EXIT_FAILED, EXIT_LOCKED, ClusterLost, Interrupted, RunOptions,
                               results_folder, run_study)

    if workers is not None and workers < 1:
        fail(f"--workers must be >= 1, got {workers}")
    if threads_per_run < 1:
        fail(f"--threads-per-run must be >= 1, got {threads_per_run}")
    if scheduler and scheduler != "local-dask" and "://" not in scheduler:
        fail(f"--scheduler must be tcp://HOST:PORT or 'local-dask', got {quoted(scheduler)}")
    if scheduler:
        try:
            import distributed  # noqa: F401
        except ImportError:
            fail("--scheduler needs Dask: pip install 'dem-size[cluster]'")
    study = load_study_or_fail(study_file, no_limits)
    check_results_folder(results_folder(study, out), "results folder")
    options = RunOptions(out=out, workers=workers, threads_per_run=threads_per_run,
                         scheduler=scheduler, retry_failed=retry_failed, wait=wait, quiet=quiet,
                         cache_dir=cache_dir)
    try:
        outcome = run_study(study, options)
    except FolderLocked as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_LOCKED)
    except Interrupted as exc:
        click.echo(f"stopped by {exc}: completed runs are kept; run the same command to "
                   "finish the rest", err=True)
        sys.exit(exc.exit_code)
    except ClusterLost as exc:
        click.echo(f"error: {exc}; completed runs are kept, the others are missing: run the "
                   "same command again when the cluster is back", err=True)
        sys.exit(EXIT_FAILED)
    s = outcome.summary
    text = (f"{outcome.results}: {s['done']} of {outcome.planned} runs done, {s['failed']} failed"
            + (f", {s['missing']} missing" if s["missing"] else "")
            + f" -> {outcome.results / 'summary.csv'}")
    if outcome.exit_code or not quiet:
        click.echo(text, err=bool(outcome.exit_code))
    if s["failed"] and not retry_failed:
        click.echo(f"see {outcome.results / 'runs'}/*.failed.json; --retry-failed runs them "
                   "again", err=True)
    sys.exit(outcome.exit_code)


@main.command()
@click.argument("results_dir", type=click.Path(file_okay=False))
def collect(results_dir):
    """Rebuild a results folder's summary.csv (and .parquet) from its run files.

    \b
    Example:
      dem-size collect results/quick
    """
    from .batch.lock import FolderLocked, StudyLock
    from .batch.runner import EXIT_LOCKED
    from .store.folder import ResultsError, runs_dir
    from .store.summary import counts, write_summary

    results = Path(results_dir)
    if not results.is_dir():
        fail(f"{results_dir}: no such results folder")
    runs = runs_dir(results)
    if not (results / "plan.json").is_file() and not (
            runs.is_dir() and (any(runs.glob("*.h5")) or any(runs.glob("*.failed.json")))):
        fail(f"{results_dir}: not a results folder (no plan.json, no run files in {runs})")
    check_results_folder(results, "results folder")
    lock = results / ".lock"
    made_lock = not lock.exists()
    try:
        with StudyLock(results):
            try:
                table = write_summary(results_dir)
            except ResultsError:
                if made_lock:  # a folder it refuses keeps no trace of it
                    lock.unlink(missing_ok=True)
                raise
    except ResultsError as exc:
        fail(str(exc))
    except FolderLocked as exc:
        click.echo(f"error: {exc}; it keeps summary.csv up to date itself", err=True)
        sys.exit(EXIT_LOCKED)
    c = counts(table)
    click.echo(f"{results_dir}/summary.csv: {len(table)} runs, {c['done']} done, "
               f"{c['failed']} failed, {c['missing']} missing")


@main.command()
@click.argument("sources", nargs=-1, required=True, type=click.Path())
@click.option("--run", "run_id", help="run whose crack pattern is drawn (default: the first "
              "done run with a run file)")
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              help="folder to write report.md and report/ into; needed for several sources "
              "or a summary CSV")
@click.option("--title", help="the page's title (default: 'Study' and the study's name, "
              "else the --out folder's name)")
def report(sources, run_id, out_dir, title):
    """Write the table per group, the figures and report.md of a results folder
    (into it and its report/ folder), or of one run file (into X_report/).

    Several sources (results folders, summary CSVs such as a results folder's
    summary.csv kept apart from its run files, run files) are reported as one
    study into --out: one row per run id, a done run with its file first; a run
    known only by its summary row counts in the tables and analyses, without a
    curve.

    \b
    Examples:
      dem-size report results/quick
      dem-size report results/quick/runs/0123456789abcdef.h5
      dem-size report results/part1 results/part2 old/summary.csv --out results/all \\
          --title "Size effect, 50-100 mm"
    """
    from .store.folder import ResultsError
    from .report import build_report
    from .report.page import describe
    from .report.table import format_table
    from .store.runfile import RunFileError

    try:
        rep = build_report(list(sources) if len(sources) > 1 else sources[0], run_id,
                           out=out_dir, title=title)
    except (ResultsError, RunFileError) as exc:
        fail(str(exc))
    except OSError as exc:  # an unreadable run file
        fail(f"{exc.filename}: {exc.strerror or exc}" if getattr(exc, "filename", None)
             else f"{' '.join(sources)}: {exc}")
    click.echo(format_table(rep.groups))
    click.echo(describe(rep))


@main.command("export-vtk")
@click.argument("run_file", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="folder for particles.vtu and broken_bonds.vtu")
def export_vtk(run_file, out_dir):
    """Write a run's particles (radius, phase, displacement, damage) and broken
    bonds (mode, family, step) as VTK files for ParaView.

    \b
    Example:
      dem-size export-vtk results/quick/runs/0123456789abcdef.h5 --out vtk/
    """
    from .report import ExportError
    from .report import export_vtk as export

    if not Path(run_file).is_file():
        fail(f"{run_file}: no such run file")
    try:
        paths = export(run_file, out_dir)
    except (ExportError, OSError, KeyError) as exc:
        fail(f"{run_file}: {exc}" if str(run_file) not in str(exc) else str(exc))
    for p in paths:
        click.echo(f"wrote {p}")


@main.command()
@click.option("--target-peak-stress-mpa", type=NUMBER, required=True,
              help="compressive strength to reach [MPa]")
@click.option("--target-modulus-gpa", type=NUMBER, required=True,
              help="chord modulus (ASTM C469) to reach [GPa]")
@click.option("--target-peak-strain", type=NUMBER,
              help="strain at the peak to reach, read where --peak-strain-on says "
                   "(default: left as it comes)")
@click.option("--peak-strain-on", type=click.Choice(["gauge", "platens"]), default="gauge",
              show_default=True,
              help="where the peak strain is read: the gauge length in the middle of the "
                   "height (summary.csv's peak_gauge_strain, as a laboratory and the chord "
                   "modulus read it) or the platens' approach over the height (peak_strain)")
@click.option("--diameter-mm", type=NUMBER, default=100.0, show_default=True,
              help="diameter of the calibration cylinder [mm]")
@click.option("--aspect-ratio", type=NUMBER, default=2.0, show_default=True,
              help="height / diameter")
@click.option("--end-friction", default="0.2", show_default=True,
              help="platen friction of the calibration test (0.2: steel platens)")
@click.option("--seed", type=SEED, default=0, show_default=True, help="packing seed")
@generator_option("2", "; the default concrete was calibrated on version 1's packings")
@click.option("--transits", type=NUMBER, default=240.0, show_default=True,
              help="P-wave transits of the specimen up to the expected peak")
@click.option("--max-runs", type=int, default=8, show_default=True, help="run budget")
@material_options("material YAML to start from", "a material key of the start")
@click.option("--out", type=click.Path(dir_okay=False), required=True,
              help="calibrated material YAML to write (the start's comments are kept)")
@click.option("--threads", type=int, default=None,
              help="Numba threads (default: one, or the free cores where a start-up "
                   "probe of the run finds them faster; see README, Speed)")
@click.option("--cache-dir", type=click.Path(file_okay=False), help="packing cache")
@no_limits_option
def calibrate(target_peak_stress_mpa, target_modulus_gpa, target_peak_strain, peak_strain_on,
              diameter_mm, aspect_ratio, end_friction, seed, generator, transits, max_runs,
              material_path, overrides, out, threads, cache_dir, no_limits):
    """Fit a material's bond moduli, strengths and moment factor to a concrete.

    Runs one cylinder a few times: the stiffnesses are scaled for the modulus,
    the bond strengths for the peak stress and the bonds' moment factor for the peak strain
    (see dem_size/experiment/calibrate.py); stops when all are within 2 % (peak
    stress), 5 % (modulus) and 5 % (peak strain), or after --max-runs.

    \b
    Example:
      dem-size calibrate --target-peak-stress-mpa 40 --target-modulus-gpa 30 \\
          --target-peak-strain 0.0022 --out my-concrete.yaml
    """
    from .config import ConfigError
    from .core import InstabilityError
    from .experiment.calibrate import Targets, calibrate as fit, write_calibrated
    from .specimen.cache import cached_packing

    mu = end_friction_or_fail(end_friction)
    for name, value in (("--target-peak-stress-mpa", target_peak_stress_mpa),
                        ("--target-modulus-gpa", target_modulus_gpa),
                        ("--diameter-mm", diameter_mm), ("--aspect-ratio", aspect_ratio),
                        ("--transits", transits)):
        if not value > 0:
            fail(f"{name} must be > 0, got {value}")
    if target_peak_strain is not None and not 0 < target_peak_strain < 0.1:
        fail(f"--target-peak-strain must be in (0, 0.1), got {target_peak_strain}")
    if max_runs < 1:
        fail(f"--max-runs must be >= 1, got {max_runs}")
    check_out_file(out)
    base = load_material_or_fail(material_path, overrides)
    try:
        check_specimen_request(base, diameter_mm, aspect_ratio, transits, no_limits,
                               end_friction=mu)
    except ConfigError as exc:
        fail(str(exc))
    targets = Targets(target_peak_stress_mpa, target_modulus_gpa, target_peak_strain,
                      peak_strain_on=peak_strain_on)
    d = diameter_mm * 1e-3
    packing, _ = cached_packing(d, aspect_ratio * d, base.grading(), seed, cache_dir,
                                threads=threads, generator=generator)
    specimen = (f"a {diameter_mm:g} x {aspect_ratio * diameter_mm:g} mm cylinder "
                f"({len(packing)} particles, seed {seed}, packing generator {generator}), "
                f"end friction {end_friction}")
    click.echo(f"calibrating {base.source} on {specimen}")
    strain_column = f"peak_strain ({peak_strain_on})"
    width = len(strain_column)
    click.echo(f"{'run':>3} {'peak_stress_mpa':>15} {'modulus_gpa':>11} {strain_column} "
               f"{'E_b mm [GPa]':>12} {'sigma_t mm [MPa]':>16} {'moment factor':>13} {'wall_s':>7}")

    def show(run):
        v = run.values
        click.echo(f"{run.run:3d} {run.peak_stress_mpa:15.2f} {run.modulus_gpa:11.2f} "
                   f"{run.peak_strain:{width}.5f} {v['bonds.mm.modulus_gpa']:12.4g} "
                   f"{v['bonds.mm.tensile_strength_mpa']:16.4g} "
                   f"{v['bonds.mm.moment_factor']:13.4g} {run.wall_s:7.1f}")

    try:
        result = fit(base, targets, packing, d, mu, transits, max_runs, threads, report=show,
                     seed=seed)
    except (ConfigError, InstabilityError) as exc:
        fail(str(exc))
    for note in result.notes:
        click.echo(note)
    path = write_calibrated(Path(out), base, result, targets, specimen)
    best = result.runs[result.best]
    click.echo(f"{path}: {'converged' if result.converged else 'NOT converged'} after "
               f"{len(result.runs)} runs; run {best.run}: peak {best.peak_stress_mpa:.2f} MPa, "
               f"modulus {best.modulus_gpa:.2f} GPa, peak strain {best.peak_strain:.5f} "
               f"({peak_strain_on})")
    sys.exit(0 if result.converged else 1)


def check_specimen_request(mat, diameter_mm: float, aspect_ratio: float, transits: float,
                           no_limits: bool, preparation: str = "cast", *,
                           end_friction: float) -> None:
    """A cylinder that the grading can fill (at least MIN_SIZE_PER_AGGREGATE
    largest aggregates across and high, as in a study) and within the limits."""
    from .config.limits import check_run
    from .config.study import RunSpec, check_specimen_size, estimated_cost, packing_particles

    check_specimen_size(diameter_mm, aspect_ratio, mat, ("--diameter-mm", "--aspect-ratio"))
    run = RunSpec(diameter_mm, aspect_ratio, end_friction, 0, transits, preparation=preparation)
    n, steps = estimated_cost(run, mat)
    check_run(n, steps, f"a D {diameter_mm:g} mm x H {diameter_mm * aspect_ratio:g} mm run",
              ("--diameter-mm", "--transits"), limits_of(no_limits))
    if preparation != "cast":  # the larger packing it is cut from
        check_run(packing_particles(run, mat), 0, f"the packing a D {diameter_mm:g} mm x H "
                  f"{diameter_mm * aspect_ratio:g} mm specimen is cored from",
                  ("--diameter-mm", "--transits"), limits_of(no_limits))
@main.command()
@click.option("--diameter-mm", type=NUMBER, help="cylinder diameter [mm] (made from the grading)")
@click.option("--aspect-ratio", type=NUMBER, help="height / diameter")
@click.option("--end-friction", default="0.2", show_default=True,
              help="platen friction coefficient, 0 = frictionless, or 'fixed' (no slip)")
@material_options()
@click.option("--packing", "packing_path", type=click.Path(dir_okay=False),
              help="use this packing CSV (x,y,z,radius,phase in metres) instead of making one")
@click.option("--seed", type=SEED, default=0, show_default=True, help="packing seed")
@click.option("--preparation", type=click.Choice(["cast", "cored"]), default="cast",
              show_default=True, help="cast: packed in its mould; cored: cut from a larger "
                                      "packing, its sawn ends capped (docs/model.md)")
@generator_option(None, " (default 2; not with --packing FILE)")
@click.option("--transits", type=NUMBER, default=240.0, show_default=True,
              help="P-wave transits of the specimen up to the expected peak")
@click.option("--elastic-rate-factor", type=NUMBER, default=4.0, show_default=True,
              help="the platens move this many times faster until the first bond breaks "
                   "(compression; 1 = off); with --rate adaptive, the most they ever move")
@click.option("--rate", type=click.Choice(["fixed", "adaptive"]), default="fixed",
              show_default=True,
              help="fixed: the platens at --transits (and --elastic-rate-factor); adaptive: "
                   "as fast as the specimen stays within the material's "
                   "numerics.unbalanced_force_tolerance (BENCHMARKS.md, Adaptive loading)")
@click.option("--gauge-length-ratio", type=NUMBER, default=0.5, show_default=True,
              help="the axial strain gauge spans this share of the height, centred on "
                   "mid-height, in (0, 1]")
@click.option("--loading", "test", type=click.Choice(["compression", "tension", "triaxial"]),
              default="compression", show_default=True,
              help="compression between the platens; direct tension with the end "
                   "particles held by them (--end-friction is then unused); or triaxial: "
                   "compression under the lateral pressure --confinement-mpa")
@click.option("--confinement-mpa", type=NUMBER, default=None,
              help="the lateral pressure of --loading triaxial [MPa], > 0 (a membrane on "
                   "the lateral surface; docs/model.md, The triaxial test)")
@click.option("--threads", type=int, default=None,
              help="Numba threads (default: one, or the free cores where a start-up "
                   "probe of the run finds them faster; see README, Speed)")
@click.option("--out", type=click.Path(dir_okay=False), required=True, help="run file (.h5)")
@click.option("--cache-dir", type=click.Path(file_okay=False), help="packing cache")
@click.option("--quiet", is_flag=True, help="no progress display")
@no_limits_option
def simulate(diameter_mm, aspect_ratio, end_friction, material_path, overrides, packing_path,
             seed, preparation, generator, transits, elastic_rate_factor, rate,
             gauge_length_ratio, test, confinement_mpa, threads, out, cache_dir, quiet,
             no_limits):
    """Compress one cylinder to failure and write its run file.

    \b
    Example:
      dem-size simulate --diameter-mm 50 --aspect-ratio 2 --end-friction 0.2 --out run.h5
    """
    from .batch.execute import capped, run_config, specimen_attrs
    from .config import ConfigError
    from .config.limits import check_run
    from .config.loading import Loading
    from .config.study import STEP_FACTOR_ASPECT, estimated_steps, step_factor
    from .core import InstabilityError
    from .experiment.compression import run_compression
    from .experiment.tension import run_tension, tension_loading
    from .experiment.triaxial import triaxial_loading
    from .specimen.cache import cached_packing
    from .specimen.packing import PackingError, check_specimen, read_packing_csv
    from .store.runfile import ResultError, summary_line, write_run

    mu = end_friction_or_fail(end_friction)
    if packing_path is None and (diameter_mm is None or aspect_ratio is None):
        fail("give --diameter-mm and --aspect-ratio, or --packing FILE")
    if packing_path and preparation != "cast":
        fail("--preparation makes the packing from the grading; it cannot be used with "
             "--packing FILE")
    if packing_path and generator is not None:
        fail("--generator makes the packing from the grading; it cannot be used with "
             "--packing FILE")
    if generator is None:
        from .specimen.generate import GENERATOR_VERSION
        generator = GENERATOR_VERSION
    if diameter_mm is not None and not diameter_mm > 0:
        fail(f"--diameter-mm must be > 0, got {diameter_mm}")
    if aspect_ratio is not None and not aspect_ratio > 0:
        fail(f"--aspect-ratio must be > 0, got {aspect_ratio}")
    if not transits > 0:
        fail(f"--transits must be > 0, got {transits}")
    if not elastic_rate_factor >= 1:
        fail(f"--elastic-rate-factor must be >= 1, got {elastic_rate_factor}")
    if not 0 < gauge_length_ratio <= 1:
        fail(f"--gauge-length-ratio must be in (0, 1] (a share of the height), "
             f"got {gauge_length_ratio}")
    if test == "triaxial":
        if confinement_mpa is None:
            fail("--loading triaxial needs --confinement-mpa P (the lateral pressure, MPa)")
        if not confinement_mpa > 0:
            fail(f"--confinement-mpa must be > 0 (MPa; 0 is --loading compression), "
                 f"got {confinement_mpa:g}")
        if preparation != "cast":
            fail("--loading triaxial loads the ends by the platens: it needs --preparation "
                 "cast (the capped ends of a cored specimen are not platens)")
    elif confinement_mpa is not None:
        fail("--confinement-mpa is the pressure of --loading triaxial; give that too")
    check_out_file(out)
    mat = load_material_or_fail(material_path, overrides)
    try:
        prm = mat.model_parameters()
        packing_report = {}
        t_packing = time.perf_counter()
        if packing_path:
            packing = read_packing_csv(packing_path)
            check_specimen(packing, str(packing_path))
            lo, hi = packing.bounds_z()
            # its aspect ratio is not known before the run measures its diameter:
            # the table's most (H/D 1) at this friction
            check_run(len(packing), estimated_steps(hi - lo, transits, mat)
                      * step_factor(STEP_FACTOR_ASPECT[0], mu),
                      f"a run of this {len(packing)}-particle packing",
                      (str(packing_path), "--transits"), limits_of(no_limits))
            packing = packing.sorted_spatially()
            source = str(packing_path)
            packing_report["generator"] = "file"  # not made here: no generator of ours
        else:
            check_specimen_request(mat, diameter_mm, aspect_ratio, transits, no_limits,
                                   preparation, end_friction=mu)
            d = diameter_mm * 1e-3
            packing, record = cached_packing(d, aspect_ratio * d, mat.grading(), seed, cache_dir,
                                             threads=threads, preparation=preparation,
                                             generator=generator)
            source = record["file"]
            packing_report = {f"packing_{k}": v for k, v in record["report"].items()}
            packing_report["generator"] = generator
        packing_report["time_packing_s"] = time.perf_counter() - t_packing
    except (ConfigError, PackingError) as exc:
        fail(str(exc))
    progress = not quiet and sys.stderr.isatty()
    diameter = None if packing_path else diameter_mm * 1e-3
    try:
        if test == "tension":
            loading = tension_loading(transits_to_peak=transits,
                                      gauge_length_ratio=gauge_length_ratio, rate=rate)
            result = run_tension(packing, prm, loading, threads=threads, diameter=diameter,
                                 seed=seed)
        elif test == "triaxial":
            loading = triaxial_loading(confinement_mpa, end_friction=mu,
                                       transits_to_peak=transits,
                                       elastic_rate_factor=elastic_rate_factor,
                                       gauge_length_ratio=gauge_length_ratio, rate=rate)
            result = run_compression(packing, prm, loading, threads=threads, progress=progress,
                                     diameter=diameter, seed=seed)
        else:
            loading = Loading(end_friction=mu, transits_to_peak=transits,
                              elastic_rate_factor=elastic_rate_factor,
                              gauge_length_ratio=gauge_length_ratio, rate=rate)
            result = run_compression(packing, prm, loading, threads=threads, progress=progress,
                                     diameter=diameter, seed=seed,
                                     capped=capped(preparation))
    except (InstabilityError, ValueError) as exc:
        fail(str(exc))
    config = run_config(mat, {"diameter_mm": diameter_mm, "aspect_ratio": aspect_ratio,
                              "preparation": preparation,
                              "generator": packing_report["generator"], "packing": source,
                              "seed": seed},
                        loading, test=test)
    result.attrs.update(packing_report)
    if packing_path:  # over the packing's own extent
        result.attrs.update(specimen_attrs(packing, result.attrs["diameter_mm"] * 1e-3,
                                           None, mat, preparation))
    else:
        result.attrs.update(specimen_attrs(packing, diameter, diameter * aspect_ratio, mat,
                                           preparation))
    try:
        write_run(out, result, config, seed)
    except ResultError as exc:
        fail(str(exc))
    click.echo(f"{out}: {summary_line(result.attrs)}")


if __name__ == "__main__":
    main()
