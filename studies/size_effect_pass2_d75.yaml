# A second pass of studies/size_effect.yaml (issue 18), seed 0: H/D 1.5 and 2.5
# under steel platens at D 75 mm (the aspect-ratio factors at a second
# diameter). Its runs are runs of the full study (the same ids).
name: size_effect
material: ../configs/concrete.yaml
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
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
