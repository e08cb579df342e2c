"""Input from a careless or hostile user (issue 15, groups 1-3): every request
that cannot be met is refused at once -- exit 2, one line naming the file and
key (or the option), nothing written -- and nothing ends in a traceback.

"At once" is measured as the CPU time of the command in this process (the
modules are imported first), so that the load of a shared machine does not
count; a command that would hang is stopped by an alarm and fails."""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import dem_size.batch.runner  # noqa: F401 - the commands' lazy imports, done before timing
import dem_size.report  # noqa: F401
from dem_size.store.summary import collect
from dem_size.batch.runner import RunOptions, _Signals, _Study
from dem_size.cli import main
from dem_size.config import ConfigError, load_material, parse_set, parse_sets
from dem_size.config.limits import DEFAULT_LIMITS
from dem_size.config.strict_yaml import quote
from dem_size.config.study import load_study
from dem_size.experiment.observers import BROKEN_COLUMNS, Curve
from dem_size.experiment.protocol import TestResult
from dem_size.specimen.generate import (expected_particles, fuller_diameters,
                                        fuller_mean_cube, uniform_mean_cube)
from dem_size.specimen.packing import PackingError, check_specimen, read_packing_csv
from dem_size.store.runfile import is_complete, run_file_problem, write_run

ROOT = Path(__file__).resolve().parents[1]
MATERIAL = ROOT / "configs" / "concrete.yaml"
# a grading whose 20 mm cylinders are specimens of a few hundred particles
SMALL = {"grading.aggregate_diameters_mm": [3, 5], "grading.mortar_diameters_mm": [1.6, 2.4]}


class Hung(Exception):
    pass


@contextlib.contextmanager
def within(seconds: float = 20.0):
    """Stop the block with Hung after ``seconds`` of wall time (a hang fails
    the test instead of stalling the suite)."""
    def ring(signum, frame):
        raise Hung(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def invoke(*args, env=None):
    """Run the CLI in this process; returns (result, CPU seconds it took)."""
    cpu = time.process_time()
    with within():
        result = CliRunner().invoke(main, [str(a) for a in args], env=env)
    return result, time.process_time() - cpu


def refused(result, cpu, *words):
    """Exit 2 within a second, one line, no traceback, each of ``words`` said."""
    text = result.output
    assert result.exit_code == 2, (result.exit_code, text, result.exception)
    assert "Traceback" not in text
    assert cpu < 1.0, cpu
    for w in words:
        assert w in text, (w, text)
    return text


def write_study(folder: Path, name="t", file="s.yaml", text=None, **changes) -> Path:
    study = {"name": name, "material": str(MATERIAL), "overrides": dict(SMALL),
             "specimen": {"diameter_mm": [20], "aspect_ratio": [1.0]},
             "loading": {"end_friction": [0.0], "transits_to_peak": 20}, "replicates": 1}
    for k, v in changes.items():
        if isinstance(v, dict) and isinstance(study.get(k), dict):
            study[k] = {**study[k], **v}
        else:
            study[k] = v
    path = folder / file
    path.write_text(text if text is not None else yaml.safe_dump(study))
    return path


def write_material(folder: Path, text: str, file="m.yaml") -> Path:
    path = folder / file
    path.write_text(text)
    return path


def default_text() -> str:
    return MATERIAL.read_text()


@contextlib.contextmanager
def read_only(folder: Path):
    """Make ``folder`` read-only, for root too (chattr +i); skip where that
    cannot be done."""
    os.chmod(folder, 0o555)
    immutable = os.geteuid() == 0 and subprocess.run(
        ["chattr", "+i", str(folder)], capture_output=True).returncode == 0
    try:
        probe = folder / ".probe"
        try:
            probe.touch()
        except OSError:
            pass
        else:
            probe.unlink()
            pytest.skip("no way to make a read-only folder here")
        yield folder
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        os.chmod(folder, 0o755)


def synthetic_run(path: Path) -> Path:
    """A complete run file of made-up numbers (no simulation needed)."""
    n = 5
    curve = {k: np.zeros(n) for k in vars(Curve())}
    curve["step"] = np.arange(n, dtype=np.int64) * 100
    curve["broken_bonds"] = np.zeros((n, len(BROKEN_COLUMNS)), dtype=np.int64)
    curve["strain"] = np.linspace(0.0, 4e-3, n)
    curve["stress_mpa"] = np.array([0.0, 20.0, 40.0, 25.0, 10.0])
    breaks = {"step": np.zeros(0, np.int64), "position_m": np.zeros((0, 3)),
              "family": np.zeros(0, np.int8), "mode": np.zeros(0, np.int8)}
    attrs = {"peak_stress_mpa": 40.0, "peak_strain": 2e-3, "modulus_gpa": 20.0,
             "post_peak_slope_gpa": -15.0, "n_particles": 100, "n_bonds": 300, "steps": 400,
             "wall_s": 1.0, "diameter_mm": 20.0, "height_mm": 20.0}
    write_run(path, TestResult(curve, breaks, attrs), "specimen: {diameter_mm: 20}\n", 0)
    return path


def lattice_csv(path: Path, rows=None, scale=1.0, n=(4, 4, 8), duplicate=None) -> Path:
    """A packing CSV of touching spheres (r = 1 mm) on a simple cubic lattice;
    ``rows`` (index -> (x, y, z, r)) replaces rows, ``duplicate`` (an index)
    appends that row again."""
    r = 1e-3
    g = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3)
    x = (g - [n[0] / 2 - 0.5, n[1] / 2 - 0.5, 0]) * 2 * r + [0, 0, r]
    table = [list(p) + [r] for p in x]
    for k, row in (rows or {}).items():
        table[k] = list(row)
    if duplicate is not None:
        table.append(table[duplicate])
    lines = ["x,y,z,radius,phase"] + [
        ",".join(repr(float(v) * scale) for v in row) + ",mortar" for row in table]
    path.write_text("\n".join(lines) + "\n")
    return path


