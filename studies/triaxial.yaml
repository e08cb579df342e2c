# The confined (triaxial) test of the concrete of issue 7 (issue 16; the default then): a 45 x 90 mm
# cylinder under steel platens at lateral pressures of 0 (uniaxial), 2, 4 and
# 8 MPa (up to 0.2 f_c), three packings. `dem-size report` fits the peaks to
# Richart's f_cc = f_c + k P (docs/results/triaxial/).
name: triaxial
material: ../configs/concrete_issue7.yaml   # the default when it ran (docs/results/triaxial/)
specimen:
  diameter_mm: [45]
  aspect_ratio: [2.0]
loading:
  end_friction: [0.2]
  confinement_mpa: [0, 2, 4, 8]       # 0 = uniaxial compression; > 0: a membrane at P
replicates: 3
first_seed: 0
