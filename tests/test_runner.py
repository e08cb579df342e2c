"""The study runner: runs done once and kept, failures recorded, one writer per
folder, a summary rebuilt from the run files, the Dask path, and a real study
killed mid-way (SIGKILL, SIGTERM, Ctrl-C) that loses nothing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from dem_size.store.folder import read_plan
from dem_size.store.summary import COLUMNS, TIME_COLUMNS, collect
from dem_size.batch.lock import FolderLocked, StudyLock
from dem_size.batch.runner import (EXIT_FAILED, EXIT_OK, RunOptions, next_run, run_study,
                                   run_threads)
from dem_size.experiment.protocol import PHASES as TEST_PHASES
from dem_size.config.study import load_study
from dem_size.specimen.cache import ARITHMETIC, cache_paths, packing_key
from dem_size.store.runfile import read_run

PHASES = ("packing", *TEST_PHASES, "writing")
MATERIAL = Path(__file__).resolve().parents[1] / "configs" / "concrete.yaml"
# small aggregates, so that a 20 mm cylinder is a specimen of about 600 particles
# a small grading, and bonds whose moments count in full: a brittle material whose
# runs stop soon after the peak (the default, ductile one goes on for 4 times longer)
SMALL = {"grading.aggregate_diameters_mm": [3, 5], "grading.mortar_diameters_mm": [1.6, 2.4],
         "bonds.mm.moment_factor": 1.0, "bonds.itz.moment_factor": 1.0}


def write_study(folder: Path, name="tiny", diameters=(20,), frictions=(0.0, 0.2),
                transits=20, overrides=None, file="study.yaml") -> Path:
    study = {"name": name, "material": str(MATERIAL), "overrides": {**SMALL, **(overrides or {})},
             "specimen": {"diameter_mm": list(diameters), "aspect_ratio": [1.0]},
             "loading": {"end_friction": list(frictions), "transits_to_peak": transits},
             "replicates": 1}
    path = folder / file
    path.write_text(yaml.safe_dump(study))
    return path


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> str:
    return str(tmp_path_factory.mktemp("packings"))


def options(out: Path, cache: str, **kw) -> RunOptions:
    return RunOptions(out=out, cache_dir=cache, quiet=kw.pop("quiet", True), **kw)


def cli(*args, timeout=300, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dem_size.cli", *args], capture_output=True,
                          text=True, timeout=timeout, **kw)


def test_runs_once_then_skips_then_runs_only_new_values(tmp_path, cache, capsys):
    out = tmp_path / "results"
    study = load_study(write_study(tmp_path))
    outcome = run_study(study, options(out, cache, workers=2, quiet=False, progress=True))
    assert outcome.exit_code == EXIT_OK and outcome.done == 2 and outcome.failed == 0
    err = capsys.readouterr().err
    assert "2/2 runs" in err and "done" in err  # the progress bar and a line per run

    table = pd.read_csv(out / "summary.csv")
    assert set(COLUMNS) <= set(table.columns)
    assert list(table["status"]) == ["done", "done"]
    assert list(table["end_friction"]) == [0.0, 0.2]
    assert list(table["run_id"]) == [s.run_id(study.material) for s in study.runs]
    for _, row in table.iterrows():
        attrs = read_run(out / row["file"])["attrs"]
        for k in ("peak_stress_mpa", "peak_strain", "modulus_gpa", "n_particles", "n_bonds",
                  "steps"):
            assert row[k] == pytest.approx(attrs[k], rel=1e-12)
        assert row["diameter_mm"] == 20.0 and row["height_mm"] == 20.0
        # where the time went: every phase recorded, in the run file and the summary
        phases = {p: attrs[f"time_{p}_s"] for p in PHASES}
        assert all(v >= 0 for v in phases.values()) and phases["loading"] > 0
        assert phases["writing"] > 0 and attrs["threads"] == 1
        # the threads a run took up mid-run from cores the study left idle: none
        # here (one force chunk at this size, where more threads cannot help)
        assert attrs["threads_granted"] == 0 and attrs["threads_granted_step"] == -1
        inside = phases["bonding"] + phases["loading"] + phases["sampling"]
        # the phases are parts of the run, and between them the most of it
        assert 0.5 * attrs["wall_s"] <= inside + phases["packing"] <= attrs["wall_s"] + 1e-6
        assert attrs["time_end_unix_s"] - attrs["time_start_unix_s"] == pytest.approx(
            attrs["wall_s"])
        for k in TIME_COLUMNS:
            assert row[k] == pytest.approx(attrs[k], rel=1e-12)
    assert pd.read_parquet(out / "summary.parquet")["run_id"].tolist() == table["run_id"].tolist()
    assert "done" in (out / "run.log").read_text()

    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.h5")}
    again = run_study(study, options(out, cache))
    assert again.exit_code == EXIT_OK and again.done == 0 and again.skipped == 2
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.h5")} == stamps

    more = load_study(write_study(tmp_path, frictions=(0.0, 0.2, "fixed")))
    third = run_study(more, options(out, cache))
    assert third.done == 1 and third.skipped == 2
    third_table = pd.read_csv(out / "summary.csv")
    assert list(third_table["end_friction"]) == ["0", "0.2", "fixed"]
    assert list(third_table["end_friction_value"]) == [0.0, 0.2, float("inf")]

    # a changed material gives every run a new id: all of them would run again
    changed = load_study(write_study(tmp_path, overrides={"bonds.mm.modulus_gpa": 41.0},
                                     file="changed.yaml"))
    assert not {s.run_id(changed.material) for s in changed.runs} & {
        s.run_id(study.material) for s in study.runs}

    # the summary is derived: deleted, it is rebuilt the same from the run files
    before = (out / "summary.csv").read_text()
    (out / "summary.csv").unlink()
    result = cli("collect", str(out))
    assert result.returncode == 0, result.stderr
    assert "3 done, 0 failed, 0 missing" in result.stdout
    assert (out / "summary.csv").read_text() == before


def test_an_older_run_file_leaves_the_time_columns_empty(tmp_path, cache):
    import h5py

    out = tmp_path / "results"
    run_study(load_study(write_study(tmp_path, frictions=(0.2,))), options(out, cache))
    (path,) = (out / "runs").glob("*.h5")
    with h5py.File(path, "r+") as f:  # as written before the phases were recorded
        for k in TIME_COLUMNS:
            del f.attrs[k]
    row = collect(out).iloc[0]
    assert row["status"] == "done" and all(pd.isna(row[k]) for k in TIME_COLUMNS)


def test_the_last_runs_get_the_idle_cores():
    # 2 cores, 1 thread per run: 2 runs left -> 1 each; the last one alone -> 2
    assert run_threads(free=2, left=2, per_run=1, limit=2) == 1
    assert run_threads(free=2, left=1, per_run=1, limit=2) == 2
    # 4 cores, 3 runs left: the first (the longest) gets the spare core
    assert [run_threads(4, 3, 1, 4), run_threads(2, 2, 1, 4), run_threads(1, 1, 1, 4)] == [2, 1, 1]
    # never beyond the machine, never below --threads-per-run
    assert run_threads(free=8, left=1, per_run=1, limit=2) == 2
    assert run_threads(free=4, left=3, per_run=2, limit=4) == 2


def test_a_run_whose_packing_is_being_made_lets_the_next_go_first(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    q = ["A1", "A2", "B1"]
    packing = {"A1": a, "A2": a, "B1": b}
    assert next_run(q[1:], packing, making={a}) == 1  # A2 would wait for A1's packing
    assert next_run(q[1:], packing, making=set()) == 0
    a.write_text("made")  # A1 made it and loads: A2 may start
    assert next_run(q[1:], packing, making={a}) == 0
    assert next_run(["A2"], {"A2": b}, making={b}) == 0  # nothing else: it waits


def test_a_lone_last_run_uses_the_idle_core_and_gives_the_same_numbers(tmp_path, cache):
    path = write_study(tmp_path, frictions=(0.2,))
    one = run_study(load_study(path), options(tmp_path / "one", cache, workers=1))
    two = run_study(load_study(path), options(tmp_path / "two", cache, workers=2))
    assert one.exit_code == two.exit_code == EXIT_OK
    (fa,), (fb,) = (list((tmp_path / w / "runs").glob("*.h5")) for w in ("one", "two"))
    a, b = read_run(fa), read_run(fb)
    assert a["attrs"]["threads"] == 1 and b["attrs"]["threads"] == 2
    assert "(2 thread(s))" in (tmp_path / "two" / "run.log").read_text()
    for k, v in a.items():
        if k == "attrs":
            continue
        items = v.items() if isinstance(v, dict) else [(k, v)]
        for name, arr in items:
            other = b[k][name] if isinstance(v, dict) else b[k]
            assert np.array_equal(arr, other), name  # bit for bit


def poison_packing(cache: str, diameter_mm: float) -> None:
    """Put a packing with a NaN coordinate in the cache where the run will look."""
    study = load_study(write_study(Path(cache), diameters=(diameter_mm,), file="_poison.yaml"))
    d = diameter_mm * 1e-3
    key = packing_key(d, d, study.material.grading(), 0)
    csv, meta = cache_paths(key, cache)
    csv.write_text("x,y,z,radius,phase\n0,0,nan,0.001,0\n0,0,0.01,0.001,0\n")
    meta.write_text(json.dumps({"key": key, "report": {}, "file": str(csv),
                                "arithmetic": ARITHMETIC}))


def test_a_failing_run_is_recorded_and_the_others_go_on(tmp_path, cache):
    out = tmp_path / "results"
    poison_packing(cache, 24.0)
    study = load_study(write_study(tmp_path, diameters=(20, 24), frictions=(0.2,)))
    outcome = run_study(study, options(out, cache, workers=2))
    assert outcome.exit_code == EXIT_FAILED and outcome.done == 1 and outcome.failed == 1
    table = collect(out)
    assert list(table["status"]) == ["done", "failed"]
    bad = table.iloc[1]
    assert "nan" in bad["error"].lower() and bad["diameter_mm"] == 24.0
    record = json.loads((out / bad["file"]).read_text())
    assert record["spec"]["diameter_mm"] == 24.0 and "Traceback" in record["traceback"]

    # without --retry-failed a failed run stays failed; with it, only it runs
    assert run_study(study, options(out, cache)).done == 0
    for p in cache_paths(packing_key(24e-3, 24e-3, study.material.grading(), 0), cache):
        p.unlink()
    retry = run_study(study, options(out, cache, retry_failed=True))
    assert retry.exit_code == EXIT_OK and retry.done == 1 and retry.skipped == 1
    assert list(collect(out)["status"]) == ["done", "done"]
    assert not list((out / "runs").glob("*.failed.json"))


def test_dask_gives_the_same_numbers_as_the_pool(tmp_path, cache):
    """--scheduler local-dask, and tcp://HOST:PORT of a running cluster."""
    distributed = pytest.importorskip("distributed")
    path = write_study(tmp_path, frictions=(0.0, 0.2))
    pool = run_study(load_study(path), options(tmp_path / "pool", cache, workers=2))
    local = run_study(load_study(path), options(tmp_path / "local", cache, workers=2,
                                                scheduler="local-dask"))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        remote = run_study(load_study(path), options(tmp_path / "remote", cache,
                                                     scheduler=cluster.scheduler_address))
    assert pool.exit_code == local.exit_code == remote.exit_code == EXIT_OK
    assert local.done == remote.done == 2
    a = collect(tmp_path / "pool")
    for other in ("local", "remote"):
        b = collect(tmp_path / other)
        assert a["run_id"].tolist() == b["run_id"].tolist()
        for f in a["file"]:
            ca, cb = read_run(tmp_path / "pool" / f), read_run(tmp_path / other / f)
            assert np.array_equal(ca["stress_mpa"], cb["stress_mpa"])


