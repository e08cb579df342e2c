"""One writer per results folder: `dem-size run` holds an exclusive lock on
`<results>/.lock` for as long as it runs. The kernel drops the lock when the
process dies, however it dies, so a killed study never leaves a stale lock."""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path


class FolderLocked(RuntimeError):
    """Another `dem-size run` writes this results folder."""


class StudyLock:
    """``with StudyLock(folder, wait=False):`` -- refuse (FolderLocked) or wait
    while another process holds the folder; ``on_wait(holder)`` is called once
    before waiting, with what the holder wrote about itself."""

    def __init__(self, folder: Path, wait: bool = False, on_wait=None):
        self.path = Path(folder) / ".lock"
        self.wait = wait
        self.on_wait = on_wait
        self._file = None

    def holder(self) -> str:
        try:
            info = json.loads(self.path.read_text() or "{}")
        except (OSError, ValueError):
            return "another process"
        if not info:
            return "another process"
        return (f"pid {info.get('pid')} on {info.get('host')}, running since "
                f"{info.get('since')}: {info.get('command', '')}".rstrip(": "))

    def __enter__(self) -> StudyLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        f = open(self.path, "a+")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = self.holder()
            if not self.wait:
                f.close()
                raise FolderLocked(
                    f"{self.path.parent} is being written by another dem-size run ({holder}); "
                    "wait for it to finish, or pass --wait to start when it does") from None
            if self.on_wait:
                self.on_wait(holder)
            fcntl.flock(f, fcntl.LOCK_EX)
        f.seek(0)
        f.truncate()
        f.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                            "since": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                            "command": " ".join(sys.argv)}))
        f.flush()
        self._file = f
        return self

    def __exit__(self, *exc) -> None:
        f, self._file = self._file, None
        if f is not None:
            f.seek(0)
            f.truncate()
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()
