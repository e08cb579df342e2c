# The 50 mm cylinders of seed 0 (H/D 1, 2, 2.5, both frictions) of
# studies/size_effect.yaml (the same ids), run again beside
# studies/rolling_d50.yaml so that the rolling resistance is read against
# the same packings: a packing made today is not the one of the first pass
# (docs/calibration.md, "Rolling resistance").
name: size_effect
material: ../configs/concrete.yaml
specimen:
  diameter_mm: [50]
  aspect_ratio: [1.0, 2.0, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
