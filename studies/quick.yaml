# A small study: two diameters, two aspect ratios, lubricated and unlubricated
# platens, one packing each (8 runs). `dem-size plan studies/quick.yaml` lists
# them and their cost; `dem-size run studies/quick.yaml` runs them into
# results/quick/.
name: quick
material: ../configs/concrete.yaml    # relative to this file
# overrides:                          # any material key, dotted, e.g.
#   bonds.mm.tensile_strength_mpa: 4.5
specimen:
  diameter_mm: [25, 35]
  aspect_ratio: [1.0, 2.0]
loading:
  end_friction: [0.0, 0.2]            # a number, or "fixed" for no slip
  transits_to_peak: 40                # P-wave transits up to the peak: 6 times faster than
                                      # the default 240, peak stress roughly 7-10 % high
                                      # (BENCHMARKS.md, accuracy against run time)
replicates: 1                         # packing seeds per geometry
first_seed: 0
