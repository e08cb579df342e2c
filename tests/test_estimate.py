"""The wall-time estimate of `dem-size plan`: the scheduling arithmetic on hand-computed
cases, the cost model, and the throughput measured once and cached. Nothing here
times anything: the throughput is injected (a fake measurement or
$DEM_SIZE_THROUGHPUT)."""

import json
import math
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from dem_size.batch import estimate
from dem_size.batch.estimate import (IN_STUDY_EFFICIENCY, RunEstimate, Throughput, longest_first,
                                     machine_key, machine_throughput, makespan, run_estimates,
                                     packing_steps, size_factor, study_makespan)
from dem_size.cli import main
from dem_size.config.study import estimated_cost, load_study, packing_particles
from dem_size.specimen.cache import ARITHMETIC, cache_paths, packing_key

ROOT = Path(__file__).resolve().parents[1]


def study_file(tmp_path, diameters=(20, 30), ratios=(1.0,), frictions=(0.2,), replicates=1):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({
        "name": "t", "material": str(ROOT / "configs" / "concrete.yaml"),
        "specimen": {"diameter_mm": list(diameters), "aspect_ratio": list(ratios)},
        "loading": {"end_friction": list(frictions), "transits_to_peak": 40},
        "replicates": replicates}))
    return p


def test_makespan_of_a_hand_scheduled_case():
    # longest first on 2 workers: A 5 -> w1 (0-5), B 4 -> w2 (0-4), C 3 -> w2 (4-7),
    # D 3 -> w1 (5-8), E 2 -> w2 (7-9): the last ends at 9
    assert makespan([5, 4, 3, 3, 2], 2) == 9
    assert makespan([5, 4, 3, 3, 2], 1) == 17  # one worker: the sum
    assert makespan([5, 4, 3], 5) == 5  # more workers than runs: the longest
    # the order counts: the long run last starts at 1 and ends at 7
    assert makespan([1, 1, 6], 2) == 7 and makespan([6, 1, 1], 2) == 6


def test_study_makespan_lets_a_run_that_would_wait_for_its_packing_go_later():
    def run(loading, packing_s, packing):
        return RunEstimate(None, 0, 0, loading, packing_s, packing)

    # A1 makes packing a (10 s) and loads 20 s; A2 shares it; B1 makes b (2 s), loads 5
    runs = [run(20, 10, "a"), run(20, 0, "a"), run(5, 2, "b"), run(5, 0, "b")]
    # 2 workers: t 0: w1 A1 (a ready at 10, ends 30); w2: A2 would wait for a,
    # B1 goes first (b ready at 2, ends 7); t 7: A2 would still wait (10 > 7),
    # B2 (b ready) 7-12; t 12: A2 12-32; w1 ends at 30: all done at 32
    assert study_makespan(runs, 2) == 32
    # (had A2 waited on w2, as the runner of before let it: A2 0-30 idle to 10, then
    # B1 30-37, B2 32-37: 37)
    # one worker: one after the other, each packing once
    assert study_makespan(runs, 1) == 10 + 20 + 20 + 2 + 5 + 5
    # only twins left: the second waits for the packing on its worker
    assert study_makespan(runs[:2], 2) == 30


def test_packing_steps_follow_the_generator_records():
    # version 1 (the damped DEM), whose records these are; version 2: tests/test_fire.py
    assert packing_steps(500, "1") == 7200 + 31000  # small packings: the longest relaxation
    # 10 times the particles: the relaxation 10^-0.72 = 0.1905 times as long
    assert packing_steps(10000, "1") == pytest.approx(7200 + 31000 * 0.19055, rel=1e-4)
    for n, recorded in ((1211, 34200), (3366, 20700), (7202, 15700), (7213, 13700)):
        assert packing_steps(n, "1") == pytest.approx(recorded, rel=0.1)


def test_size_factor_follows_the_benchmark_scaling():
    assert size_factor(1000) == 1.0 and size_factor(6711) == 1.0
    assert size_factor(20133) == pytest.approx(1.28)
    assert size_factor(math.sqrt(6711 * 20133)) == pytest.approx(1.14)  # half-way in log n
    assert size_factor(67110) == pytest.approx(1.33) and size_factor(1e7) == pytest.approx(1.33)


