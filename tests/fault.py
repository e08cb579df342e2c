"""Fault injection for the runner tests: a run function that kills its own
worker process for the runs with fixed ends (imported by the spawned workers,
which get the tests' sys.path)."""

import os
import signal

from dem_size.batch.execute import execute_run


def execute_or_die(task):
    if task.spec.end_friction == "fixed":
        os.kill(os.getpid(), signal.SIGKILL)
    return execute_run(task)
