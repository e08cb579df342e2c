# Two runs of studies/size_effect.yaml (D 50 mm, lubricated, seed 0, H/D 1 and 2.5:
# the same ids) of unequal length on two workers: the long one runs alone once the
# short one ends. Run with and without the threads taken up mid-run
# (execute.ThreadGrant), 2026-12-24. From the repository root:
#   dem-size run docs/results/size_effect/rerun_zen5/grant_ab.yaml --out results/grant_new --workers 2
name: grant_ab
material: ../../../../configs/concrete.yaml
specimen:
  diameter_mm: [50]
  aspect_ratio: [1.0, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02]
  transits_to_peak: 240
replicates: 1
first_seed: 0
