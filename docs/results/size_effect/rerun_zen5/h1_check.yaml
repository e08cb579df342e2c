# D 75 and D 100 mm at H/D 1, seed 0, both frictions: runs of studies/size_effect.yaml (the same ids),
# made again on 2026-12-24 evening with the broken bonds out of reach taken out between rebuilds
# (2ef08fc), to check at larger sizes that the numbers are those of the study
# (docs/results/size_effect/surface/summary.csv) bit for bit. From the repository root:
#   dem-size run docs/results/size_effect/rerun_zen5/h1_check.yaml --out results/h1_check --workers 2
name: h1_check
material: ../../../../configs/concrete.yaml
specimen:
  diameter_mm: [75, 100]
  aspect_ratio: [1.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
