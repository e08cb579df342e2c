# A candidate concrete for issue 18 (docs/calibration.md, The lever search of
# issue 18): the concrete of issue 7 (concrete_issue7.yaml) with its bonds' friction angle 0 (was 15 deg),
# shear ratio 0.23 (0.15), rotational stiffness factor 2 (1), tensile strengths
# x 1.2 and cohesions x 1.6. On one 30 mm packing it gave a triaxial k of 4.6
# (issue 7's: 7.9), f(H/D 1) / f(H/D 2) 1.12 under steel platens (1.46),
# f_c / f_t 9.4 and nu 0.223; replicated on 3 packings at D 30 in
# docs/calibration.md. On the 100 x 200 mm cylinder
# (seed 0) it gave 44.91 MPa, 31.3 GPa, nu 0.186 and a gauge peak strain of
# 0.00184: too strong and too brittle there (docs/calibration.md). The default
# (configs/concrete.yaml) is this file with shear ratio 0.18 and the strengths
# scaled to 40 MPa.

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
    contact_modulus_gpa: 21.49            # E of the contact law (in series for two particles)
    friction: 0.5                         # particle-particle Coulomb coefficient
  aggregate:
    density_kg_m3: 2700
    contact_modulus_gpa: 51.62
    friction: 0.5

bonds:
  gamma: 0.5                              # bond distance factor of Eq. 1, > 0
  rotational_stiffness_factor: 2.0        # scales k_b and k_t; 0 = no bending/twisting springs
  # the bonds' Weibull strength factors (strength_weibull_modulus below) come from a
  # Gaussian random field of this correlation length, so that weak bonds come in weak
  # regions about this large; 0 = each bond's factor independent of its neighbours'
  strength_correlation_length_mm: 0
  mm:                                     # mortar-mortar bonds
    modulus_gpa: 25.81                    # E_b: k_n = E_b A / L0
    shear_ratio: 0.23                     # alpha = k_s / k_n (also scales k_t)
    tensile_strength_mpa: 6.938           # sigma_t, onset of tension softening
    cohesion_mpa: 22.224                  # c of tau_c = c - (F_n / A) tan(phi)
    friction_angle_deg: 0.0               # phi
    softening_ratio: 1.0                  # opening at full damage / onset opening - 1 (0 = brittle)
    moment_factor: 0.0                    # beta in [0, 1]: weight of the moments in sigma and tau
    strength_weibull_modulus: 0           # m of each bond's strength factor (mean 1); 0 = uniform, else > 1
  itz:                                    # mortar-aggregate bonds (interfacial transition zone)
    modulus_gpa: 21.49
    shear_ratio: 0.23
    tensile_strength_mpa: 3.36
    cohesion_mpa: 10.304
    friction_angle_deg: 0.0
    softening_ratio: 1.0
    moment_factor: 0.0
    strength_weibull_modulus: 0

contacts:
  shear_ratio: 0.3                        # k_t / k_n of particle and platen contacts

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
