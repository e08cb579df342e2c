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


if __name__ == "__main__":
    main()
