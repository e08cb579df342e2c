# The default concrete on the lab-size study's D 50 packings at H/D 1, 1.5 and
# 2.5 (seeds 0-2, both frictions): runs of studies/size_effect.yaml (the same
# ids), run on one machine so that surface_d50_hd.yaml's runs pair with them.
# From the repository root:
#   dem-size run docs/results/size_effect/base_d50_hd.yaml --out results/base_d50_hd --workers 1
name: size_effect
material: ../../../configs/concrete.yaml
overrides:
  # the default concrete before 2026-12-21, without the surface compensation
  # (docs/calibration.md, "The default with the surface compensation"): the
  # study files named below meant that concrete until then, and these runs
  # keep their ids
  bonds.surface_compensation: 0
specimen:
  diameter_mm: [50]
  aspect_ratio: [1.0, 1.5, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