# --- 1. work without bounds ------------------------------------------------------

BOMB = """a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]
"""


def test_an_alias_bomb_in_a_material_file_is_refused_at_once(tmp_path):
    text = default_text().replace("  gamma: 0.5", "  gamma: *i")
    path = write_material(tmp_path, "bomb:\n" + "".join("  " + line + "\n"
                                                         for line in BOMB.splitlines())
                          + text)
    res, cpu = invoke("material", "--material", path)
    out = refused(res, cpu, str(path), "alias")
    assert len(out) < 400


def test_an_alias_bomb_in_a_study_name_is_refused_at_once(tmp_path):
    # the name is a list whose last item expands to 9^9 strings
    name = "name:\n" + "".join(f"  - {line.split(': ', 1)[1]}\n" for line in BOMB.splitlines())
    path = write_study(tmp_path, text=name + yaml.safe_dump(
        {"material": str(MATERIAL), "specimen": {"diameter_mm": 50, "aspect_ratio": 2},
         "loading": {"end_friction": 0.2}}))
    res, cpu = invoke("plan", path)
    out = refused(res, cpu, str(path), "alias")
    assert len(out) < 400


def test_a_quoted_value_is_cut_to_about_80_characters(tmp_path):
    cut = quote("x" * 10_000)
    assert 70 <= len(cut) <= 80 and cut.startswith("'xxx") and "..." in cut
    assert quote(0.5) == "0.5" and quote("a") == "'a'"
    assert len(quote(list(range(10 ** 6)))) <= 80
    text = default_text().replace("  gamma: 0.5", "  gamma: " + "w" * 50_000)
    res, cpu = invoke("material", "--material", write_material(tmp_path, text))
    out = refused(res, cpu, "'bonds.gamma'")
    assert len(out) < 300
    long_name = write_study(tmp_path, name=["n"] * 5_000)
    res, cpu = invoke("plan", long_name)
    assert len(refused(res, cpu, "'name'")) < 300


