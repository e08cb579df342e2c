# Issue 18, the candidate of a sparser bond network (concrete_sparse.yaml) at
# D 45 mm, H/D 2, steel platens (between the D 30 and 60 of sparse_hd_d30_60), three packings (docs/calibration.md,
# "A sparser bond network and the diameter").
# From the repository root:
#   dem-size run docs/results/sparse/sparse_d45.yaml --out results/sparse_d45 --workers 1
name: sparse_d45
material: concrete_sparse.yaml
specimen:
  diameter_mm: [45]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