def test_run_estimates_by_hand_with_a_fake_throughput(tmp_path):
    study = load_study(study_file(tmp_path, diameters=(20, 30), frictions=(0.0, 0.2)))
    rate, packing_rate = 2e6, 3e6
    fake = Throughput(rate, packing_rate)
    runs = run_estimates(study, fake, tmp_path / "packings")
    # the runner's order: the two D 30 runs first (larger), each pair in the study's order
    assert [r.spec for r in runs] == longest_first(list(study.runs), study)
    assert [r.spec.diameter_mm for r in runs] == [30, 30, 20, 20]
    for r in runs:
        n, steps = estimated_cost(r.spec, study.material)
        assert n < 6711  # size factor 1
        assert r.loading_s == pytest.approx(n * steps / (rate * IN_STUDY_EFFICIENCY))
    # the packing is made once per geometry and seed: by the first run that needs it
    n30, n20 = (packing_particles(runs[k].spec, study.material) for k in (0, 2))
    p30 = n30 * packing_steps(n30) / (packing_rate * IN_STUDY_EFFICIENCY)
    p20 = n20 * packing_steps(n20) / (packing_rate * IN_STUDY_EFFICIENCY)
    assert [r.packing_s for r in runs] == pytest.approx([p30, 0.0, p20, 0.0])
    # a cached packing costs nothing; an entry that the next run makes again (its
    # record from before today's arithmetic) costs what a new one does
    key = packing_key(0.03, 0.03, study.material.grading(), 0)
    csv, meta = cache_paths(key, tmp_path / "packings")
    csv.parent.mkdir(parents=True)
    csv.write_text("x")
    meta.write_text(json.dumps({"key": key}))
    stale = run_estimates(study, fake, tmp_path / "packings")
    assert [r.packing_s for r in stale] == pytest.approx([p30, 0.0, p20, 0.0])
    meta.write_text(json.dumps({"key": key, "arithmetic": ARITHMETIC}))
    again = run_estimates(study, fake, tmp_path / "packings")
    assert [r.packing_s for r in again] == pytest.approx([0.0, 0.0, p20, 0.0])


def test_the_throughput_is_measured_once_and_the_cache_file_reused(tmp_path, monkeypatch):
    monkeypatch.delenv("DEM_SIZE_THROUGHPUT", raising=False)
    calls = []

    def fake():
        calls.append(1)
        return Throughput(3e6 + len(calls), 4e6, 6000, "then")

    first, fresh = machine_throughput(measure=fake, root=tmp_path)
    assert fresh and calls == [1] and first.particle_steps_per_s == 3e6 + 1
    stored = json.loads((tmp_path / "throughput.json").read_text())
    assert stored[machine_key()]["particle_steps_per_s"] == 3e6 + 1
    again, fresh = machine_throughput(measure=fake, root=tmp_path)
    assert not fresh and calls == [1] and again == first  # read back, not measured
    new, fresh = machine_throughput(remeasure=True, measure=fake, root=tmp_path)
    assert fresh and calls == [1, 1] and new.particle_steps_per_s == 3e6 + 2
    # another machine or kernel source: its own entry, measured for it
    here = machine_key()
    monkeypatch.setattr(estimate, "machine_key", lambda: "another host")
    other, fresh = machine_throughput(measure=fake, root=tmp_path)
    assert fresh and len(calls) == 3
    assert set(json.loads((tmp_path / "throughput.json").read_text())) == {here, "another host"}
    # a damaged file is measured over, not a crash
    (tmp_path / "throughput.json").write_text("{not json")
    machine_throughput(measure=fake, root=tmp_path)
    assert len(calls) == 4


def test_the_machine_key_names_the_host_cpu_model_and_kernels():
    from dem_size import MODEL_VERSION

    key = machine_key()
    assert f"model {MODEL_VERSION}" in key and f"kernels {estimate.kernel_hash()}" in key
    assert len(estimate.kernel_hash()) == 16


