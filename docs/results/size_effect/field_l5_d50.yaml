# The lever "bond-strength heterogeneity" of issue 18 at laboratory sizes:
# today's default with a correlated strength field (Weibull modulus 5 for both
# bond families, correlation length 5 mm = d_max / 2), D 50, H/D 2, both frictions, seeds 0-2, paired with the study's runs of
# today's default on the same packings (docs/results/size_effect/surface/summary.csv).
# From the repository root:
#   dem-size run docs/results/size_effect/field_l5_d50.yaml --out results/field_l5_d50 --workers 1
name: field_l5_d50
material: ../../../configs/concrete.yaml
overrides:
  bonds.mm.strength_weibull_modulus: 5
  bonds.itz.strength_weibull_modulus: 5
  bonds.strength_correlation_length_mm: 5
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
