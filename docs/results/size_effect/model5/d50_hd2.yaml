# The 6 D 50 mm, H/D 2 runs of studies/size_effect.yaml, made by model version 4
# (git worktree of 285d1c5) and model version 5 side by side on 2026-12-25, one worker
# each: the speed of the broken bonds' handover (BENCHMARKS.md, "The broken bonds handed
# over"). From the repository root:
#   dem-size run docs/results/size_effect/model5/d50_hd2.yaml --out results/d50_hd2 --workers 1
name: size_effect_d50_hd2
material: ../../../../configs/concrete.yaml
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]           # lubricated, steel
  transits_to_peak: 240
replicates: 3
first_seed: 0
