# The first pass of studies/size_effect.yaml (issue 18), seed 0 only: every
# aspect ratio and both frictions at D 50 mm. Its runs are runs of the full
# study (the same ids), so `dem-size run studies/size_effect.yaml --out` the
# same folder later runs only the rest. studies/size_effect_pass1_large.yaml is
# its other half.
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
  aspect_ratio: [1.0, 1.5, 2.0, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
