"""scripts/study_throughput.py on a results folder of made-up run files: the
figures it prints, computed by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from dem_size.experiment.observers import BROKEN_COLUMNS, Curve
from dem_size.experiment.protocol import TestResult
from dem_size.store.runfile import write_run

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import study_throughput  # noqa: E402


def fake_run(path: Path, n: int, steps: int, start: float, phases: dict | None) -> None:
    """A complete run file of made-up numbers with the given size and times."""
    k = 5
    curve = {name: np.zeros(k) for name in vars(Curve())}
    curve["step"] = np.arange(k, dtype=np.int64) * 100
    curve["broken_bonds"] = np.zeros((k, len(BROKEN_COLUMNS)), dtype=np.int64)
    curve["strain"] = np.linspace(0.0, 4e-3, k)
    curve["stress_mpa"] = np.array([0.0, 20.0, 40.0, 25.0, 10.0])
    breaks = {"step": np.zeros(0, np.int64), "position_m": np.zeros((0, 3)),
              "family": np.zeros(0, np.int8), "mode": np.zeros(0, np.int8)}
    wall = sum(v for p, v in (phases or {}).items() if p != "writing") or 10.0
    attrs = {"peak_stress_mpa": 40.0, "peak_strain": 2e-3, "modulus_gpa": 20.0,
             "post_peak_slope_gpa": -15.0, "n_particles": n, "n_bonds": 3 * n, "steps": steps,
             "wall_s": wall, "diameter_mm": 20.0, "height_mm": 20.0, "run_id": path.stem}
    if phases is not None:
        attrs.update({f"time_{p}_s": v for p, v in phases.items() if p != "writing"})
        attrs.update(time_start_unix_s=start, time_end_unix_s=start + wall, threads=1)
    write_run(path, TestResult(curve, breaks, attrs), "specimen: {diameter_mm: 20}\n", 0)


def test_the_union_of_intervals():
    assert study_throughput.union_seconds([(0, 10), (5, 15), (20, 21)]) == 16
    assert study_throughput.union_seconds([(0, 10), (2, 3)]) == 10
    assert study_throughput.union_seconds([]) == 0


def test_figures_of_a_made_up_study(tmp_path, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    phases = {"packing": 2.0, "bonding": 1.0, "loading": 6.0, "sampling": 1.0}
    # two runs of 1,000 particles x 100,000 steps, each 10 s, from t 0 and t 5
    fake_run(runs / "a.h5", 1000, 100_000, 1e9, phases)
    fake_run(runs / "b.h5", 1000, 100_000, 1e9 + 5, phases)
    fake_run(runs / "old.h5", 500, 100, 0.0, None)  # written before the phases were
    assert study_throughput.main([str(tmp_path), "--cores", "2"]) == 0
    out = capsys.readouterr().out
    # per run: 1e8 particle-steps over 6 s of loading and over 10 s of wall time
    assert "16.67    10.00" in out
    # phases summed over a and b: packing 4 of 20 s, loading 12
    assert "packing 4.0 s (" in out and "loading 12.0 s (" in out
    # the runs' wall time: 0-15 s; 2e8 particle-steps (the runs that record
    # their start) over 15 s x 2 cores
    assert "15.0 s -> 6.67 M particle-steps/s per core" in out
    assert "0.200 G in all" in out  # 2e8 + 5e4


def test_a_folder_without_runs_is_an_error(tmp_path, capsys):
    assert study_throughput.main([str(tmp_path)]) == 2
    assert "error" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        study_throughput.main([str(tmp_path), "--cores", "0"])


def test_the_benches_that_ran_beside_the_study(tmp_path, capsys):
    """--bench-log: the runs of `test_figures_of_a_made_up_study` (6.67 M per
    core over 15 s on 2 cores; loading alone 2e8 / 12 s = 16.67 M), and benches
    of 5, 6, 8 and 100 M of which the last ended after the runs: the median of
    the three within is 6 M, so the study per core is 111 % of it and its
    loading alone 278 %."""
    import json
    runs = tmp_path / "runs"
    runs.mkdir()
    phases = {"packing": 2.0, "bonding": 1.0, "loading": 6.0, "sampling": 1.0}
    fake_run(runs / "a.h5", 1000, 100_000, 1e9, phases)
    fake_run(runs / "b.h5", 1000, 100_000, 1e9 + 5, phases)
    log = tmp_path / "benches.jsonl"
    # (and one that began before the runs, 1e9 - 5 to 1e9 + 2: out too)
    log.write_text("".join(json.dumps({"time_unix_s": 1e9 + t, "particles": 1000,
                                       "particle_steps_per_s": r}) + "\n"
                           for t, r in ((3, 5e6), (8, 6e6), (14, 8e6), (30, 1e8)))
                   + json.dumps({"time_start_unix_s": 1e9 - 5, "time_unix_s": 1e9 + 2,
                                 "particles": 1000, "particle_steps_per_s": 2e8}) + "\n")
    assert study_throughput.main([str(tmp_path), "--cores", "2", "--bench-log", str(log)]) == 0
    out = capsys.readouterr().out
    assert "3 benches (1000 particles) within the runs' interval, medians 6.00 M" in out
    assert "(quartiles 5.50-7.00, range 5.00-8.00)" in out
    assert "the study per core over their median: 111 %, its loading alone: 278 %" in out
    # mean 6.33 M, harmonic mean 3 / (1/5 + 1/6 + 1/8) = 6.10 M: 6.67 M over each
    assert "over their mean / harmonic mean (the time-weighted one): 105 / 109 %" in out
