"""The `dem-size` command line."""

from __future__ import annotations

import math
import sys

import click

from . import MODEL_VERSION, __version__


def fail(message: str) -> None:
    """Print a configuration or input error and exit with status 2."""
    click.echo(f"error: {message}", err=True)
    sys.exit(2)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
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
@click.option("--material", "material_path", type=click.Path(dir_okay=False),
              help="material YAML (default: configs/concrete.yaml)")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="override a key, dotted for nested ones (repeatable)")
def material(material_path, overrides):
    """Check a material file and print it, overrides applied, as the runs see it.

    \b
    Example:
      dem-size material --material my.yaml --set numerics.dt_safety=0.4
    """
    from .config import ConfigError, load_material, parse_set

    try:
        sets = dict(parse_set(item) for item in overrides)
        mat = load_material(material_path, sets)
    except ConfigError as exc:
        fail(str(exc))
    click.echo(f"# {mat.source}" + (f" with --set {' '.join(overrides)}" if overrides else ""))
    click.echo(mat.to_yaml(), nl=False)


@main.command()
@click.option("--diameter-mm", type=float, required=True, help="cylinder diameter [mm]")
@click.option("--aspect-ratio", type=float, required=True, help="height / diameter")
@click.option("--seed", type=int, default=0, show_default=True, help="packing seed")
@click.option("--material", "material_path", type=click.Path(dir_okay=False),
              help="material YAML whose grading is used (default: configs/concrete.yaml)")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="override a material key (repeatable)")
@click.option("--out", type=click.Path(dir_okay=False), required=True,
              help="packing CSV to write (x,y,z,radius,phase in metres)")
@click.option("--cache-dir", type=click.Path(file_okay=False),
              help="packing cache (default: $DEM_SIZE_CACHE or ~/.cache/dem-size)")
def pack(diameter_mm, aspect_ratio, seed, material_path, overrides, out, cache_dir):
    """Make (or take from the cache) a dense random packing of a cylinder.

    \b
    Example:
      dem-size pack --diameter-mm 50 --aspect-ratio 2 --seed 1 --out d50.csv
    """
    from .config import ConfigError, load_material, parse_set
    from .specimen.cache import cached_packing, describe
    from .specimen.packing import write_packing_csv

    if not diameter_mm > 0:
        fail(f"--diameter-mm must be > 0, got {diameter_mm}")
    if not aspect_ratio > 0:
        fail(f"--aspect-ratio must be > 0, got {aspect_ratio}")
    try:
        mat = load_material(material_path, dict(parse_set(item) for item in overrides))
    except ConfigError as exc:
        fail(str(exc))
    d = diameter_mm * 1e-3
    packing, record = cached_packing(d, aspect_ratio * d, mat.grading(), seed, cache_dir)
    write_packing_csv(packing, out)
    click.echo(f"{out}: {describe(record['report'])}")


@main.command()
@click.argument("study_file", type=click.Path(dir_okay=False))
def plan(study_file):
    """List the runs a study expands into, with their estimated cost.

    \b
    Example:
      dem-size plan studies/quick.yaml
    """
    from .config import ConfigError
    from .config.study import estimated_cost, load_study

    try:
        study = load_study(study_file)
    except ConfigError as exc:
        fail(str(exc))
    click.echo(f"study '{study.name}': {len(study.runs)} runs, material {study.material.source}")
    click.echo(f"{'run_id':16}  {'diameter_mm':>11} {'aspect_ratio':>12} {'height_mm':>9} "
               f"{'end_friction':>12} {'seed':>4} {'particles':>9} {'steps':>8}")
    total = 0
    for run in study.runs:
        n, steps = estimated_cost(run, study.material)
        total += n * steps
        click.echo(f"{run.run_id(study.material):16}  {run.diameter_mm:11.1f} "
                   f"{run.aspect_ratio:12.2f} {run.height_mm:9.1f} {str(run.end_friction):>12} "
                   f"{run.seed:4d} {n:9d} {steps:8d}")
    click.echo(f"about {total / 1e9:.2f} G particle-steps in all")


def parse_end_friction(text: str) -> float:
    """A number >= 0, or 'fixed' (no slip) for infinite friction."""
    if str(text).strip().lower() == "fixed":
        return math.inf
    try:
        value = float(text)
    except ValueError:
        fail(f"--end-friction must be a number >= 0 or 'fixed', got {text!r}")
    if not value >= 0 or not math.isfinite(value):
        fail(f"--end-friction must be a number >= 0 or 'fixed', got {text!r}")
    return value


