"""Study files: lists of diameters, aspect ratios and end frictions, expanded into
runs, each with a stable id.

A study file (see `studies/`) names its material (relative to the study file),
optional `overrides:` of material keys, the specimen and loading lists and the
number of replicates (packing seeds). Every problem is refused before anything
runs, with the file and the key in the message.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import MODEL_VERSION
from ..specimen.generate import (GENERATOR_VERSION, SOLID_FRACTION, fuller_diameters,
                                 uniform_diameters)
from .loading import Loading
from .material import (ConfigError, Material, all_keys, check_section, load_material,
                       read_yaml)

STUDY_KEYS = {
    "name": None,
    "material": None,
    "overrides": None,
    "specimen": {"diameter_mm": None, "aspect_ratio": None},
    "loading": {"end_friction": None, "transits_to_peak": None},
    "replicates": None,
    "first_seed": None,
}
# the smallest specimen dimension, in largest-aggregate diameters
MIN_SIZE_PER_AGGREGATE = 2
REQUIRED = ("name", "specimen.diameter_mm", "specimen.aspect_ratio", "loading.end_friction")


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: its specimen, loading and packing seed."""

    diameter_mm: float
    aspect_ratio: float
    end_friction: float | str  # a number, or "fixed"
    seed: int
    transits_to_peak: float

    @property
    def height_mm(self) -> float:
        return self.diameter_mm * self.aspect_ratio

    def resolved(self, material: Material) -> dict:
        """The fully resolved configuration of the run, as its id hashes it."""
        return {"material": material.data,
                "specimen": {"diameter_mm": self.diameter_mm, "aspect_ratio": self.aspect_ratio,
                             "seed": self.seed},
                # the loading settings a study does not set count too: a new
                # default is a new run
                "loading": {**dataclasses.asdict(Loading()), "end_friction": self.end_friction,
                            "transits_to_peak": self.transits_to_peak},
                "model_version": MODEL_VERSION,
                # the packing generator makes the specimen: a new one is a new run
                "packing": {"generator_version": GENERATOR_VERSION,
                            "solid_fraction": SOLID_FRACTION}}

    def run_id(self, material: Material) -> str:
        text = json.dumps(self.resolved(material), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Study:
    name: str
    path: Path
    material: Material
    runs: tuple[RunSpec, ...]


def _number_list(value: Any, key: str, source: str, rule, words: str,
                 allow: tuple = ()) -> list:
    items = value if isinstance(value, list) else [value]
    if not items:
        raise ConfigError(f"{source}: '{key}' is an empty list; give at least one value")
    out = []
    for v in items:
        if isinstance(v, str) and v.strip().lower() in allow:
            out.append(v.strip().lower())
            continue
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or not rule(v):
            raise ConfigError(f"{source}: '{key}' must hold {words}, got {v!r}")
        out.append(float(v))
    if len(set(map(str, out))) != len(out):
        raise ConfigError(f"{source}: '{key}' lists a value twice: {items}")
    return out


def load_study(path: str | Path) -> Study:
    """Read, check and expand a study file."""
    path = Path(path)
    data = read_yaml(path)
    source = str(path)
    valid = all_keys(STUDY_KEYS)
    check_section(data, STUDY_KEYS, "", source, valid)
    for k, sub in STUDY_KEYS.items():
        if isinstance(sub, dict) and k in data:
            check_section(data[k], sub, k, source, valid)
    for dotted in REQUIRED:
        node = data
        for part in dotted.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            raise ConfigError(f"{source}: missing key '{dotted}'")
    name = data["name"]
    if not isinstance(name, str) or not name.strip() or "/" in name or name.startswith("."):
        raise ConfigError(f"{source}: 'name' must be a plain folder name, got {name!r}")
    diameters = _number_list(data["specimen"]["diameter_mm"], "specimen.diameter_mm", source,
                             lambda v: v > 0, "diameters > 0 (mm)")
    ratios = _number_list(data["specimen"]["aspect_ratio"], "specimen.aspect_ratio", source,
                          lambda v: v > 0, "aspect ratios > 0")
    frictions = _number_list(data["loading"]["end_friction"], "loading.end_friction", source,
                             lambda v: v >= 0, "frictions >= 0 or 'fixed'", allow=("fixed",))
    transits = data["loading"].get("transits_to_peak", 240.0)
    transits = _number_list(transits, "loading.transits_to_peak", source, lambda v: v > 0,
                            "a number > 0")
    if len(transits) != 1:
        raise ConfigError(f"{source}: 'loading.transits_to_peak' is one number, not a list")
    replicates = data.get("replicates", 1)
    if not isinstance(replicates, int) or isinstance(replicates, bool) or replicates < 1:
        raise ConfigError(f"{source}: 'replicates' must be a whole number >= 1, "
                          f"got {replicates!r}")
    first_seed = data.get("first_seed", 0)
    if not isinstance(first_seed, int) or isinstance(first_seed, bool) or first_seed < 0:
        raise ConfigError(f"{source}: 'first_seed' must be a whole number >= 0, "
                          f"got {first_seed!r}")
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: 'overrides' must map material keys to values")
    material_path = data.get("material")
    if material_path is not None:
        if not isinstance(material_path, str):
            raise ConfigError(f"{source}: 'material' must be a path, got {material_path!r}")
        material_path = (path.parent / material_path).resolve()
    material = load_material(material_path, overrides, override_source=f"{source} overrides")
    d_max = material.grading().aggregate_diameters[1] * 1e3
    for d in diameters:
        for a in ratios:
            for key, size in (("specimen.diameter_mm", d), ("specimen.aspect_ratio", d * a)):
                if size < MIN_SIZE_PER_AGGREGATE * d_max:
                    what = "diameter" if key.endswith("mm") else f"height (aspect ratio {a:g})"
                    raise ConfigError(
                        f"{source}: '{key}': a specimen {what} of {size:g} mm is less than "
                        f"{MIN_SIZE_PER_AGGREGATE} times the largest aggregate ({d_max:g} mm); "
                        "it would hold too few particles to be a specimen")
    runs = tuple(RunSpec(d, a, f, first_seed + r, transits[0])
                 for d, a, f, r in itertools.product(diameters, ratios, frictions,
                                                     range(replicates)))
    return Study(name.strip(), path, material, runs)


#: steps of a run per P-wave transit and per mortar diameter of height (times
#: dt_safety): measured on the default concrete, whose runs go on past the peak
#: until the stress is half of it (the size-effect study's D = 60 mm, H/D = 2.5
#: runs: 88,944-121,856 steps at 240 transits, 6.2-8.5); short cylinders under
#: restraining platens soften more slowly and take up to 1.5 times as many
STEPS_PER_TRANSIT_PER_DIAMETER = 7.4


def estimated_cost(run: RunSpec, material: Material) -> tuple[int, int]:
    """(particles, steps) a run will take, roughly: the particles from the solid
    fraction and the mean particle volume of the grading, the steps from the
    loading rate (transits of H / c_p with c_p ~ d sqrt(k / m) for the mean
    mortar diameter d, and dt ~ dt_safety sqrt(m / k)): steps ~ transits H / d /
    dt_safety times STEPS_PER_TRANSIT_PER_DIAMETER."""
    g = material.grading()
    rng = np.random.default_rng(0)
    d_agg = fuller_diameters(rng, *g.aggregate_diameters, g.fuller_exponent, 1e-4)
    d_mor = uniform_diameters(rng, *g.mortar_diameters, 1e-4)
    v_agg = float(np.mean(d_agg ** 3)) * math.pi / 6
    v_mor = float(np.mean(d_mor ** 3)) * math.pi / 6
    d = run.diameter_mm * 1e-3
    solid = SOLID_FRACTION * math.pi * d ** 2 / 4 * run.aspect_ratio * d
    n = solid * (g.aggregate_volume_fraction / v_agg + (1 - g.aggregate_volume_fraction) / v_mor)
    d_bar = float(np.mean(d_mor))
    dt_safety = material.data["numerics"]["dt_safety"]
    steps = (STEPS_PER_TRANSIT_PER_DIAMETER * run.transits_to_peak
             * (run.aspect_ratio * d / d_bar) / dt_safety)
    return int(round(n)), int(round(steps))
