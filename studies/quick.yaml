# A small study: two diameters, two aspect ratios, lubricated and unlubricated
# platens, one packing each (8 runs). `dem-size plan studies/quick.yaml` lists
# them and their cost; `dem-size run studies/quick.yaml` runs them into
# results/quick/.
name: quick
material: ../configs/concrete.yaml    # relative to this file
overrides:                            # any material key, dotted
  numerics.dt_safety: 0.5
specimen:
  diameter_mm: [25, 35]
  aspect_ratio: [1.0, 2.0]
loading:
  end_friction: [0.0, 0.2]            # a number, or "fixed" for no slip
  transits_to_peak: 40                # P-wave transits of the specimen up to the peak
replicates: 1                         # packing seeds per geometry
first_seed: 0
