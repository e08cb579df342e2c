# Surface compensation (bonds.surface_compensation: 1) at H/D 1 on the D 75
# packings of seeds 0-1 and the D 100 packing of seed 1, both frictions, so that
# f(1) / f(2) is measured with it at every diameter (its H/D 2 runs:
# surface_d75.yaml and surface_d100.yaml, seed 1). From the repository root:
#   dem-size run docs/results/size_effect/surface_hd1.yaml --out results/surface_hd1 --workers 1
name: surface_hd1
material: ../../../configs/concrete.yaml
overrides:
  bonds.surface_compensation: 1
specimen:
  diameter_mm: [75]
  aspect_ratio: [1.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 2
first_seed: 0
