# Pass 5 of studies/size_effect.yaml (issue 18): seed 0 of D 75, H/D 1.5 and
# 2.5, lubricated ends (0.02), so that the lubricated spread over H/D is
# measured at D 75 over every aspect ratio. Its runs are runs of the full
# study (the same ids). From the repository root:
#   dem-size run docs/results/size_effect/pass5_d75_lub.yaml --out results/pass5 --workers 1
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
  aspect_ratio: [1.5, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02]
  transits_to_peak: 240
replicates: 1
first_seed: 0
