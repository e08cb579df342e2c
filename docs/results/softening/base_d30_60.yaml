# Issue 18, the energetic lever (docs/calibration.md, "The bonds' softening and
# the diameter"): today's default at D 30, 45 and 60 mm, H/D 2, steel platens, three
# packings: the baseline of the softening-ratio screen (soft4_d30_60.yaml).
# From the repository root:
#   dem-size run docs/results/softening/base_d30_60.yaml --out results/soft_base --workers 1
name: soft_base
material: ../../../configs/concrete.yaml
specimen:
  diameter_mm: [30, 45, 60]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
