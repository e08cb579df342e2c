# Generator version 2 against the other (BENCHMARKS.md, "A packing relaxed by
# FIRE"): D 50 mm, H/D 2, cored, steel platens, 5 packings, today's default concrete.
name: fire_cored_d50_g2
material: ../../../configs/concrete.yaml
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cored]
  generator: 2
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 5
first_seed: 0
