# One D 75 mm, H/D 2 run of studies/size_effect.yaml (steel platens, seed 0), made by model
# version 5 with one worker while bench_throughput.py ran on the other core: the in-study
# throughput against the bench at 33,000 spheres (BENCHMARKS.md, "The broken bonds handed
# over"). From the repository root:
#   dem-size run docs/results/size_effect/model5/d75_hd2.yaml --out results/d75_bench --workers 1
name: size_effect_d75_hd2
material: ../../../../configs/concrete.yaml
specimen:
  diameter_mm: [75]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]                 # steel
  transits_to_peak: 240
replicates: 1
first_seed: 0