@main.command()
@click.option("--diameter-mm", type=float, help="cylinder diameter [mm] (made from the grading)")
@click.option("--aspect-ratio", type=float, help="height / diameter")
@click.option("--end-friction", default="0.2", show_default=True,
              help="platen friction coefficient, 0 = frictionless, or 'fixed' (no slip)")
@click.option("--material", "material_path", type=click.Path(dir_okay=False),
              help="material YAML (default: configs/concrete.yaml)")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="override a material key (repeatable)")
@click.option("--packing", "packing_path", type=click.Path(dir_okay=False),
              help="use this packing CSV (x,y,z,radius,phase in metres) instead of making one")
@click.option("--seed", type=int, default=0, show_default=True, help="packing seed")
@click.option("--transits", type=float, default=40.0, show_default=True,
              help="P-wave transits of the specimen up to the expected peak")
@click.option("--threads", type=int, default=None, help="Numba threads (default: all cores)")
@click.option("--out", type=click.Path(dir_okay=False), required=True, help="run file (.h5)")
@click.option("--cache-dir", type=click.Path(file_okay=False), help="packing cache")
@click.option("--quiet", is_flag=True, help="no progress display")
def simulate(diameter_mm, aspect_ratio, end_friction, material_path, overrides, packing_path,
             seed, transits, threads, out, cache_dir, quiet):
    """Compress one cylinder to failure and write its run file.

    \b
    Example:
      dem-size simulate --diameter-mm 50 --aspect-ratio 2 --end-friction 0.2 --out run.h5
    """
    import yaml

    from .config import ConfigError, load_material, parse_set
    from .core import InstabilityError
    from .experiment.compression import Loading, run_compression
    from .specimen.cache import cached_packing
    from .specimen.packing import PackingError, read_packing_csv
    from .store.runfile import ResultError, summary_line, write_run

    mu = parse_end_friction(end_friction)
    if packing_path is None and (diameter_mm is None or aspect_ratio is None):
        fail("give --diameter-mm and --aspect-ratio, or --packing FILE")
    if diameter_mm is not None and not diameter_mm > 0:
        fail(f"--diameter-mm must be > 0, got {diameter_mm}")
    if aspect_ratio is not None and not aspect_ratio > 0:
        fail(f"--aspect-ratio must be > 0, got {aspect_ratio}")
    if not transits > 0:
        fail(f"--transits must be > 0, got {transits}")
    try:
        mat = load_material(material_path, dict(parse_set(item) for item in overrides))
        prm = mat.model_parameters()
        packing_report = {}
        if packing_path:
            packing = read_packing_csv(packing_path).sorted_spatially()
            source = str(packing_path)
        else:
            d = diameter_mm * 1e-3
            packing, record = cached_packing(d, aspect_ratio * d, mat.grading(), seed, cache_dir,
                                             threads=threads)
            source = record["file"]
            packing_report = {f"packing_{k}": v for k, v in record["report"].items()}
    except (ConfigError, PackingError) as exc:
        fail(str(exc))
    loading = Loading(end_friction=mu, transits_to_peak=transits)
    progress = not quiet and sys.stderr.isatty()
    try:
        result = run_compression(packing, prm, loading, threads=threads, progress=progress,
                                 diameter=None if packing_path else diameter_mm * 1e-3)
    except InstabilityError as exc:
        fail(str(exc))
    config = {"material": mat.data, "material_file": mat.source,
              "specimen": {"diameter_mm": diameter_mm, "aspect_ratio": aspect_ratio,
                           "packing": source, "seed": seed},
              "loading": {"end_friction": "fixed" if math.isinf(mu) else mu,
                          "transits_to_peak": transits,
                          "expected_peak_strain": loading.expected_peak_strain,
                          "stop_fraction": loading.stop_fraction,
                          "strain_limit": loading.strain_limit}}
    result.attrs.update(packing_report)
    try:
        write_run(out, result, yaml.safe_dump(config, sort_keys=False), seed)
    except ResultError as exc:
        fail(str(exc))
    click.echo(f"{out}: {summary_line(result.attrs)}")


if __name__ == "__main__":
    main()
