# The cored D 75 mm, H/D 2 run of seed 0 of size_effect_cored.yaml,
# made again on 2026-12-25 with the packing DEM's list taken from a wider one
# (BENCHMARKS.md, "Packing generation against the run"): their packing's share
# of the run, and their figures against the study's rows (compare_runs.py).
name: size_effect_cored
material: ../../../configs/concrete.yaml
specimen:
  diameter_mm: [75]
  aspect_ratio: [2.0]
  preparation: [cored]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
