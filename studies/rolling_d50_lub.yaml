# The lubricated half of studies/rolling_d50.yaml (the same runs and ids): the
# default concrete with contacts.rolling_friction 0.2 on the 50 mm cylinders,
# H/D 1, 2, 2.5, end friction 0.02, seed 0; the case that the lubricated
# spread over H/D of issue 18 hangs on (the slender cylinder's weakness).
name: rolling_d50
material: ../configs/concrete.yaml
overrides:
  # the default before 2026-12-21 (no surface compensation; docs/calibration.md,
  # "The default with the surface compensation"), which these runs were made with
  bonds.surface_compensation: 0
  contacts.rolling_friction: 0.2
specimen:
  diameter_mm: [50]
  aspect_ratio: [1.0, 2.0, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02]
  transits_to_peak: 240
replicates: 1
first_seed: 0
