name: candidate_d30
material: ../configs/concrete_candidate.yaml
# The replicated check of the candidate concrete (docs/calibration.md, The
# lever search of issue 18): D 30 mm, every aspect ratio, both frictions, 3
# packings; about 25 minutes on 2 cores.
specimen:
  diameter_mm: [30]
  aspect_ratio: [1.0, 1.5, 2.0, 2.5]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
