"""The `dem-size` command line."""

from __future__ import annotations

import click

from . import MODEL_VERSION, __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="dem-size",
                      message=f"%(prog)s %(version)s (model {MODEL_VERSION})")
def main() -> None:
    """DEM batch studies of size effects in concrete cylinders under compression.

    \b
    Example:
      dem-size --version
    """


if __name__ == "__main__":
    main()
