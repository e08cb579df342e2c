"""The results folder of a study: its layout, its plan, and atomic writes.

A results folder holds::

    plan.json                 the study's runs, in study order (written by `run`)
    runs/<run_id>.h5          one file per completed run (`store.runfile`)
    runs/<run_id>.failed.json one file per failed run: its spec, error, traceback
    summary.csv               one row per planned run, rebuilt from the files above
    summary.parquet           the same, where pyarrow is installed (`store.summary`)
    run.log                   the log of every `dem-size run` on this folder
    report/, report.md        the report (`dem_size.report`)
    .lock                     held by the `dem-size run` writing the folder

Every file is written under a temporary name (`.NAME.tmp-PID`) in its folder,
flushed to the disk and renamed into place (`atomic_path`): a reader, a crash
or a power cut never sees half a file under its final name.
"""

from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


class ResultsError(RuntimeError):
    """A results folder that cannot be read (no runs, a broken plan)."""


def runs_dir(results: Path) -> Path:
    return Path(results) / "runs"


def run_path(results: Path, run_id: str) -> Path:
    return runs_dir(results) / f"{run_id}.h5"


def failed_path(results: Path, run_id: str) -> Path:
    return runs_dir(results) / f"{run_id}.failed.json"


def plan_path(results: Path) -> Path:
    return Path(results) / "plan.json"


def sync_path(path: Path) -> None:
    """Flush a file's data, or a folder's entries (a rename), to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary name beside ``path`` to write the file under. When the block
    ends without an error the file is flushed to the disk and renamed to
    ``path``, and the rename flushed too: a power cut leaves the old state or
    the whole file, never a named file with missing blocks. On an error the
    temporary is removed and nothing is named."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        yield tmp
        sync_path(tmp)
        os.replace(tmp, path)
        sync_path(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write a file atomically (`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(text if isinstance(text, bytes) else text.encode())


def stale_temporaries(folder: Path) -> list[Path]:
    """Temporary files (`.NAME.tmp-PID`) in a folder whose writer is dead."""
    out = []
    for p in Path(folder).glob(".*.tmp-*"):
        pid = p.name.rsplit(".tmp-", 1)[-1]
        if not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            out.append(p)
        except PermissionError:
            pass  # alive, someone else's
    return out


def write_plan(results: Path, plan: dict) -> None:
    write_atomic(plan_path(results), json.dumps(plan, indent=1) + "\n")


def read_plan(results: Path) -> dict | None:
    path = plan_path(results)
    if not path.exists():
        return None
    try:
        plan = json.loads(path.read_text())
        plan["runs"] = [dict(r) for r in plan["runs"]]
    except (ValueError, KeyError, TypeError) as exc:
        raise ResultsError(f"{path}: not a study plan ({exc}); delete it and run the study "
                           "again to rebuild it") from None
    return plan