def test_plan_prints_the_wall_time_from_the_cached_throughput(tmp_path, monkeypatch):
    monkeypatch.delenv("DEM_SIZE_THROUGHPUT", raising=False)
    monkeypatch.setenv("DEM_SIZE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(estimate, "measure_throughput",
                        lambda: pytest.fail("measured although cached"))
    path = study_file(tmp_path, diameters=(20,), frictions=(0.0, 0.2))
    study = load_study(path)
    (tmp_path / "cache").mkdir()
    (tmp_path / "cache" / "throughput.json").write_text(json.dumps(
        {machine_key(): {"particle_steps_per_s": 1e3, "packing_particle_steps_per_s": 2e3,
                         "bench_particles": 6000, "measured_utc": "2026-12-15 20:00:00 UTC"}}))
    res = CliRunner().invoke(main, ["plan", str(path), "--workers", "2"])
    assert res.exit_code == 0, res.output
    # two runs of one packing on 2 workers: the first to start (the longer, the
    # steel one) also makes the packing, and that one ends last
    first, second = longest_first(list(study.runs), study)
    n, steps = estimated_cost(first, study.material)
    n_pack = packing_particles(first, study.material)
    seconds = (n * steps / 1e3 + n_pack * packing_steps(n_pack) / 2e3) / IN_STUDY_EFFICIENCY
    assert f"about {seconds / 3600:.1f} h on 2 cores" in res.output
    assert "measured 2026-12-15 20:00:00 UTC" in res.output and "busy" not in res.output
    one = CliRunner().invoke(main, ["plan", str(path), "--workers", "1"])
    n, steps = estimated_cost(second, study.material)
    both = seconds + n * steps / (1e3 * IN_STUDY_EFFICIENCY)
    assert round(both / 3600, 1) != round(seconds / 3600, 1)
    assert f"about {both / 3600:.1f} h on 1 core" in one.output


def test_a_throughput_measured_on_a_busy_machine_says_so():
    busy = Throughput(2e6, 2e6, 6000, "2026-12-15 21:41:01 UTC", load_average=6.4, cores=2)
    assert busy.note() == ("measured 2026-12-15 21:41:01 UTC at a load of 6.4 on 2 cores "
                           "(a busy machine: --remeasure when it is idle)")
    idle = Throughput(5e6, 5e6, 6000, "then", load_average=0.3, cores=2)
    assert idle.note() == "measured then at a load of 0.3 on 2 cores"
    assert Throughput(5e6, 5e6, source="$DEM_SIZE_THROUGHPUT").note() == "$DEM_SIZE_THROUGHPUT"


def test_a_bad_throughput_in_the_environment_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("DEM_SIZE_THROUGHPUT", "fast")
    res = CliRunner().invoke(main, ["plan", str(study_file(tmp_path))])
    assert res.exit_code == 2 and "$DEM_SIZE_THROUGHPUT" in res.output and "'fast'" in res.output


def test_step_factor_by_aspect_ratio_and_friction_from_its_table():
    from dem_size.config.study import STEP_FACTORS, step_factor

    # the table's nodes: H/D 1 lubricated, H/D 2.5 steel
    assert step_factor(1.0, 0.02) == STEP_FACTORS[0][0] == 1.045
    assert step_factor(2.5, 0.2) == STEP_FACTORS[3][1] == 0.841
    # between the nodes, bilinear: H/D 1.75 is halfway from 1.5 (0.780, 1.064) to
    # 2 (0.764, 0.923): (0.772, 0.9935); friction 0.11 halfway from 0.02 to 0.2
    assert step_factor(1.75, 0.11) == pytest.approx((0.772 + 0.9935) / 2, rel=1e-12)
    # H/D 2, friction 0.065: a quarter of the way to steel
    assert step_factor(2.0, 0.065) == pytest.approx(0.764 + 0.25 * (0.923 - 0.764), rel=1e-12)
    # outside the table, its edge: frictionless and glued ends, squat and slender
    assert step_factor(0.5, 0.0) == 1.045
    assert step_factor(3.0, math.inf) == 0.841


