"""Probe: mass scaling in the packing DEM (m_i ~ r_i^(3-p) r_ref^p)."""
import os, sys, time, json
sys.path.insert(0, "/work/main/scripts")
import numpy as np
from dem_size.core import simulation
from dem_size.core.simulation import sphere_mass_inertia
P = float(os.environ.get("MASS_P", "0"))
R_REF = 1.0e-3  # mortar smallest radius
orig = simulation.Simulation._set_masses
def scaled(self):
    orig(self)
    if P:
        f = (R_REF / self.radius) ** P if True else 1.0
        # radius during growth shrunken: use ratio to current min radius
        f = (self.radius.min() / self.radius) ** P
        self.mass = self.mass * f
        self.inertia = self.inertia * f
        self.inv_mass = 1.0 / self.mass
        self.inv_inertia = 1.0 / self.inertia
simulation.Simulation._set_masses = scaled
import mould_profile
sys.exit(mould_profile.main(sys.argv[1:]))
