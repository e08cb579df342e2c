# The confined (triaxial) test of the default concrete (issue 18's calibration):
# a 50 x 100 mm cylinder under steel platens at lateral pressures of 0, 2, 4 and
# 8 MPa (up to 0.2 f_c), seed 0. `dem-size report` fits Richart's
# f_cc = f_c + k P (docs/calibration.md, The default of issue 18). The P = 0 run
# is the D 50, H/D 2, steel, seed 0 run of studies/size_effect.yaml (same id).
name: triaxial_d50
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
loading:
  end_friction: [0.2]
  confinement_mpa: [0, 2, 4, 8]
replicates: 1
first_seed: 0
