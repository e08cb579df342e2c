# Seeds 1 and 2 of the lab-size study's D 50, H/D 2 runs (both frictions), the
# default concrete, rerun on the machine of the surface-compensation runs so
# that those pair with runs of the same machine (the same ids as
# studies/size_effect.yaml's; summary.csv's figures for them came from
# another machine, and a DEM run's figures differ in their last percent across
# machines whose compiled kernels round differently). From the repository root:
#   dem-size run docs/results/size_effect/base_d50_seeds12.yaml --out results/base_d50 --workers 1
name: size_effect
material: ../../../configs/concrete.yaml
overrides:
  # the default concrete before 2026-12-21, without the surface compensation
  # (docs/calibration.md, "The default with the surface compensation"): the
  # study files named below meant that concrete until then, and these runs
  # keep their ids
  bonds.surface_compensation: 0
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 2
first_seed: 1
