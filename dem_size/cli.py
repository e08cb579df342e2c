"""The `dem-size` command line."""

from __future__ import annotations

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


if __name__ == "__main__":
    main()
