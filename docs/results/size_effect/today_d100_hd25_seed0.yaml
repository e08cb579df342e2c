# Today's default (the surface compensation on, configs/concrete.yaml) at D 100,
# H/D 2.5 on the packing of seed 0, end friction 0.02, 0.2: runs of
# studies/size_effect.yaml (the same ids).
# From the repository root:
#   dem-size run docs/results/size_effect/today_d100_hd25_seed0.yaml --out results/today_d100_hd25_seed0 --workers 1
name: today_d100_hd25_seed0
material: ../../../configs/concrete.yaml
specimen:
  diameter_mm: [100]
  aspect_ratio: [2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
