# The size-effect study at laboratory sizes (issue 18): diameters 50, 75 and
# 100 mm (5 to 10 times the largest aggregate, the range laboratories test), the
# four usual aspect ratios, lubricated (teflon-like) and steel platens, three
# packings each: 3 x 4 x 2 x 3 = 72 runs of the default concrete, cast in the
# mould (the preparation the calibration used). Since 2026-12-21 the default has
# the surface compensation on (docs/calibration.md, "The default with the
# surface compensation"), and so these runs are new ones: their results are in
# docs/results/size_effect/surface/; the runs of the default before it (45 of
# 72) are in docs/results/size_effect/ and its pass files. `dem-size plan
# studies/size_effect.yaml` gives the cost (a run costs about D^4 (H/D)^2);
# studies/size_effect_cored.yaml is its companion with cored specimens, and
# studies/size_effect_30_60.yaml the first study at 30-60 mm.
name: size_effect
material: ../configs/concrete.yaml
specimen:
  diameter_mm: [50, 75, 100]
  aspect_ratio: [1.0, 1.5, 2.0, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]           # lubricated, steel
  transits_to_peak: 240               # the default: peak stress within 2 % of converged
replicates: 3
first_seed: 0
