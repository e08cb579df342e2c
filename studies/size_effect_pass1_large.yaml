# The first pass of studies/size_effect.yaml (issue 18), seed 0 only: H/D 1 and
# 2, both frictions, at D 75 and 100 mm (the aspect-ratio effect at the largest
# diameter and the diameter trend at H/D 2). Its runs are runs of the full study
# (the same ids); with studies/size_effect_pass1_d50.yaml it is 16 of the 72.
name: size_effect
material: ../configs/concrete.yaml
overrides:
  # the default concrete before 2026-12-21, without the surface compensation
  # (docs/calibration.md, "The default with the surface compensation"): the
  # study files named below meant that concrete until then, and these runs
  # keep their ids
  bonds.surface_compensation: 0
specimen:
  diameter_mm: [75, 100]
  aspect_ratio: [1.0, 2.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
