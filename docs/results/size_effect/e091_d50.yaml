# Today's default with every stiffness times 0.91 (both bond families'
# modulus_gpa, both phases' contact_modulus_gpa; docs/calibration.md, "The peak
# strain on the gauge, and the modulus against it"): D 50, H/D 2, steel (0.2), the packing of
# seed 0. From the repository root:
#   dem-size run docs/results/size_effect/e091_d50.yaml --out results/e091_d50 --workers 1
name: e091_d50
material: ../../../configs/concrete.yaml
overrides:
  bonds.mm.modulus_gpa: 23.49             # 25.81 x 0.91
  bonds.itz.modulus_gpa: 19.56            # 21.49 x 0.91
  phases.mortar.contact_modulus_gpa: 19.56
  phases.aggregate.contact_modulus_gpa: 46.97   # 51.62 x 0.91
specimen:
  diameter_mm: [50]
  aspect_ratio: [2.0]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
