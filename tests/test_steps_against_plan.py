"""scripts/steps_against_plan.py: a run's steps over its planned steps, by
aspect ratio and friction, and the plan re-weighted by the groups' means, against
numbers worked out by hand."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import h5py

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import steps_against_plan  # noqa: E402


def planned(rid, hd, mu, particles, steps):
    return {"run_id": rid, "diameter_mm": 50.0, "aspect_ratio": hd, "end_friction": mu,
            "estimated_particles": particles, "estimated_steps": steps}


def test_steps_over_the_plan_by_group_and_the_plan_reweighted(tmp_path, capsys):
    runs = [planned("a" * 16, 1.0, 0.2, 100, 1000), planned("b" * 16, 1.0, 0.2, 100, 1000),
            planned("c" * 16, 2.0, 0.02, 200, 2000), planned("d" * 16, 2.0, 0.02, 200, 2000)]
    (tmp_path / "plan.json").write_text(json.dumps({"runs": runs}))
    (tmp_path / "runs").mkdir()
    # a and b ran 1.2 and 1.4 times their steps, c 0.5 times; d is not run
    for rid, steps in (("a" * 16, 1200), ("b" * 16, 1400), ("c" * 16, 1000)):
        with h5py.File(tmp_path / "runs" / f"{rid}.h5", "w") as f:
            f.attrs["run_id"], f.attrs["steps"] = rid, steps
    steps_against_plan.main([str(tmp_path)])
    out = capsys.readouterr().out
    assert "H/D 1, friction 0.2: mean 1.300 over 2" in out
    assert "H/D 2, friction 0.02: mean 0.500 over 1" in out
    # plan: 2 x 100 x 1000 + 2 x 200 x 2000 = 1.0e6; re-weighted: 2e5 x 1.3 + 8e5 x 0.5 = 6.6e5
    assert "3 runs" in out and "(0.660 of the plan)" in out


def test_a_study_file_gives_todays_estimate_of_its_runs(tmp_path, capsys):
    from dem_size.batch.runner import plan_record
    from dem_size.config.study import load_study

    root = Path(__file__).resolve().parents[1]
    study = tmp_path / "s.yaml"
    study.write_text(json.dumps({
        "name": "t", "material": str(root / "configs" / "concrete.yaml"),
        "specimen": {"diameter_mm": [30], "aspect_ratio": [1.0]},
        "loading": {"end_friction": [0.02, 0.2], "transits_to_peak": 40}}))
    plan = plan_record(load_study(study))["runs"]
    lub, steel = sorted(plan, key=lambda r: r["end_friction"])
    (tmp_path / "r" / "runs").mkdir(parents=True)
    # the folder's plan.json, of an older estimate (twice the steps), is not read
    stale = [{**r, "estimated_steps": 2 * r["estimated_steps"]} for r in plan]
    (tmp_path / "r" / "plan.json").write_text(json.dumps({"runs": stale}))
    # the lubricated run took 0.9 times its estimate; the steel one is not run
    with h5py.File(tmp_path / "r" / "runs" / f"{lub['run_id']}.h5", "w") as f:
        f.attrs["run_id"], f.attrs["steps"] = lub["run_id"], 0.9 * lub["estimated_steps"]
    steps_against_plan.main([str(study), str(tmp_path / "r")])
    out = capsys.readouterr().out
    assert "H/D 1, friction 0.02: mean 0.900 over 1: 0.90 (D 30)" in out
    # re-weighted: the lubricated run's share of the plan at 0.9, the steel one's at 1
    share = lub["estimated_steps"] / (lub["estimated_steps"] + steel["estimated_steps"])
    assert "1 runs" in out and f"({0.9 * share + (1 - share):.3f} of the plan)" in out
