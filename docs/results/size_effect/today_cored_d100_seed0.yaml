# Today's default (the surface compensation on, configs/concrete.yaml): the
# D 100 runs of studies/size_effect_cored.yaml (the same ids), the cored
# companion at H/D 2 under steel on the packing of seed 0, against the
# size-effect study's cast D 100 runs. From the repository root:
#   dem-size run docs/results/size_effect/today_cored_d100_seed0.yaml --out results/today_cored_d100_seed0 --workers 1
name: today_cored_d100_seed0
material: ../../../configs/concrete.yaml
specimen:
  diameter_mm: [100]
  aspect_ratio: [2.0]
  preparation: [cored]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
