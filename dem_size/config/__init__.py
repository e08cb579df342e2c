"""Configuration files a person writes: materials (and, later, studies)."""

from .material import (DEFAULT_MATERIAL, ConfigError, Grading, Material, load_material,
                       parse_set, parse_sets)

__all__ = ["DEFAULT_MATERIAL", "ConfigError", "Grading", "Material", "load_material",
           "parse_set", "parse_sets"]
