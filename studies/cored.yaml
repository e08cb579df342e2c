# Cast against cored specimens (issue 16): the concrete of issue 7 (the default then) at D = 45 mm,
# H/D = 2, steel platens, three packings, packed in the mould (cast) or cut from a
# larger packing (cored). `dem-size run studies/cored.yaml` -> results/cored/;
# its summary.csv has the wall-layer figures of every run.
name: cored
material: ../configs/concrete_issue7.yaml   # the default when it ran (docs/results/cored/)
specimen:
  diameter_mm: [45]
  aspect_ratio: [2.0]
  preparation: [cast, cored]          # cast (the default) or cored, or both
loading:
  end_friction: [0.2]
  transits_to_peak: 240
replicates: 3
first_seed: 0