def test_the_particle_count_is_closed_form_and_matches_numbers_by_hand():
    # Fuller n = 1 on [1, 2]: number density ~ d^-3, E[d^3] = int 1 / int d^-3 = 1 / (3/8)
    assert fuller_mean_cube(1.0, 2.0, 1.0) == pytest.approx(8.0 / 3.0, rel=1e-12)
    # n = 3 (density ~ 1/d): E[d^3] = int d^2 / int d^-1 = (8 - 1) / 3 / ln 2
    assert fuller_mean_cube(1.0, 2.0, 3.0) == pytest.approx(7.0 / 3.0 / math.log(2), rel=1e-12)
    # uniform on [2, 4]: (4^4 - 2^4) / (4 (4 - 2)) = 30
    assert uniform_mean_cube(2.0, 4.0) == pytest.approx(30.0, rel=1e-12)
    # single sizes: aggregates of 4 mm (35 %) and mortar of 2 mm in a 0.64-dense cylinder
    mat = load_material(overrides={"grading.aggregate_diameters_mm": [4, 4],
                                   "grading.mortar_diameters_mm": [2, 2]})
    solid = 0.64 * math.pi / 4 * 0.05 ** 2 * 0.1
    by_hand = solid * (0.35 / (math.pi / 6 * 4e-3 ** 3) + 0.65 / (math.pi / 6 * 2e-3 ** 3))
    assert expected_particles(0.05, 0.1, mat.grading()) == pytest.approx(by_hand, rel=1e-12)


def test_a_fuller_exponent_of_3_is_sampled_not_divided_by_zero():
    # n = 3 is schema-valid; the inverse-transform sampler divided by n - 3
    rng = np.random.default_rng(0)
    d = fuller_diameters(rng, 4e-3, 10e-3, 3.0, 2e-3)
    assert np.mean(d ** 3) == pytest.approx(fuller_mean_cube(4e-3, 10e-3, 3.0), rel=0.03)
    assert d.min() >= 4e-3 and d.max() <= 10e-3


def test_plan_on_a_very_fine_grading_is_refused_with_the_estimate(tmp_path):
    fine = {"grading.aggregate_diameters_mm": [0.01, 0.02]}
    path = write_study(tmp_path, overrides=fine,
                       specimen={"diameter_mm": [50], "aspect_ratio": [2.0]})
    res, cpu = invoke("plan", path)
    refused(res, cpu, str(path), "'specimen.diameter_mm'", "particles", "--no-limits", "1e+07")
    # for those who mean it: the plan, with the closed-form estimate, at once
    res, cpu = invoke("plan", path, "--no-limits")
    assert res.exit_code == 0 and cpu < 1.0, res.output
    mat = load_material(overrides={**SMALL, **fine})
    n = round(expected_particles(0.05, 0.1, mat.grading()))
    assert f" {n} " in res.output and n > 1e10


def test_a_billion_replicates_are_refused_before_the_runs_are_built(tmp_path):
    path = write_study(tmp_path, replicates=1_000_000_000)
    for command in ("plan", "run"):
        res, cpu = invoke(command, path, "--out", tmp_path / "r") if command == "run" else (
            invoke(command, path))
        refused(res, cpu, str(path), "1e+09 runs", "1e+05", "--no-limits")
    assert not (tmp_path / "r").exists()
    with pytest.raises(ConfigError, match="runs"):
        load_study(path, DEFAULT_LIMITS)


@pytest.mark.parametrize("args, option", [
    (["simulate", "--diameter-mm", "inf", "--aspect-ratio", "2"], "--diameter-mm"),
    (["simulate", "--diameter-mm", "50", "--aspect-ratio", "nan"], "--aspect-ratio"),
    (["simulate", "--diameter-mm", "50", "--aspect-ratio", "2", "--transits", "inf"],
     "--transits"),
    (["simulate", "--diameter-mm", "50", "--aspect-ratio", "2", "--transits", "1e9"],
     "--transits"),
    (["simulate", "--diameter-mm", "5000", "--aspect-ratio", "2"], "--diameter-mm"),
    (["pack", "--diameter-mm", "inf", "--aspect-ratio", "2"], "--diameter-mm"),
    (["pack", "--diameter-mm", "5000", "--aspect-ratio", "2"], "--diameter-mm"),
    (["calibrate", "--target-peak-stress-mpa", "inf", "--target-modulus-gpa", "30"],
     "--target-peak-stress-mpa"),
])
def test_infinite_or_unbounded_numbers_on_the_command_line_are_refused(tmp_path, args, option):
    out = tmp_path / "out.file"
    res, cpu = invoke(*args, "--out", out, "--cache-dir", tmp_path / "cache")
    refused(res, cpu, option)
    assert not out.exists() and not (tmp_path / "cache").exists()


def test_non_finite_numbers_in_files_are_refused(tmp_path):
    text = default_text().replace("  gamma: 0.5", "  gamma: .nan")
    res, cpu = invoke("material", "--material", write_material(tmp_path, text))
    refused(res, cpu, "'bonds.gamma'")
    path = write_study(tmp_path, loading={"transits_to_peak": float("inf")})
    res, cpu = invoke("plan", path)
    refused(res, cpu, "'loading.transits_to_peak'")


