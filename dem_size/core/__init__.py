"""The DEM core: Numba kernels (`kernels`), model parameters, bonds and the step loop."""

from .bonds import BondSet, create_bonds
from .params import AGGREGATE, MORTAR, BondFamily, ModelParameters, Phase
from .simulation import InstabilityError, Platens, Simulation

__all__ = ["AGGREGATE", "MORTAR", "BondFamily", "BondSet", "InstabilityError",
           "ModelParameters", "Phase", "Platens", "Simulation", "create_bonds"]
