# D 50 mm of studies/size_effect.yaml (the same 24 run ids), run again on 2026-12-24 on an AMD EPYC
# of family 26 (AVX-512): the in-study throughput over a study of many runs, the plan against
# its runs, and whether the numbers repeat on another CPU. From the repository root:
#   dem-size run docs/results/size_effect/rerun_zen5/d50.yaml --out results/rerun_d50 --workers 2
name: size_effect_d50_rerun
material: ../../../../configs/concrete.yaml
specimen:
  diameter_mm: [50]
  aspect_ratio: [1.0, 1.5, 2.0, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]           # lubricated, steel
  transits_to_peak: 240               # the default: peak stress within 2 % of converged
replicates: 3
first_seed: 0
