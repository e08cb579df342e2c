# The lever "bond-strength heterogeneity" of issue 18 at laboratory sizes:
# today's default with a correlated strength field (Weibull modulus 5 for both
# bond families, correlation length 10 mm = d_max), D 100, H/D 2, both frictions, seed 2, paired with the study's runs of
# today's default on the same packings (docs/results/size_effect/surface/summary.csv).
# From the repository root:
#   dem-size run docs/results/size_effect/field_d100_seed2.yaml --out results/field_d100_seed2 --workers 1
name: field_d100_seed2
material: ../../../configs/concrete.yaml
overrides:
  bonds.mm.strength_weibull_modulus: 5
  bonds.itz.strength_weibull_modulus: 5
  bonds.strength_correlation_length_mm: 10
specimen:
  diameter_mm: [100]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2, 0.02]
  transits_to_peak: 240
replicates: 1
first_seed: 2
