"""Probe: the packing DEM's dt_safety."""
import os, sys
sys.path.insert(0, "/work/main/scripts")
from dem_size.specimen import generate
generate.PACKING_DT_SAFETY = float(os.environ.get("PDT", "0.5"))
import mould_profile
sys.exit(mould_profile.main(sys.argv[1:]))
