# One D 100 mm, H/D 1 run of studies/size_effect.yaml (steel platens, seed 0), made by model
# version 4 (git worktree of 285d1c5) and model version 5 side by side on 2026-12-25, one
# worker each: the handover's speed and what it moves at 39,943 spheres. From the repository
# root:
#   dem-size run docs/results/size_effect/model5/d100_hd1.yaml --out results/d100_hd1 --workers 1
name: size_effect_d100_hd1
material: ../../../../configs/concrete.yaml
specimen:
  diameter_mm: [100]
  aspect_ratio: [1.0]
  preparation: [cast]
loading:
  end_friction: [0.2]                 # steel
  transits_to_peak: 240
replicates: 1
first_seed: 0
