# Surface compensation (bonds.surface_compensation: 1) on the lab-size study's
# D 50 packings at H/D 1, 1.5 and 2.5 (seeds 0-2, both frictions), so that the
# aspect-ratio factors are measured with it (its H/D 2 runs: surface_d50.yaml).
# From the repository root:
#   dem-size run docs/results/size_effect/surface_d50_hd.yaml --out results/surface_d50_hd --workers 1
name: surface_d50_hd
material: ../../../configs/concrete.yaml
overrides:
  bonds.surface_compensation: 1
specimen:
  diameter_mm: [50]
  aspect_ratio: [1.0, 1.5, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
