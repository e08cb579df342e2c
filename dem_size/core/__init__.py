"""The DEM core: Numba kernels (`kernels`), model parameters, bonds and the step loop."""

from ..threads import configure_layer

configure_layer()  # before any parallel kernel is compiled or loaded

from .bonds import BondSet, create_bonds  # noqa: E402
from .params import AGGREGATE, MORTAR, BondFamily, ModelParameters, Phase  # noqa: E402
from .simulation import InstabilityError, Platens, Simulation  # noqa: E402

__all__ = ["AGGREGATE", "MORTAR", "BondFamily", "BondSet", "InstabilityError",
           "ModelParameters", "Phase", "Platens", "Simulation", "create_bonds"]
