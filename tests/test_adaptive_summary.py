"""scripts/adaptive_summary.py --over-seeds on made-up CSVs of two packings:
each point paired with the reference of its own packing, the mean signed
error and its standard error by hand, and the verdict on the means."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import adaptive_summary  # noqa: E402

REF480 = "reference refinement: transits_to_peak=480 elastic_rate_factor=1 dt_safety=1"
REF960 = "reference refinement: transits_to_peak=960 elastic_rate_factor=1 dt_safety=1"
ADAPT = ("transits_to_peak=240 elastic_rate_factor=4 dt_safety=1 rate=adaptive "
         "min_rate_factor=0.5 unbalanced_force_tolerance=0.02")


def write(path: Path, ref_peak: float, peak: float, slope: float, steps: int) -> None:
    # the reference 960 on this packing: peak ref_peak, strain 0.002, slope -10, modulus 30
    # (the 480 one differs, so that pairing with it instead would show)
    rows = [(REF480, "fixed", "", "", 200000, 1.5 * ref_peak, 0.003, -20.0, 60.0),
            (REF960, "fixed", "", "", 400000, ref_peak, 0.002, -10.0, 30.0),
            (adaptive_summary.DEFAULTS, "fixed", "", "", 100000, ref_peak, 0.002, -10.0, 30.0),
            (ADAPT, "adaptive", 0.02, 0.5, steps, peak, 0.002, slope, 30.0)]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["point", "rate", "unbalanced_force_tolerance", "min_rate_factor", "steps",
                    "peak_stress_mpa", "peak_strain", "post_peak_slope_gpa", "modulus_gpa"])
        w.writerows(rows)


def test_over_seeds_pairs_each_point_with_its_own_packing(tmp_path, capsys):
    # packing 0: reference 40 MPa, adaptive 40.4 (+1 %); packing 1: 50 and 50.5 (+1 %): the
    # pairing gives +1.00 +- 0.00, where the means of the raw peaks would not pair them
    write(tmp_path / "c_s0.csv", 40.0, 40.4, -10.2, 40000)
    write(tmp_path / "c_s1.csv", 50.0, 50.5, -10.6, 50000)
    assert adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s0.csv"),
                                  str(tmp_path / "c_s1.csv")]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("| adaptive, tol 0.02, floor 0.5"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    # steps: mean 45,000 of the defaults' 100,000
    assert cells[1] == "45,000" and cells[2] == "0.45"
    assert cells[3] == "+1.00 +- 0.00 [1.00]"
    # slope: +2 % and +6 %: mean +4 %, standard error stdev / sqrt 2 = 2.83 / 1.414 = 2.00
    assert cells[5] == "+4.00 +- 2.00 [4.00]"
    # 0.45 of the steps, 1 % / 0 % / 4 % within 2 / 5 / 5; the slope's bound (5 %) lies
    # within two standard errors (4 %) of its mean: marked
    assert cells[7] == "meets *"
    assert out.strip().endswith("yes")
    # the 480-transit reference against the 960 one: +50 % in peak stress
    ref = next(line for line in out.splitlines() if line.startswith("| ref: 480 transits"))
    assert ref.split("|")[4].strip() == "+50.00 +- 0.00 [50.00]"


def test_over_seeds_misses_on_a_mean_over_the_target_and_refuses_a_lacking_point(tmp_path,
                                                                                 capsys):
    write(tmp_path / "c_s0.csv", 40.0, 41.0, -10.0, 40000)  # +2.5 % in peak stress
    write(tmp_path / "c_s1.csv", 40.0, 41.0, -10.0, 40000)
    adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s0.csv"), str(tmp_path / "c_s1.csv")])
    out = capsys.readouterr().out
    assert "| misses |" in out and out.strip().endswith("no")  # 2.5 % +- 0: resolved
    # +2.5 % and +1.75 %: mean +2.125 +- 0.375, over the 2 % bound by less than two
    # standard errors, and the only failing figure: unresolved
    write(tmp_path / "c_s1.csv", 40.0, 40.7, -10.0, 40000)
    adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s0.csv"), str(tmp_path / "c_s1.csv")])
    assert "| misses * |" in capsys.readouterr().out
    # the same figures with 0.6 of the defaults' steps: a miss on the exact steps, resolved
    write(tmp_path / "c_s0.csv", 40.0, 41.0, -10.0, 60000)
    write(tmp_path / "c_s1.csv", 40.0, 40.7, -10.0, 60000)
    adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s0.csv"), str(tmp_path / "c_s1.csv")])
    assert "| misses |" in capsys.readouterr().out
    lines = (tmp_path / "c_s1.csv").read_text().splitlines()
    (tmp_path / "c_s1.csv").write_text("\n".join(lines[:-1]) + "\n")  # the adaptive point gone
    with pytest.raises(SystemExit, match="seed 1 lacks the point"):
        adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s0.csv"),
                               str(tmp_path / "c_s1.csv")])
    (tmp_path / "c_s1.csv").write_text("\n".join(lines[:1] + lines[2:]) + "\n")  # no 480
    with pytest.raises(SystemExit, match="lacks the point"):
        adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s0.csv"),
                               str(tmp_path / "c_s1.csv")])
    with pytest.raises(SystemExit, match="960-transit reference, another level"):
        adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s1.csv")])
    with pytest.raises(SystemExit, match="CASE_sSEED"):
        adaptive_summary.main(["--over-seeds", str(tmp_path / "c_s0.csv"),
                               str(tmp_path / "other.csv")])


def test_over_seeds_against_another_level_and_the_rate_at_the_peak(tmp_path, capsys):
    import numpy as np

    for s, peak in ((0, 40.0), (1, 50.0)):
        path = tmp_path / f"c_s{s}.csv"
        write(path, peak, 1.01 * peak, -10.0, 40000)
        # a 1,920-transit level appended as a point: 1 % weaker than the 960 one
        with open(path, "a", newline="") as f:
            csv.writer(f).writerow(["transits_to_peak=1920 elastic_rate_factor=1 dt_safety=1",
                                    "fixed", "", "", 800000, 0.99 * peak, 0.002, -10.0, 30.0])
        # the adaptive run's curve: the peak at sample 15 of 40, the rate factor 2 within
        # ten samples of it and 4 elsewhere: a mean of 2 over the 21 samples about it
        stress = np.concatenate([np.linspace(0, 1, 16), np.linspace(0.99, 0.5, 24)])
        rate = np.where(np.abs(np.arange(40) - 15) <= 10, 2.0, 4.0) + s  # 2 and 3
        np.savez(path.with_suffix(".npz"), **{f"{ADAPT}|stress_mpa": stress,
                                              f"{ADAPT}|rate_factor": rate})
    files = [str(tmp_path / "c_s0.csv"), str(tmp_path / "c_s1.csv")]
    assert adaptive_summary.main(["--over-seeds", "--reference-transits", "1920", *files]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    # the 960 level against the 1,920 one: 1 / 0.99 - 1 = +1.01 %
    ref = next(x for x in lines if x.startswith("| ref: 960 transits, against 1920"))
    assert ref.split("|")[4].strip() == "+1.01 +- 0.00 [1.01]"
    assert any(x.startswith("| ref: 480 transits, against 1920") for x in lines)
    row = next(x for x in lines if x.startswith("| adaptive, tol 0.02"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[3] == "+2.02 +- 0.00 [2.02]"  # 1.01 / 0.99 - 1
    assert cells[8] == "2.00-3.00"  # the rate factor at the peak, over the two packings
    with pytest.raises(SystemExit, match="lacks the 3840-transit reference"):
        adaptive_summary.main(["--over-seeds", "--reference-transits", "3840", *files])
