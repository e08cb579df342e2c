# A second pass of studies/size_effect.yaml (issue 18): seeds 1 and 2 of D 50,
# H/D 2, both frictions (the scatter of the smallest diameter, against which the
# diameter trend is read). Its runs are runs of the full study (the same ids).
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
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 2
first_seed: 1