def test_estimated_cost_scales_the_steps_by_the_step_factor(tmp_path):
    from dem_size.config.study import estimated_steps, step_factor

    study = load_study(study_file(tmp_path, diameters=(30,), ratios=(1.0, 2.5),
                                  frictions=(0.02, 0.2)))
    for spec in study.runs:
        base = estimated_steps(spec.aspect_ratio * spec.diameter_mm * 1e-3,
                               spec.transits_to_peak, study.material)
        assert estimated_cost(spec, study.material)[1] == round(
            base * step_factor(spec.aspect_ratio, spec.end_friction))
    steps = {(s.aspect_ratio, s.end_friction): estimated_cost(s, study.material)[1]
             for s in study.runs}
    # per unit height a short steel cylinder takes 1.373 / 0.841 of a slender one's
    assert steps[1.0, 0.2] / (steps[2.5, 0.2] / 2.5) == pytest.approx(1.373 / 0.841, rel=1e-4)


def test_plan_gives_the_time_of_the_runs_a_results_folder_still_lacks(tmp_path, monkeypatch):
    from dem_size.store.folder import failed_path, run_path

    monkeypatch.setenv("DEM_SIZE_THROUGHPUT", "1000")  # particle-steps/s, both phases
    monkeypatch.setenv("DEM_SIZE_CACHE", str(tmp_path / "cache"))  # no packing cached
    path = study_file(tmp_path, diameters=(20, 30), frictions=(0.0, 0.2))
    study = load_study(path)
    by = {(r.diameter_mm, r.end_friction): r for r in study.runs}
    out = tmp_path / "res"
    # D 20 lubricated is done, D 20 steel failed: the two D 30 runs are left
    for where, key in ((run_path, (20, 0.0)), (failed_path, (20, 0.2))):
        p = where(out, by[key].run_id(study.material))
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("")
    res = CliRunner().invoke(main, ["plan", str(path), "--workers", "2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    # on 2 workers the first D 30 run makes the packing and the second waits for it:
    # the packing, then the longer of the two loadings (the steel one's)
    n, steel = estimated_cost(by[30, 0.2], study.material)
    lub = estimated_cost(by[30, 0.0], study.material)[1]
    assert steel > lub
    n_pack = packing_particles(by[30, 0.2], study.material)
    seconds = (n * steel * size_factor(n) + n_pack * packing_steps(n_pack)) / (
        1e3 * IN_STUDY_EFFICIENCY)
    assert (f"{out}: 1 done, 1 failed (`run --retry-failed` runs them again); the 2 left: "
            f"about {n * (steel + lub) / 1e9:.2f} G particle-steps, about "
            f"{seconds / 3600:.1f} h on 2 cores") in res.output
    # a folder named but empty: all left; none named and none at results/t: no line
    bare = CliRunner().invoke(main, ["plan", str(path), "--out", str(tmp_path / "none")])
    assert bare.exit_code == 0 and "none: 0 done; the 4 left: about" in bare.output
    monkeypatch.chdir(tmp_path)
    plain = CliRunner().invoke(main, ["plan", str(path)])
    assert plain.exit_code == 0 and "left:" not in plain.output


def test_fixed_ends_take_the_steel_steps_and_the_limit_checks_the_longest_friction(tmp_path):
    from dem_size.config import ConfigError
    from dem_size.config.limits import Limits

    path = study_file(tmp_path, diameters=(20,), ratios=(2.0,), frictions=(0.02, "fixed", 0.2))
    study = load_study(path)
    steps = {str(r.end_friction): estimated_cost(r, study.material)[1] for r in study.runs}
    assert steps["fixed"] == steps["0.2"] > steps["0.02"]
    res = CliRunner().invoke(main, ["plan", str(path)])
    assert res.exit_code == 0, res.output
    assert res.output.count(f" {steps['fixed']:8d} ") == 2  # the fixed and the steel run
    # a step limit between the lubricated run's steps and the steel one's: the
    # study is refused although its first friction is the lubricated one
    between = Limits(steps_per_run=(steps["0.02"] + steps["0.2"]) / 2)
    with pytest.raises(ConfigError, match="would take about"):
        load_study(path, limits=between)


def test_step_factor_refuses_what_is_no_friction_or_aspect_ratio():
    from dem_size.config.study import step_factor

    assert step_factor(2.0, "fixed") == step_factor(2.0, math.inf) == step_factor(2.0, 0.2)
    for bad in (math.nan, -0.1, "glue"):
        with pytest.raises(ValueError):
            step_factor(2.0, bad)
    with pytest.raises(ValueError, match="aspect ratio must be a finite number"):
        step_factor(math.nan, 0.2)
