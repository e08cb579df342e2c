# Issue 18, a sparser bond network (docs/calibration.md, "A sparser bond network
# and the diameter"): today's default at D 30 and 60 mm, H/D 2, steel platens, three
# packings, with the bond distance factor gamma 0.25 (the default 0.5): about 10.4 bonds
# per sphere in the core instead of about 15. Nothing else changes, so the modulus and the
# strength fall; what is read is the paired trend with the diameter and the share
# of bonds broken before the peak (scripts/damage_at_peak.py).
# From the repository root:
#   dem-size run docs/results/sparse/gamma025_d30_60.yaml --out results/gamma025 --workers 1
name: gamma025
material: ../../../configs/concrete.yaml
overrides:
  bonds.gamma: 0.25
specimen:
  diameter_mm: [30, 60]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
