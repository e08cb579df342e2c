# The companion of studies/size_effect.yaml (issue 18): the same concrete,
# diameters and packings, at H/D 2 under steel platens, but cored from a larger
# packing instead of cast in the mould, so that the wall layer's effect on the
# strength and its trend with the diameter is measured at laboratory sizes, not
# assumed. 3 diameters x 3 packings = 9 runs; the cast runs they are compared
# with are the size-effect study's own (same seeds, H/D 2, end friction 0.2).
name: size_effect_cored
material: ../configs/concrete.yaml
specimen:
  diameter_mm: [50, 75, 100]
  aspect_ratio: [2.0]
  preparation: [cored]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
