"""Study files: expansion into runs, run ids, and refusal of bad studies."""

from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import ConfigError
from dem_size.config.study import load_study

ROOT = Path(__file__).resolve().parents[1]
BASE = {"name": "t", "material": str(ROOT / "configs" / "concrete.yaml"),
        "specimen": {"diameter_mm": [50, 100], "aspect_ratio": [1.0, 1.5, 2.0]},
        "loading": {"end_friction": [0.0, "fixed"]}, "replicates": 3}


def write(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def test_runs_are_the_product_of_the_lists_times_the_replicates(tmp_path):
    study = load_study(write(tmp_path, BASE))
    assert len(study.runs) == 2 * 3 * 2 * 3
    assert {r.seed for r in study.runs} == {0, 1, 2}
    assert {r.end_friction for r in study.runs} == {0.0, "fixed"}
    ids = [r.run_id(study.material) for r in study.runs]
    assert len(set(ids)) == len(ids)


def test_run_ids_are_stable_and_follow_the_material(tmp_path):
    a = load_study(write(tmp_path, BASE))
    b = load_study(write(tmp_path, BASE, "again.yaml"))
    assert [r.run_id(a.material) for r in a.runs] == [r.run_id(b.material) for r in b.runs]
    more = dict(BASE, specimen={"diameter_mm": [50, 100, 150], "aspect_ratio": [1.0, 1.5, 2.0]})
    c = load_study(write(tmp_path, more, "more.yaml"))
    old = {r.run_id(a.material) for r in a.runs}
    new = {r.run_id(c.material) for r in c.runs}
    assert old < new and len(new - old) == 18  # adding a value adds only its runs
    changed = dict(BASE, overrides={"bonds.mm.modulus_gpa": 31})
    d = load_study(write(tmp_path, changed, "changed.yaml"))
    assert not old & {r.run_id(d.material) for r in d.runs}  # material change: all new


def test_material_path_is_relative_to_the_study_file():
    study = load_study(ROOT / "studies" / "quick.yaml")
    assert Path(study.material.source) == (ROOT / "configs" / "concrete.yaml").resolve()


@pytest.mark.parametrize("change, words", [
    ({"specimen": {"diameter_mm": [50, -100], "aspect_ratio": [2]}}, "'specimen.diameter_mm'"),
    ({"specimen": {"diameter_mm": [], "aspect_ratio": [2]}}, "empty list"),
    ({"loading": {"end_friction": ["slippery"]}}, "'loading.end_friction'"),
    ({"replicates": 0}, "'replicates'"),
    ({"specimen": {"diameter": [50], "aspect_ratio": [2]}}, "did you mean 'specimen.diameter_mm'"),
    ({"replicate": 3}, "did you mean 'replicates'"),
    ({"overrides": {"bonds.gama": 0.3}}, "did you mean 'bonds.gamma'"),
    ({"overrides": {"bonds.gamma": -1}}, "'bonds.gamma' must be a number > 0"),
    ({"name": "../x"}, "'name'"),
])
def test_bad_studies_are_refused_with_file_and_key(tmp_path, change, words):
    path = write(tmp_path, dict(BASE, **change))
    with pytest.raises(ConfigError) as err:
        load_study(path)
    assert str(path) in str(err.value) and words in str(err.value)


def test_missing_and_syntax_errors(tmp_path):
    data = dict(BASE)
    del data["loading"]
    with pytest.raises(ConfigError, match="missing key 'loading.end_friction'"):
        load_study(write(tmp_path, data))
    bad = write(tmp_path, "name: x\nspecimen:\n  diameter_mm: [50\n", "bad.yaml")
    with pytest.raises(ConfigError, match="line"):
        load_study(bad)


def test_plan_lists_the_runs_and_exits_2_on_a_bad_study(tmp_path):
    runner = CliRunner()
    ok = runner.invoke(main, ["plan", str(ROOT / "studies" / "quick.yaml")])
    assert ok.exit_code == 0 and "8 runs" in ok.output
    assert len([l for l in ok.output.splitlines() if l[:1].isalnum() and " 0 " in l]) >= 1
    bad = runner.invoke(main, ["plan", str(write(tmp_path, dict(BASE, replicates=-1)))])
    assert bad.exit_code == 2 and "'replicates'" in bad.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]  # nothing written
