# A lever on the surface layer's load deficit (D 50, H/D 2, lubricated, seed 0):
# the default concrete with one change, read by scripts/platen_pressure.py
# against the same packing without it (d92aa440cabd6565).
name: lever_sr03
material: ../../../configs/concrete.yaml
overrides:
  # the default before 2026-12-21 (no surface compensation; docs/calibration.md,
  # "The default with the surface compensation"), which these runs were made with
  bonds.surface_compensation: 0
  bonds.mm.shear_ratio: 0.3
  bonds.itz.shear_ratio: 0.3
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.02]
  transits_to_peak: 240
replicates: 1
first_seed: 0
