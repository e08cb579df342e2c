# The triaxial test of studies/triaxial_d50.yaml (D 50, H/D 2, steel, seed 0,
# lateral pressures 0, 2, 4 and 8 MPa) with the surface compensation on
# (bonds.surface_compensation: 1); its P = 0 run is surface_d50.yaml's seed 0
# steel run (same id). From the repository root:
#   dem-size run docs/results/size_effect/surface_triaxial_d50.yaml --out results/surface_triaxial_d50 --workers 1
name: surface_triaxial_d50
material: ../../../configs/concrete.yaml
overrides:
  bonds.surface_compensation: 1
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
loading:
  end_friction: [0.2]
  confinement_mpa: [0, 2, 4, 8]
replicates: 1
first_seed: 0
