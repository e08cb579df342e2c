# Surface compensation (bonds.surface_compensation: 1) at H/D 1 on the D 100
# packing of seed 1, both frictions (its H/D 2 pair: surface_d100.yaml); the
# D 75 ones are in surface_hd1.yaml. From the repository root:
#   dem-size run docs/results/size_effect/surface_hd1_d100.yaml --out results/surface_hd1_d100 --workers 1
name: surface_hd1
material: ../../../configs/concrete.yaml
overrides:
  bonds.surface_compensation: 1
specimen:
  diameter_mm: [100]
  aspect_ratio: [1.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 1
