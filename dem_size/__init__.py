"""dem-size: DEM batch studies of size effects in concrete cylinders under compression."""

__version__ = "0.1.0"
# Bumped whenever a change alters the numbers a run produces (part of every run id).
MODEL_VERSION = "5"
