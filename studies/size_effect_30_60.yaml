# The first size-effect study (issue 7), at 30-60 mm: three diameters spanning a factor of 2, the
# four usual aspect ratios, lubricated (teflon-like) and unlubricated (steel)
# platens, three packings each: 3 x 4 x 2 x 3 = 72 runs of one material and
# one grading. `dem-size plan studies/size_effect_30_60.yaml` gives the cost.
# The diameters are 3 to 6 times the largest aggregate (10 mm; ASTM C31 asks
# for 3): a run costs about D^4 (H/D)^2, and 50/75/100 mm would take 7.7 times
# as long, about 16 h on 2 cores, against the 2.0 h these took (measured,
# README.md; results in docs/results/size_effect_30_60/, of model version 3
# and the default concrete of issue 7, kept as configs/concrete_issue7.yaml).
name: size_effect_30_60
material: ../configs/concrete_issue7.yaml
specimen:
  diameter_mm: [30, 45, 60]
  aspect_ratio: [1.0, 1.5, 2.0, 2.5]
loading:
  end_friction: [0.02, 0.2]           # lubricated, steel
  transits_to_peak: 240               # the default: peak stress within 2 % of converged
replicates: 3
first_seed: 0
