# The 50 mm cylinders of seed 0 (H/D 1, 2, 2.5, both frictions) of
# studies/size_effect.yaml (the same ids), run again beside
# studies/rolling_d50.yaml so that the rolling resistance is read against
# the same packings: a packing made today is not the one of the first pass
# (docs/calibration.md, "Rolling resistance").
name: size_effect
material: ../configs/concrete.yaml
overrides:
  # the default concrete before 2026-12-21, without the surface compensation
  # (docs/calibration.md, "The default with the surface compensation"): the
  # study files named below meant that concrete until then, and these runs
  # keep their ids
  bonds.surface_compensation: 0
specimen:
  diameter_mm: [50]
  aspect_ratio: [1.0, 2.0, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
