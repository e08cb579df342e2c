"""A study's steps against `dem-size plan`'s estimate, per aspect ratio and end
friction: where the plan's run times go wrong (BENCHMARKS.md, issue 17).

    python scripts/steps_against_plan.py results/size_effect_sc [more run folders]
    python scripts/steps_against_plan.py studies/size_effect.yaml results/size_effect_sc

The first folder's plan.json gives each run's estimated steps and particles (the
estimate of the `dem-size run` that wrote it), or, where the first argument is a
study file, today's estimate of its runs (`batch.runner.plan_record`); the run
files of every folder named (its runs/*.h5) give what they took. Prints per
group the done runs' steps / estimate (by diameter), their mean, and the plan's
total re-weighted by those means.
"""
from __future__ import annotations

import collections
import sys
from pathlib import Path

from dem_size.store.folder import read_plan, runs_dir
from dem_size.store.runfile import read_attrs


def main(folders: list[str]) -> None:
    if folders and folders[0].endswith((".yaml", ".yml")):
        from dem_size.batch.runner import plan_record
        from dem_size.config.study import load_study

        first, folders = plan_record(load_study(folders[0])), folders[1:]
    else:
        first = read_plan(Path(folders[0]))
        if first is None:
            sys.exit(f"{folders[0]}: no plan.json (not a study's results folder)")
    plan = {r["run_id"]: r for r in first["runs"]}
    seen, groups = set(), collections.defaultdict(list)
    for folder in folders:
        for path in sorted(runs_dir(Path(folder)).glob("*.h5")):
            a = read_attrs(path)
            rid = a["run_id"]
            if rid in seen or rid not in plan:
                continue
            seen.add(rid)
            r = plan[rid]
            groups[(r["aspect_ratio"], str(r["end_friction"]))].append(
                (r["diameter_mm"], a["steps"] / r["estimated_steps"]))
    mean = {}
    for key in sorted(groups):
        v = sorted(groups[key])
        mean[key] = sum(x for _, x in v) / len(v)
        cells = " ".join(f"{x:.2f} (D {d:g})" for d, x in v)
        print(f"H/D {key[0]:g}, friction {key[1]}: mean {mean[key]:.3f} over {len(v)}: {cells}")
    est = sum(r["estimated_particles"] * r["estimated_steps"] for r in plan.values())
    got = sum(r["estimated_particles"] * r["estimated_steps"]
              * mean.get((r["aspect_ratio"], str(r["end_friction"])), 1.0) for r in plan.values())
    print(f"{len(seen)} runs; the plan's {est / 1e9:.1f} G particle-steps re-weighted by the "
          f"groups' means: {got / 1e9:.1f} G ({got / est:.3f} of the plan)")


if __name__ == "__main__":
    main(sys.argv[1:])
