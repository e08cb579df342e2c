# Issue 18, the candidate of a sparser bond network (concrete_sparse.yaml) at
# D 50 mm, H/D 2, steel platens, three packings (docs/calibration.md,
# "A sparser bond network and the diameter"); with sparse_d100_h2 the diameter
# trend over the laboratory sizes.
# From the repository root:
#   dem-size run docs/results/sparse/sparse_d50_h2.yaml --out results/sparse_d50_h2 --workers 1
name: sparse_d50_h2
material: concrete_sparse.yaml
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