def test_a_second_run_on_the_same_folder_refuses_or_waits(tmp_path, cache):
    out = tmp_path / "results"
    path = write_study(tmp_path, frictions=(0.2,))
    assert run_study(load_study(path), options(out, cache)).exit_code == EXIT_OK
    with StudyLock(out):
        with pytest.raises(FolderLocked, match="being written by another dem-size run"):
            run_study(load_study(path), options(out, cache))
        refused = cli("run", str(path), "--out", str(out), "--cache-dir", cache)
        assert refused.returncode == 3
        assert "being written by another dem-size run" in refused.stderr
        assert "--wait" in refused.stderr
        waiting = subprocess.Popen([sys.executable, "-m", "dem_size.cli", "run", str(path),
                                    "--out", str(out), "--cache-dir", cache, "--wait"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # (a loaded machine can take seconds to start it: wait for its word)
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(waiting.stderr), daemon=True)
        reader.start()
        t0 = time.time()
        while not any("waiting" in line for line in lines):
            assert waiting.poll() is None, lines  # it waits while the lock is held
            assert time.time() - t0 < 120, "it never said it was waiting"
            time.sleep(0.05)
        time.sleep(0.5)
        assert waiting.poll() is None
    waiting.wait(timeout=120)
    reader.join(timeout=10)
    assert waiting.returncode == 0, lines


def test_bad_study_writes_nothing(tmp_path):
    path = write_study(tmp_path, diameters=(20, -5))
    result = cli("run", str(path), "--out", str(tmp_path / "results"))
    assert result.returncode == 2
    assert str(path) in result.stderr and "specimen.diameter_mm" in result.stderr
    assert not (tmp_path / "results").exists()
    small = write_study(tmp_path, diameters=(6,), file="small.yaml")
    result = cli("run", str(small), "--out", str(tmp_path / "results"))
    assert result.returncode == 2 and "largest aggregate" in result.stderr


def _wait_for_first_run(runs: Path, process: subprocess.Popen, timeout=240.0) -> None:
    t0 = time.time()
    while not list(runs.glob("*.h5")):
        assert process.poll() is None, process.communicate()
        assert time.time() - t0 < timeout, "no run finished in time"
        time.sleep(0.05)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = Path(f"/proc/{pid}/stat").read_text().split()[2] if Path(f"/proc/{pid}").exists() \
        else "X"
    return state not in ("Z", "X")


@pytest.mark.parametrize("how", ["SIGKILL", "SIGTERM", "SIGINT"])
def test_a_killed_study_loses_no_run_and_resumes(tmp_path, cache, how):
    out = tmp_path / "results"
    path = write_study(tmp_path, frictions=(0.0, 0.1, 0.2, 0.4), transits=40)
    args = ["run", str(path), "--out", str(out), "--cache-dir", cache, "--workers", "1"]
    process = subprocess.Popen([sys.executable, "-m", "dem_size.cli", *args],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    _wait_for_first_run(out / "runs", process)
    if how == "SIGINT":
        os.killpg(process.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
    else:
        os.kill(process.pid, getattr(signal, how))
    _, err = process.communicate(timeout=60)
    expected = {"SIGKILL": -9, "SIGTERM": 143, "SIGINT": 130}[how]
    assert process.returncode == expected, err
    if how != "SIGKILL":
        assert "completed runs are kept" in err
    # the workers died with the study
    workers = {int(read_run(f)["attrs"]["worker"].split(":")[-1])
               for f in (out / "runs").glob("*.h5")}
    time.sleep(0.5)
    assert not any(_alive(pid) for pid in workers)

    kept = sorted((out / "runs").glob("*.h5"))
    assert 1 <= len(kept) < 4
    for f in kept:
        run = read_run(f)
        assert np.all(np.isfinite(run["stress_mpa"])) and run["attrs"]["peak_stress_mpa"] > 0
    stamps = {f.name: f.stat().st_mtime_ns for f in kept}
    plan = read_plan(out)
    assert len(plan["runs"]) == 4

    again = cli(*args)
    assert again.returncode == 0, again.stderr
    table = collect(out)
    assert (table["status"] == "done").all() and len(table) == 4
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")]
    assert {f.name: f.stat().st_mtime_ns for f in kept} == stamps  # untouched


def test_a_packing_is_the_same_whether_made_now_or_read_from_the_cache(tmp_path):
    from dem_size.specimen.cache import cached_packing

    grading = load_study(write_study(tmp_path)).material.grading()
    made, _ = cached_packing(0.02, 0.02, grading, 0, tmp_path / "c", threads=1)
    read, _ = cached_packing(0.02, 0.02, grading, 0, tmp_path / "c", threads=1)
    assert np.array_equal(made.x, read.x) and np.array_equal(made.radius, read.radius)


def test_a_run_that_kills_its_worker_fails_alone(tmp_path, cache, monkeypatch):
    import fault

    from dem_size.batch import runner

    monkeypatch.setattr(runner, "execute_run", fault.execute_or_die)
    out = tmp_path / "results"
    study = load_study(write_study(tmp_path, frictions=(0.2, "fixed", 0.0)))
    outcome = run_study(study, options(out, cache, workers=2))
    table = collect(out).set_index("end_friction")
    assert outcome.exit_code == EXIT_FAILED
    assert table.loc["fixed", "status"] == "failed"
    assert "worker process died" in table.loc["fixed", "error"]
    assert table.loc["0.2", "status"] == table.loc["0", "status"] == "done"


def test_an_unreadable_run_file_is_set_aside_and_run_again(tmp_path, cache):
    out = tmp_path / "results"
    path = write_study(tmp_path, frictions=(0.2,))
    assert run_study(load_study(path), options(out, cache)).exit_code == EXIT_OK
    (run_file,) = (out / "runs").glob("*.h5")
    run_file.write_bytes(run_file.read_bytes()[:100])  # a file cut short by a power cut
    again = run_study(load_study(path), options(out, cache))
    assert again.exit_code == EXIT_OK and again.done == 1
    assert run_file.with_name(run_file.name + ".corrupt").exists()
    assert read_run(run_file)["attrs"]["peak_stress_mpa"] > 0
    quiet = cli("run", str(path), "--out", str(out), "--cache-dir", cache, "--quiet")
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == ""
