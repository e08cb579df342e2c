# A second pass of studies/size_effect.yaml (issue 18), seed 0: H/D 1.5 and 2.5
# under steel platens at D 75 mm (the aspect-ratio factors at a second
# diameter). Its runs are runs of the full study (the same ids).
name: size_effect
material: ../configs/concrete.yaml
specimen:
  diameter_mm: [75]
  aspect_ratio: [1.5, 2.5]
  preparation: [cast]
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 1
first_seed: 0
