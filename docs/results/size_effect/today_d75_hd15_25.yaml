# Today's default (the surface compensation on, configs/concrete.yaml) at D 75,
# H/D 1.5 and 2.5 on the packing of seed 1, both frictions: runs of
# studies/size_effect.yaml (the same ids), paired with its H/D 1 and 2 runs on
# that packing. From the repository root:
#   dem-size run docs/results/size_effect/today_d75_hd15_25.yaml --out results/today_d75_hd15_25 --workers 1
name: today_d75_hd15_25
material: ../../../configs/concrete.yaml
specimen:
  diameter_mm: [75]
  aspect_ratio: [1.5, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.2, 0.02]
  transits_to_peak: 240
replicates: 1
first_seed: 1