# --- 2. results written where they must not be, or lost ---------------------------

@pytest.mark.parametrize("name", [" ..", " .", "..", "a/b", "a\\b", "a\0b", "n" * 101, "  "])
def test_a_study_name_must_be_a_plain_folder_name_after_stripping(tmp_path, name,
                                                                 monkeypatch):
    path = write_study(tmp_path, name=name)
    with pytest.raises(ConfigError, match="'name' must be a plain folder name"):
        load_study(path)
    monkeypatch.chdir(tmp_path)
    res, cpu = invoke("run", path)
    refused(res, cpu, str(path), "'name'")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]  # nothing written


def test_a_good_name_is_stripped(tmp_path):
    assert load_study(write_study(tmp_path, name="  size effect ")).name == "size effect"


@pytest.mark.parametrize("command", ["simulate", "pack"])
def test_out_in_a_missing_folder_is_refused_before_the_run(tmp_path, command):
    out = tmp_path / "missing" / "run.h5"
    res, cpu = invoke(command, "--diameter-mm", 20, "--aspect-ratio", 1, "--out", out,
                      "--cache-dir", tmp_path / "cache", *sum((["--set", f"{k}={v}"]
                                                              for k, v in SMALL.items()), []))
    refused(res, cpu, "--out", "does not exist")
    assert not (tmp_path / "cache").exists()  # no packing made either
    assert not (tmp_path / "missing").exists()


@pytest.mark.parametrize("command", ["simulate", "pack"])
def test_out_in_a_read_only_folder_is_refused_before_the_run(tmp_path, command):
    folder = tmp_path / "ro"
    folder.mkdir()
    with read_only(folder):
        res, cpu = invoke(command, "--diameter-mm", 20, "--aspect-ratio", 1, "--out",
                          folder / "out.h5", "--cache-dir", tmp_path / "cache",
                          *sum((["--set", f"{k}={v}"] for k, v in SMALL.items()), []))
    refused(res, cpu, "--out", "not writable")
    assert not (tmp_path / "cache").exists()


def test_run_and_collect_on_a_read_only_folder_say_so(tmp_path):
    study = write_study(tmp_path)
    results = tmp_path / "results"
    (results / "runs").mkdir(parents=True)
    synthetic_run(results / "runs" / "0123456789abcdef.h5")
    with read_only(results):
        res, cpu = invoke("run", study, "--out", results, "--quiet")
        refused(res, cpu, str(results), "not writable")
        res, cpu = invoke("collect", results)
        refused(res, cpu, str(results), "not writable")
    assert sorted(p.name for p in results.iterdir()) == ["runs"]


def test_collect_leaves_no_lock_in_a_folder_it_refuses(tmp_path):
    for folder in (tmp_path / "empty", tmp_path / "bad_plan"):
        folder.mkdir()
    (tmp_path / "bad_plan" / "plan.json").write_text("{not json")
    res, cpu = invoke("collect", tmp_path / "empty")
    refused(res, cpu, "not a results folder")
    res, cpu = invoke("collect", tmp_path / "bad_plan")
    refused(res, cpu, "plan.json")
    assert not list(tmp_path.glob("*/.lock"))


