# Surface compensation (bonds.surface_compensation: 1, docs/model.md "Surface
# compensation") on the lab-size study's D 50, H/D 2 packings (seeds 0-2, both
# frictions): the same specimens as studies/size_effect.yaml's runs, with the
# bonds of the spheres that the mantle deprives of neighbours made stiffer and
# stronger by the mean bond deficit of their depth. From the repository root:
#   dem-size run docs/results/size_effect/surface_d50.yaml --out results/surface_d50 --workers 1
name: surface_d50
material: ../../../configs/concrete.yaml
overrides:
  bonds.surface_compensation: 1
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.02, 0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
