# Issue 18, the candidate of a sparser bond network (concrete_sparse.yaml) at
# D 30 and 60 mm, H/D 2, steel platens, three packings, each cored from a
# larger packing (no mould wall layer) (docs/calibration.md, "A sparser bond
# network and the diameter"): against the cast runs of sparse_hd_d30_60, how much
# of the diameter trend comes from the cast packing's core density, which falls
# with the diameter.
# From the repository root:
#   dem-size run docs/results/sparse/sparse_cored_d30_60.yaml --out results/sparse_cored_d30_60 --workers 1
name: sparse_cored_d30_60
material: concrete_sparse.yaml
specimen:
  diameter_mm: [30, 60]
  aspect_ratio: [2.0]
  preparation: [cored]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
