name: candidate_triaxial_d30
material: ../configs/concrete_candidate.yaml
# The triaxial test of the candidate concrete (docs/calibration.md): D 30 mm,
# H/D 2, steel platens, P = 0-8 MPa (up to about 0.2 f_c), 3 packings; the
# report fits Richart's k. About 10 minutes on one core.
specimen:
  diameter_mm: [30]
  aspect_ratio: [2.0]
loading:
  end_friction: [0.2]
  confinement_mpa: [0, 2, 4, 8]
  transits_to_peak: 240
replicates: 3
first_seed: 0
