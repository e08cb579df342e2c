"""scripts/compare_runs.py on made-up run files: the same numbers pass, a
change in the last bit of one figure or of one curve value is found, and a
summary CSV is compared figure by figure."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from test_study_throughput import fake_run

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import compare_runs  # noqa: E402


def folder(root: Path, name: str, ids=("aaaa", "bbbb")) -> Path:
    d = root / name / "runs"
    d.mkdir(parents=True)
    for k, rid in enumerate(ids):
        fake_run(d / f"{rid}.h5", 100 + k, 1000, 0.0, {"loading": 10.0 + k})
    return root / name


def run(argv, monkeypatch, capsys) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["compare_runs.py", *map(str, argv)])
    code = compare_runs.main()
    return code, capsys.readouterr().out


def test_the_same_numbers_pass_and_one_bit_is_found(tmp_path, monkeypatch, capsys):
    a, b = folder(tmp_path, "a"), folder(tmp_path, "b")
    code, out = run([a, b], monkeypatch, capsys)
    assert code == 0 and "peak_stress_mpa: 2 of 2 identical" in out
    assert ", 0 differ" in out
    import h5py
    with h5py.File(b / "runs" / "bbbb.h5", "r+") as f:
        f.attrs["peak_stress_mpa"] = np.nextafter(40.0, 50.0)  # one ulp
    code, out = run([a, b], monkeypatch, capsys)
    assert code == 1 and "peak_stress_mpa: 1 of 2 identical" in out
    c = folder(tmp_path, "c")
    with h5py.File(c / "runs" / "aaaa.h5", "r+") as f:
        name = next(k for k in f if isinstance(f[k], h5py.Dataset) and f[k].dtype.kind == "f"
                    and f[k].size > 1)
        data = f[name][()]
        data.flat[1] = np.nextafter(data.flat[1], np.inf)
        f[name][...] = data
    code, out = run([a, c], monkeypatch, capsys)
    assert code == 1 and f"aaaa: {name} differs" in out and ", 1 differ" in out


def test_a_summary_csv_is_compared_figure_by_figure(tmp_path, monkeypatch, capsys):
    b = folder(tmp_path, "b")
    rows = pd.DataFrame({"run_id": ["aaaa", "bbbb", "cccc"],
                         **{f: [1.0, 1.0, 1.0] for f in compare_runs.FIGURES}})
    for f, v in (("peak_stress_mpa", 40.0), ("peak_strain", 2e-3), ("modulus_gpa", 20.0),
                 ("post_peak_slope_gpa", -15.0), ("steps", 1000)):
        rows[f] = v
    rows["n_particles"] = [100, 101, 0]
    rows["n_bonds"] = [300, 303, 0]
    for f in ("peak_gauge_strain", "poisson_ratio"):
        rows[f] = np.nan  # not in the made-up files: a figure the file lacks differs
    csv = tmp_path / "summary.csv"
    rows.to_csv(csv, index=False)
    code, out = run([csv, b], monkeypatch, capsys)
    assert "2 run ids in both" in out
    assert "peak_stress_mpa: 2 of 2 identical" in out and "n_bonds: 2 of 2 identical" in out
    assert "poisson_ratio: 0 of 2 identical" in out and code == 1
    rows.loc[1, "peak_stress_mpa"] = np.nextafter(40.0, 0.0)  # one ulp in the CSV
    rows.to_csv(csv, index=False)
    code, out = run([csv, b], monkeypatch, capsys)
    assert "peak_stress_mpa: 1 of 2 identical" in out


def test_only_the_packing_files_path_is_left_out_of_the_config():
    config = ("material:\n  grading: {}\nspecimen:\n  diameter_mm: 50.0\n"
              "  packing: /tmp/cache_a/packings/38a5.csv\n  seed: 0\n")
    other_cache = config.replace("/tmp/cache_a/", "/tmp/cache_b/")
    other_seed = other_cache.replace("seed: 0", "seed: 1")
    drop = compare_runs.without_packing_path
    assert drop(config) == drop(other_cache)
    assert drop(config) != drop(other_seed)
    assert "packing" not in drop(config) and "diameter_mm: 50.0" in drop(config)
    assert drop(None) is None


def test_by_parameters_matches_cases_and_gives_relative_differences(tmp_path, monkeypatch,
                                                                    capsys):
    """Two model versions (different run ids): runs matched by their case and
    seed; peak stress 40 -> 40.5 and 50 -> 49.375 is +1.25 % and -1.25 %:
    median and largest |rel| 1.25e-2, mean 0; the seeds' scatter of before's case
    (40 and 50: std 7.071 over mean 45) 1.571e-1."""
    case = dict(diameter_mm=50.0, aspect_ratio=2.0, preparation="cast", end_friction=0.02,
                confinement_mpa=0.0, status="done")
    cols = [c for c in compare_runs.FIGURES if c != "peak_stress_mpa"]

    def csv(name, ids, stresses):
        rows = [dict(case, run_id=r, seed=s, peak_stress_mpa=p, **{c: 1.0 for c in cols})
                for s, (r, p) in enumerate(zip(ids, stresses))]
        path = tmp_path / f"{name}.csv"
        pd.DataFrame(rows).to_csv(path, index=False)
        return path

    before = csv("v4", ("aaaa", "bbbb"), (40.0, 50.0))
    after = csv("v5", ("cccc", "dddd"), (40.5, 49.375))
    code, out = run(["--by-parameters", before, after], monkeypatch, capsys)
    assert code == 0 and "2 runs matched" in out
    row = next(line for line in out.splitlines() if line.startswith("peak_stress_mpa"))
    assert row.split()[1:] == ["0/2", "1.25e-02", "1.25e-02", "+0.00e+00", "1.57e-01"]
    row = next(line for line in out.splitlines() if line.startswith("modulus_gpa"))
    assert row.split()[1:4] == ["2/2", "0.00e+00", "0.00e+00"]
    # the case's mean: 45 -> 44.9375, 1.389e-3; the standard error of before's mean
    # 7.071 / sqrt(2) / 45 = 0.1111
    means = out[out.index("case means over their seeds (1 cases)"):]
    row = next(line for line in means.splitlines() if line.startswith("peak_stress_mpa"))
    assert row.split()[1:] == ["1.39e-03", "1.39e-03", "1.11e-01"]


def test_by_parameters_refuses_runs_it_cannot_pair(tmp_path, monkeypatch, capsys):
    """Two runs of the same case and seed on one side (say two materials): no
    pairing by parameters, exit status 2."""
    row = dict(diameter_mm=50.0, aspect_ratio=2.0, preparation="cast", end_friction=0.02,
               confinement_mpa=0.0, seed=0, status="done",
               **{c: 1.0 for c in compare_runs.FIGURES})
    one = tmp_path / "one.csv"
    pd.DataFrame([dict(row, run_id="aaaa"), dict(row, run_id="bbbb")]).to_csv(one, index=False)
    two = tmp_path / "two.csv"
    pd.DataFrame([dict(row, run_id="cccc")]).to_csv(two, index=False)
    code, _ = run(["--by-parameters", one, two], monkeypatch, capsys)
    assert code == 2


def test_by_parameters_leaves_out_a_figure_one_side_lacks(tmp_path, monkeypatch, capsys):
    """An older summary without peak_gauge_strain: the other figures are
    compared and the lacking one is named; without a case column, refused."""
    row = dict(diameter_mm=50.0, aspect_ratio=2.0, preparation="cast", end_friction=0.02,
               confinement_mpa=0.0, seed=0, status="done",
               **{c: 1.0 for c in compare_runs.FIGURES})
    old = {k: v for k, v in row.items() if k != "peak_gauge_strain"}
    one = tmp_path / "one.csv"
    pd.DataFrame([dict(old, run_id="aaaa")]).to_csv(one, index=False)
    two = tmp_path / "two.csv"
    pd.DataFrame([dict(row, run_id="cccc", peak_stress_mpa=1.01)]).to_csv(two, index=False)
    code, out = run(["--by-parameters", one, two], monkeypatch, capsys)
    assert code == 0
    assert f"peak_gauge_strain: not in {one}; not compared" in out
    assert not any(x.startswith("peak_gauge_strain ") for x in out.splitlines())
    line = next(x for x in out.splitlines() if x.startswith("peak_stress_mpa"))
    assert line.split()[1:3] == ["0/1", "1.00e-02"]
    pd.DataFrame([{k: v for k, v in dict(row, run_id="aaaa").items()
                   if k != "confinement_mpa"}]).to_csv(one, index=False)
    monkeypatch.setattr(sys, "argv", ["compare_runs.py", "--by-parameters", str(one), str(two)])
    assert compare_runs.main() == 2
    assert f"{one}: no column confinement_mpa" in capsys.readouterr().err
