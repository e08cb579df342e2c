# Pass 5 of studies/size_effect.yaml (issue 18): seed 0 of D 100, H/D 1.5,
# steel ends (0.2), so that f(1.5) / f(2) under steel is measured at the
# largest diameter. Its run is a run of the full study (the same id). From the
# repository root:
#   dem-size run docs/results/size_effect/pass5_d100_steel.yaml --out results/pass5 --workers 1
name: size_effect
material: ../../../configs/concrete.yaml
overrides:
  # the default concrete before 2026-12-21, without the surface compensation
  # (docs/calibration.md, "The default with the surface compensation"): the
  # study files named below meant that concrete until then, and these runs
  # keep their ids
  bonds.surface_compensation: 0
specimen:
  diameter_mm: [100]
  aspect_ratio: [1.5]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
