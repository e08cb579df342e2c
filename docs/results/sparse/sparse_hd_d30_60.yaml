# Issue 18, the candidate of a sparser bond network (concrete_sparse.yaml) at
# D [30, 60] mm, H/D 1 and 2, both frictions, three packings (docs/calibration.md,
# "A sparser bond network and the diameter").
# From the repository root:
#   dem-size run docs/results/sparse/sparse_hd_d30_60.yaml --out results/sparse_hd_d30_60 --workers 1
name: sparse_hd_d30_60
material: concrete_sparse.yaml
specimen:
  diameter_mm: [30, 60]
  aspect_ratio: [1.0, 2.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
