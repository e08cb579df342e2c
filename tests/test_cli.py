from click.testing import CliRunner

from dem_size import __version__
from dem_size.cli import main


def test_version():
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0
    assert __version__ in result.output
