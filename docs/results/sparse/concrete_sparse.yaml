# A candidate of issue 18 (docs/calibration.md, "A sparser bond network and the
# diameter"): today's default (configs/concrete.yaml) with the bond distance factor
# gamma 0.1 instead of 0.5, so that bonds join touching and nearly touching spheres
# only (about 8 bonds per sphere in the core instead of about 15), and the moduli and
# strengths scaled back to 40 MPa and 30.5 GPa by
#   dem-size calibrate --target-peak-stress-mpa 40 --target-modulus-gpa 30.5 \
#       --diameter-mm 30 --seed 0 --set bonds.gamma=0.1 --out concrete_sparse.yaml
# (2026-12-22, 3 runs: 40.09 MPa, 30.51 GPa, gauge peak strain 0.00235 on the
# 30 x 60 mm cylinder of seed 0, steel platens). Everything else is the default's.
# Measured at D 30-100 (docs/results/sparse/): not the default. Its keys and comments
# below are the default's (configs/concrete.yaml) but for gamma and the scaled moduli
# and strengths.

grading:
  # aggregates (the coarse phase): sampled from a Fuller curve between two sizes,
  # placed first up to their share of the solid volume
  aggregate_diameters_mm: [4.0, 10.0]     # smallest and largest aggregate diameter
  fuller_exponent: 0.5                    # passing fraction P(d) = (d / d_max)^n
  aggregate_volume_fraction: 0.35         # aggregate volume / solid volume, in (0, 1)
  # mortar particles fill the rest, diameters uniform between these two
  mortar_diameters_mm: [2.0, 3.0]

phases:
  mortar:
    density_kg_m3: 2200
    contact_modulus_gpa: 45.94            # E of the contact law (in series for two particles)
    friction: 0.5                         # particle-particle Coulomb coefficient
  aggregate:
    density_kg_m3: 2700
    contact_modulus_gpa: 110.3
    friction: 0.5

bonds:
  gamma: 0.1                              # bond distance factor of Eq. 1, > 0
  rotational_stiffness_factor: 2.0        # scales k_b and k_t; 0 = no bending/twisting springs
  # the bonds' Weibull strength factors (strength_weibull_modulus below) come from a
  # Gaussian random field of this correlation length, so that weak bonds come in weak
  # regions about this large; 0 = each bond's factor independent of its neighbours'
  strength_correlation_length_mm: 0
  # 1: the bonds of the spheres that the mantle deprives of neighbours are made stiffer
  # and stronger by n_ref / n_i (bonds.surface_factors, docs/model.md "Surface
  # compensation"), so that the layer at the mantle carries the core's stress; 0: off
  # (and what a material file without the key means)
  surface_compensation: 1
  mm:                                     # mortar-mortar bonds
    modulus_gpa: 55.17                    # E_b: k_n = E_b A / L0
    shear_ratio: 0.18                     # alpha = k_s / k_n (also scales k_t)
    tensile_strength_mpa: 12.5            # sigma_t, onset of tension softening
    cohesion_mpa: 40.04                   # c of tau_c = c - (F_n / A) tan(phi)
    friction_angle_deg: 0.0               # phi
    softening_ratio: 1.0                  # opening at full damage / onset opening - 1 (0 = brittle)
    moment_factor: 0.0                    # beta in [0, 1]: weight of the moments in sigma and tau
    strength_weibull_modulus: 0           # m of each bond's strength factor (mean 1); 0 = uniform, else > 1
  itz:                                    # mortar-aggregate bonds (interfacial transition zone)
    modulus_gpa: 45.94
    shear_ratio: 0.18
    tensile_strength_mpa: 6.055
    cohesion_mpa: 18.57
    friction_angle_deg: 0.0
    softening_ratio: 1.0
    moment_factor: 0.0
    strength_weibull_modulus: 0

contacts:
  shear_ratio: 0.3                        # k_t / k_n of particle and platen contacts
  # eta of a rolling and twisting resistance of the particle contacts (and of a
  # broken bond's): springs k_t Rbar^2, capped at eta Rbar F_n (Rbar = r_i r_j /
  # (r_i + r_j)); 0: none (docs/calibration.md, "Rolling resistance")
  rolling_friction: 0

numerics:
  local_damping: 0.4                      # alpha_d of the local non-viscous damping, in [0, 1)
  # dt = dt_safety * dt_crit (dt_crit is computed). Measured stable up to 2.0 on
  # the smallest specimens a study can hold (D and H at least twice the largest
  # aggregate: D 20 mm, H/D 1-2.5, seeds 0-4; D 30 mm, H/D 1 and 2), 2.5 is not
  # (BENCHMARKS.md); benchmarks/dt_safety_small_specimens.txt. A 15 mm cylinder
  # of this grading is no specimen (seed 2 is unstable at 2, 1 and 0.5 alike):
  # `simulate` refuses it, as studies do.
  dt_safety: 1.0
  verlet_skin_ratio: 0.3                  # Verlet skin / smallest radius
  # the adaptive loading rate (`--rate adaptive`, a study's `loading.rate`) moves
  # the platens as fast as the specimen stays within this unbalanced-force ratio
  # (mean force on a particle / mean interaction force, YADE's unbalancedForce);
  # the fixed rate (the default) does not read it. BENCHMARKS.md, Adaptive loading
  unbalanced_force_tolerance: 0.01