def test_one_test_of_done_for_run_collect_and_report(tmp_path, capsys):
    good = synthetic_run(tmp_path / "good.h5")
    assert is_complete(good) and run_file_problem(good) is None
    empty = tmp_path / "empty.h5"
    h5py.File(empty, "w").close()
    no_strain = synthetic_run(tmp_path / "no_strain.h5")
    with h5py.File(no_strain, "a") as f:
        del f["strain"]
    non_finite = synthetic_run(tmp_path / "nan.h5")
    with h5py.File(non_finite, "a") as f:
        f.attrs["peak_stress_mpa"] = math.nan
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.arange(3)
    text = tmp_path / "text.h5"
    text.write_text("not HDF5")
    problems = {p.name: run_file_problem(p) for p in (empty, no_strain, non_finite, other, text)}
    assert all(problems.values()), problems
    assert "'strain'" in problems["no_strain.h5"]

    # collect: not done
    results = tmp_path / "results"
    (results / "runs").mkdir(parents=True)
    for p in (good, empty, no_strain):
        (results / "runs" / p.name).write_bytes(p.read_bytes())
    table = collect(results).set_index("run_id")
    assert table.loc["good", "status"] == "done"
    assert table.loc["empty", "status"] == "failed" == table.loc["no_strain", "status"]
    assert "'strain'" in table.loc["no_strain", "error"]

    # report: a message, not a KeyError
    for p in (empty, no_strain, other, text):
        res, cpu = invoke("report", p)
        refused(res, cpu, str(p))
        assert not p.with_name(f"{p.stem}_report").exists()

    # run: moved aside and run again, and said on stderr even with --quiet
    study = load_study(write_study(tmp_path))
    spec = study.runs[0]
    results = tmp_path / "study"
    (results / "runs").mkdir(parents=True)
    for source in (empty, no_strain):
        target = results / "runs" / f"{spec.run_id(study.material)}.h5"
        target.write_bytes(source.read_bytes())
        state = _Study(study, results, RunOptions(out=results, quiet=True), _Signals())
        capsys.readouterr()
        todo, done, _ = state.to_do()
        assert todo == [spec] and done == 0
        assert target.with_name(target.name + ".corrupt").exists() and not target.exists()
        assert "moved to" in capsys.readouterr().err


# --- 3. tracebacks and silent nonsense ---------------------------------------------

def test_binary_material_and_study_files_are_refused(tmp_path):
    blob = tmp_path / "blob.yaml"
    blob.write_bytes(bytes(range(256)) * 4)
    res, cpu = invoke("material", "--material", blob)
    refused(res, cpu, str(blob), "not a text")
    res, cpu = invoke("plan", blob)
    refused(res, cpu, str(blob), "not a text")


@pytest.mark.parametrize("change, words", [
    ("dup", ["rows 2 and 129", "overlap", "twice"]),
    ({0: (1e300, 0.0, 1e-3, 1e-3)}, ["row 1", "metres", "millimetres"]),
    ("mm", ["radius 1 m", "millimetres"]),
    ("two", ["2 particles", "at least 50"]),
])
def test_packings_that_cannot_be_specimens_are_refused(tmp_path, change, words):
    if change == "mm":
        path = lattice_csv(tmp_path / "p.csv", scale=1e3)
    elif change == "two":
        path = lattice_csv(tmp_path / "p.csv", n=(1, 1, 2))
    elif change == "dup":
        path = lattice_csv(tmp_path / "p.csv", duplicate=1)
    else:
        path = lattice_csv(tmp_path / "p.csv", rows=change)
    with pytest.raises(PackingError) as err:
        check_specimen(read_packing_csv(path), str(path))
    for w in words:
        assert w in str(err.value)
    out = tmp_path / "run.h5"
    res, cpu = invoke("simulate", "--packing", path, "--out", out, "--quiet", "--threads", 1)
    refused(res, cpu, str(path), *words)
    assert not out.exists()


def test_a_lattice_packing_is_a_specimen(tmp_path):
    path = lattice_csv(tmp_path / "p.csv")
    check_specimen(read_packing_csv(path), str(path))


def test_a_negative_seed_is_refused(tmp_path):
    for command in ("pack", "simulate"):
        res, cpu = invoke(command, "--diameter-mm", 50, "--aspect-ratio", 2, "--seed", -1,
                          "--out", tmp_path / "o")
        refused(res, cpu, "--seed")


def test_a_diameter_below_twice_the_largest_aggregate_is_refused_in_simulate(tmp_path):
    out = tmp_path / "run.h5"
    res, cpu = invoke("simulate", "--diameter-mm", 15, "--aspect-ratio", 2, "--out", out,
                      "--cache-dir", tmp_path / "cache")
    refused(res, cpu, "--diameter-mm", "15 mm", "largest aggregate (10 mm)")
    res, cpu = invoke("simulate", "--diameter-mm", 30, "--aspect-ratio", 0.5, "--out", out,
                      "--cache-dir", tmp_path / "cache")
    refused(res, cpu, "--aspect-ratio", "height")
    assert not out.exists() and not (tmp_path / "cache").exists()


