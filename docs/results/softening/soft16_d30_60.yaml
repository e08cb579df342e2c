# Issue 18, the energetic lever (docs/calibration.md, "The bonds' softening and
# the diameter"): today's default at D 30 and 60 mm, H/D 2, steel platens, three
# packings: with both bond families softening to 17 times the onset opening (softening_ratio 16, the default 1).
# From the repository root:
#   dem-size run docs/results/softening/soft16_d30_60.yaml --out results/soft16 --workers 1
name: soft16
material: ../../../configs/concrete.yaml
overrides:
  bonds.mm.softening_ratio: 16.0
  bonds.itz.softening_ratio: 16.0
specimen:
  diameter_mm: [30, 60]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
