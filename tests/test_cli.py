import os
import sys
from pathlib import Path

from click.testing import CliRunner

from dem_size import __version__
from dem_size.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_version():
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0
    assert __version__ in result.output


def test_a_reader_that_stops_reading_ends_the_command_quietly(tmp_path):
    # `dem-size plan study.yaml | head`: the pipe's reader has gone before the
    # command writes; it stops with SIGPIPE's status (141), no traceback, no
    # "unexpected error" line, and no entry in the error log
    import subprocess

    env = dict(os.environ, DEM_SIZE_CACHE=str(tmp_path / "cache"), DEM_SIZE_THROUGHPUT="4e6")
    proc = subprocess.Popen([str(Path(sys.executable).parent / "dem-size"), "plan",
                             str(ROOT / "studies" / "quick.yaml")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert err == ""
    assert not (tmp_path / "cache" / "errors.log").exists()
