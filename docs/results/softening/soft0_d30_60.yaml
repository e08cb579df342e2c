# Issue 18, the energetic lever (docs/calibration.md, "The bonds' softening and
# the diameter"): today's default at D 30, 45 and 60 mm, H/D 2, steel platens, three
# packings: with both bond families brittle in tension (softening_ratio 0, the default 1).
# From the repository root:
#   dem-size run docs/results/softening/soft0_d30_60.yaml --out results/soft0 --workers 1
name: soft0
material: ../../../configs/concrete.yaml
overrides:
  bonds.mm.softening_ratio: 0.0
  bonds.itz.softening_ratio: 0.0
specimen:
  diameter_mm: [30, 45, 60]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