def test_a_packer_instability_names_its_own_time_step(monkeypatch):
    import dem_size.specimen.generate as generate
    from dem_size.core import InstabilityError

    def unstable(*args, **kw):  # what the core says of the packing DEM's own state
        raise InstabilityError("Unstable run: non-finite positions at step 9. The time step "
                               "is too large for these stiffnesses: lower dt_safety (now 0.5; "
                               "0.5 or less is stable).")

    monkeypatch.setattr(generate, "_pack", unstable)
    grading = load_material().grading()
    with pytest.raises(InstabilityError) as err:
        generate.pack_cylinder(0.05, 0.1, grading, 0)
    msg = str(err.value)
    assert "packing generator" in msg and "lower dt_safety" not in msg
    assert "whatever the material's numerics.dt_safety" in msg


def test_any_failure_is_one_line_and_a_bug_names_its_log(tmp_path, monkeypatch):
    import dem_size.config.study as study_module
    from dem_size.specimen.packing import PackingError as Bad

    path = write_study(tmp_path)
    monkeypatch.setenv("DEM_SIZE_CACHE", str(tmp_path / "cache"))

    def bug(*args, **kw):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(study_module, "load_study", bug)
    res, cpu = invoke("plan", path)
    log = tmp_path / "cache" / "errors.log"
    assert res.exit_code == 1, res.output
    assert res.output.strip().count("\n") == 0 and str(log) in res.output
    assert "RuntimeError: boom second line" in res.output
    assert "Traceback" in log.read_text() and "boom" in log.read_text()

    def bad_input(*args, **kw):  # an input error no command catches itself
        raise Bad("p.csv: a packing error")

    monkeypatch.setattr(study_module, "load_study", bad_input)
    res, cpu = invoke("plan", path)
    assert res.exit_code == 2 and res.output.strip() == "error: p.csv: a packing error"


@pytest.mark.parametrize("old, new, key", [
    ("  fuller_exponent: 0.5", "  fuller_exponent: 0.5\n  fuller_exponent: 0.6",
     "'fuller_exponent'"),
    ("contacts:", "numerics: {dt_safety: 2}\ncontacts:", "'numerics'"),
])
def test_duplicate_keys_in_a_material_file_are_refused(tmp_path, old, new, key):
    text = default_text().replace(old, new)
    line = text[:text.index(new)].count("\n") + 1 + new.count("\n")
    if key == "'numerics'":  # the second one is the file's own, further down
        line = text.count("\n", 0, text.index("\nnumerics:\n")) + 2
    path = write_material(tmp_path, text)
    res, cpu = invoke("material", "--material", path)
    refused(res, cpu, str(path), f"line {line},", f"{key} is given twice")


def test_duplicate_keys_in_a_study_file_and_in_set_are_refused(tmp_path):
    path = write_study(tmp_path, text="name: a\nname: b\n")
    res, cpu = invoke("plan", path)
    refused(res, cpu, str(path), "'name' is given twice")
    res, cpu = invoke("material", "--set", "bonds.gamma=0.4", "--set", "bonds.gamma=0.6")
    refused(res, cpu, "--set 'bonds.gamma' is given twice")
    with pytest.raises(ConfigError, match="given twice"):
        parse_set("grading.aggregate_diameters_mm={a: 1, a: 2}")
    assert parse_sets(["bonds.gamma=0.4"]) == {"bonds.gamma": 0.4}


def test_numbers_written_the_usual_way_are_numbers(tmp_path):
    assert parse_set("bonds.mm.tensile_strength_mpa=1e9")[1] == 1e9
    assert parse_set("bonds.gamma=5e-1")[1] == 0.5
    assert parse_set("numerics.dt_safety=1e0")[1] == 1.0
    assert parse_set("x=12")[1] == 12 and isinstance(parse_set("x=12")[1], int)
    res, cpu = invoke("material", "--set", "bonds.mm.tensile_strength_mpa=1e9")
    assert res.exit_code == 0 and "tensile_strength_mpa: 1000000000.0" in res.output
    text = default_text().replace("  gamma: 0.5", "  gamma: 5e-1")
    assert load_material(write_material(tmp_path, text)).data["bonds"]["gamma"] == 0.5
    path = write_study(tmp_path, text=f"name: t\nmaterial: {MATERIAL}\n"
                       "specimen: {diameter_mm: 1e2, aspect_ratio: 1}\n"
                       "loading: {end_friction: 0, transits_to_peak: 2.4e2}\n")
    study = load_study(path)
    assert study.runs[0].diameter_mm == 100.0 and study.runs[0].transits_to_peak == 240.0
