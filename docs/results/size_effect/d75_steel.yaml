# The part of studies/size_effect_pass3_h2.yaml that ran on its own (issue 18):
# seeds 1 and 2 of D 75, H/D 2, steel ends (0.2), so that the diameter trend at H/D 2
# has three packings at every diameter. Its runs are runs of the full study
# (the same ids). From the repository root:
#   dem-size run docs/results/size_effect/d75_steel.yaml --out results/d75steel
name: size_effect
material: ../../../configs/concrete.yaml
overrides:
  # the default concrete before 2026-12-21, without the surface compensation
  # (docs/calibration.md, "The default with the surface compensation"): the
  # study files named below meant that concrete until then, and these runs
  # keep their ids
  bonds.surface_compensation: 0
specimen:
  diameter_mm: [75]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 2
first_seed: 1
