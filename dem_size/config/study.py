"""Study files: lists of diameters, aspect ratios, preparations and end
frictions, expanded into runs, each with a stable id.

A study file (see `studies/`) names its material (relative to the study file),
optional `overrides:` of material keys, the specimen and loading lists and the
number of replicates (packing seeds). Every problem is refused before anything
runs, with the file and the key in the message.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any


from .. import MODEL_VERSION
from ..specimen.generate import (CAST, CORING_MARGIN, CORING_VERSION, GENERATOR_VERSION,
                                 GENERATORS, PREPARATIONS, SOLID_FRACTION, coring_mould,
                                 expected_particles)
from .limits import DEFAULT_LIMITS, Limits, check_run, check_study_size
from .loading import FIXED_RATE, RATES, Loading, parse_end_friction
from .material import (ConfigError, Material, all_keys, check_section, load_material,
                       read_yaml)
from .strict_yaml import quote

STUDY_KEYS = {
    "name": None,
    "material": None,
    "overrides": None,
    "specimen": {"diameter_mm": None, "aspect_ratio": None, "preparation": None,
                 "generator": None},
    "loading": {"end_friction": None, "transits_to_peak": None, "gauge_length_ratio": None,
                "confinement_mpa": None, "rate": None},
    "replicates": None,
    "first_seed": None,
}
#: the Loading fields of the adaptive rate alone, which a fixed-rate run's id
#: leaves out (so that it keeps the id it had before there was a choice)
ADAPTIVE_ONLY = ("rate", "min_rate_factor")
# the smallest specimen dimension, in largest-aggregate diameters
MIN_SIZE_PER_AGGREGATE = 2
REQUIRED = ("name", "specimen.diameter_mm", "specimen.aspect_ratio", "loading.end_friction")
MAX_NAME_LENGTH = 100
#: the triaxial test's procedure (membrane, confinement phase, stop rule): a new
#: one is a new run for every confined run
TRIAXIAL_VERSION = 1
# seeds are stored as 64-bit integers
MAX_SEED = 2 ** 63 - 1


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: its specimen, loading and packing seed."""

    diameter_mm: float
    aspect_ratio: float
    end_friction: float | str  # a number, or "fixed"
    seed: int
    transits_to_peak: float
    gauge_length_ratio: float = Loading.gauge_length_ratio
    preparation: str = CAST  # one of PREPARATIONS
    confinement_mpa: float = 0.0  # > 0: the triaxial test (`experiment.triaxial`)
    rate: str = FIXED_RATE  # `Loading.rate`: 'fixed' or 'adaptive'
    generator: str = GENERATOR_VERSION  # the packing generator's version (GENERATORS)

    @property
    def height_mm(self) -> float:
        return self.diameter_mm * self.aspect_ratio

    def resolved(self, material: Material) -> dict:
        """The fully resolved configuration of the run, as its id hashes it. A
        cast run's has no preparation and an unconfined one no confinement, so
        that they keep the ids they always had; so has a run at the fixed
        loading rate no rate settings, and its material no
        ``numerics.unbalanced_force_tolerance`` (which only the adaptive rate
        reads)."""
        coring = ({} if self.preparation == CAST else
                  {"preparation": self.preparation, "coring_version": CORING_VERSION,
                   "coring_margin_d_max": CORING_MARGIN})
        defaults = dataclasses.asdict(Loading())
        for key in ("confinement_mpa",) + ADAPTIVE_ONLY:
            del defaults[key]
        material_data = material.data
        adaptive = {}
        if self.rate == FIXED_RATE:
            material_data = copy.deepcopy(material.data)
            material_data.get("numerics", {}).pop("unbalanced_force_tolerance", None)
        else:
            adaptive = {"rate": self.rate, "min_rate_factor": Loading.min_rate_factor}
        confined = ({} if self.confinement_mpa == 0 else
                    {"confinement_mpa": self.confinement_mpa,
                     "triaxial_version": TRIAXIAL_VERSION})
        return {"material": _id_material(material_data),
                "specimen": {"diameter_mm": self.diameter_mm, "aspect_ratio": self.aspect_ratio,
                             "seed": self.seed, **coring},
                # the loading settings a study does not set count too: a new
                # default is a new run
                "loading": {**defaults, "end_friction": self.end_friction,
                            "transits_to_peak": self.transits_to_peak,
                            "gauge_length_ratio": self.gauge_length_ratio, **confined,
                            **adaptive},
                "model_version": MODEL_VERSION,
                # the packing generator makes the specimen: a new one is a new run
                "packing": {"generator_version": self.generator,
                            "solid_fraction": SOLID_FRACTION}}

    def run_id(self, material: Material) -> str:
        text = json.dumps(self.resolved(material), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _id_material(data: dict) -> dict:
    """The material as a run id hashes it: without a strength correlation length
    of 0, a surface compensation of 0 nor a contact rolling friction of 0 (the
    keys came later, and 0 is what every earlier run did), so that the runs
    before them keep their ids."""
    for section, key in (("bonds", "strength_correlation_length_mm"),
                         ("bonds", "surface_compensation"),
                         ("contacts", "rolling_friction")):
        node = data.get(section, {})
        if key in node and node[key] == 0:
            data = {**data, section: {k: v for k, v in node.items() if k != key}}
    return data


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
            raise ConfigError(f"{source}: '{key}' must hold {words}, got {quote(v)}")
        out.append(float(v))
    if len(set(map(str, out))) != len(out):
        raise ConfigError(f"{source}: '{key}' lists a value twice: {quote(items)}")
    return out


def generator_version(value: Any, key: str, source: str) -> str:
    """The packing generator a study names: one of GENERATORS, as a number or
    a string."""
    text = (str(value) if isinstance(value, int) and not isinstance(value, bool)
            else value.strip() if isinstance(value, str) else None)
    if text not in GENERATORS:
        raise ConfigError(f"{source}: '{key}' must be one of {' or '.join(GENERATORS)} (1: "
                          f"grown in the damped DEM; 2: placed at size and relaxed by FIRE), "
                          f"got {quote(value)}")
    return text


def preparation_list(value: Any, key: str, source: str) -> list[str]:
    """The preparations a study lists (one of PREPARATIONS, or a list of them)."""
    items = value if isinstance(value, list) else [value]
    if not items:
        raise ConfigError(f"{source}: '{key}' is an empty list; give at least one of "
                          f"{', '.join(PREPARATIONS)}")
    out = []
    for v in items:
        text = v.strip().lower() if isinstance(v, str) else None
        if text not in PREPARATIONS:
            raise ConfigError(f"{source}: '{key}' must hold {' or '.join(PREPARATIONS)} (cast: "
                              f"packed in its mould; cored: cut from a larger packing), got "
                              f"{quote(v)}")
        if text in out:
            raise ConfigError(f"{source}: '{key}' lists a value twice: {quote(items)}")
        out.append(text)
    return out


def study_name(value: Any, source: str) -> str:
    """The study's name, stripped: a plain folder name under results/ (no '.',
    '..', separators, NUL or leading dot, at most MAX_NAME_LENGTH characters)."""
    name = value.strip() if isinstance(value, str) else None
    problem = None
    if not name:
        problem = "is empty" if isinstance(value, str) else "is not text"
    elif name in (".", "..") or name.startswith("."):
        problem = "starts with '.'"
    elif any(c in name for c in "/\\\0") or not name.isprintable():
        problem = "holds a path separator, NUL or a control character"
    elif len(name) > MAX_NAME_LENGTH:
        problem = f"is longer than {MAX_NAME_LENGTH} characters"
    if problem:
        raise ConfigError(f"{source}: 'name' must be a plain folder name (the results go to "
                          f"results/<name>); it {problem}: got {quote(value)}")
    return name


def check_specimen_size(diameter_mm: float, aspect_ratio: float, material: Material,
                        where: tuple[str, str]) -> None:
    """A specimen's diameter and height must be at least MIN_SIZE_PER_AGGREGATE
    times the largest aggregate: a smaller one holds too few particles.
    ``where`` names the diameter's and the aspect ratio's source in a message."""
    d_max = material.grading().aggregate_diameters[1] * 1e3
    for key, size in ((where[0], diameter_mm), (where[1], diameter_mm * aspect_ratio)):
        if size < MIN_SIZE_PER_AGGREGATE * d_max:
            what = ("diameter" if key == where[0]
                    else f"height (aspect ratio {aspect_ratio:g})")
            raise ConfigError(
                f"{key}: a specimen {what} of {size:g} mm is less than "
                f"{MIN_SIZE_PER_AGGREGATE} times the largest aggregate ({d_max:g} mm); "
                "it would hold too few particles to be a specimen")


def load_study(path: str | Path, limits: Limits = DEFAULT_LIMITS) -> Study:
    """Read, check and expand a study file; a study beyond ``limits`` (too many
    runs, a run too large) is refused before its runs are built."""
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
    name = study_name(data["name"], source)
    diameters = _number_list(data["specimen"]["diameter_mm"], "specimen.diameter_mm", source,
                             lambda v: v > 0, "diameters > 0 (mm)")
    ratios = _number_list(data["specimen"]["aspect_ratio"], "specimen.aspect_ratio", source,
                          lambda v: v > 0, "aspect ratios > 0")
    preparations = preparation_list(data["specimen"].get("preparation", CAST),
                                    "specimen.preparation", source)
    generator = generator_version(data["specimen"].get("generator", GENERATOR_VERSION),
                                  "specimen.generator", source)
    frictions = _number_list(data["loading"]["end_friction"], "loading.end_friction", source,
                             lambda v: v >= 0, "frictions >= 0 or 'fixed'", allow=("fixed",))
    transits = data["loading"].get("transits_to_peak", 240.0)
    transits = _number_list(transits, "loading.transits_to_peak", source, lambda v: v > 0,
                            "a number > 0")
    if len(transits) != 1:
        raise ConfigError(f"{source}: 'loading.transits_to_peak' is one number, not a list")
    rate = data["loading"].get("rate", FIXED_RATE)
    if rate not in RATES:
        raise ConfigError(f"{source}: 'loading.rate' must be one of "
                          f"{', '.join(repr(r) for r in RATES)}, got {quote(rate)}")
    gauge = data["loading"].get("gauge_length_ratio", Loading.gauge_length_ratio)
    gauge = _number_list(gauge, "loading.gauge_length_ratio", source, lambda v: 0 < v <= 1,
                         "a share of the height in (0, 1]")
    if len(gauge) != 1:
        raise ConfigError(f"{source}: 'loading.gauge_length_ratio' is one number, not a list")
    confinements = _number_list(data["loading"].get("confinement_mpa", 0.0),
                                "loading.confinement_mpa", source, lambda v: v >= 0,
                                "confining pressures >= 0 (MPa; 0 = uniaxial compression)")
    if any(c > 0 for c in confinements) and any(p != CAST for p in preparations):
        raise ConfigError(f"{source}: 'loading.confinement_mpa' above 0 (the triaxial test) "
                          "needs cast specimens: the capped ends of a cored one are not "
                          "platens (give 'specimen.preparation: cast')")
    replicates = data.get("replicates", 1)
    if not isinstance(replicates, int) or isinstance(replicates, bool) or replicates < 1:
        raise ConfigError(f"{source}: 'replicates' must be a whole number >= 1, "
                          f"got {quote(replicates)}")
    first_seed = data.get("first_seed", 0)
    if (not isinstance(first_seed, int) or isinstance(first_seed, bool) or first_seed < 0
            or first_seed + replicates - 1 > MAX_SEED):
        raise ConfigError(f"{source}: 'first_seed' must be a whole number >= 0 (and the "
                          f"last seed at most 2^63 - 1), got {quote(first_seed)}")
    check_study_size(len(diameters) * len(ratios) * len(preparations) * len(frictions)
                     * len(confinements) * replicates, source, limits)
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: 'overrides' must map material keys to values")
    material_path = data.get("material")
    if material_path is not None:
        if not isinstance(material_path, str):
            raise ConfigError(f"{source}: 'material' must be a path, got {quote(material_path)}")
        material_path = (path.parent / material_path).resolve()
    material = load_material(material_path, overrides, override_source=f"{source} overrides")
    for d in diameters:
        for a in ratios:
            check_specimen_size(d, a, material, (f"{source}: 'specimen.diameter_mm'",
                                                 f"{source}: 'specimen.aspect_ratio'"))
    # the friction that takes the most steps at the largest aspect ratio
    longest = max(frictions, key=lambda f: step_factor(max(ratios), f))
    largest = RunSpec(max(diameters), max(ratios), longest, first_seed, transits[0],
                      preparation=next((p for p in preparations if p != CAST), CAST),
                      generator=generator)
    n, steps = estimated_cost(largest, material)
    check_run(n, steps, f"the run of D {largest.diameter_mm:g} mm x H {largest.height_mm:g} mm",
              (f"{source}: 'specimen.diameter_mm'", f"{source}: 'loading.transits_to_peak'"),
              limits)
    if largest.preparation != CAST:  # the larger packing it is cut from
        check_run(packing_particles(largest, material), 0,
                  f"the packing a D {largest.diameter_mm:g} mm x H {largest.height_mm:g} mm "
                  "specimen is cored from", (f"{source}: 'specimen.diameter_mm'",
                                             f"{source}: 'loading.transits_to_peak'"), limits)
    runs = tuple(RunSpec(d, a, f, first_seed + r, transits[0], gauge_length_ratio=gauge[0],
                         preparation=p, confinement_mpa=c, rate=rate, generator=generator)
                 for d, a, p, f, c, r in itertools.product(diameters, ratios, preparations,
                                                           frictions, confinements,
                                                           range(replicates)))
    return Study(name.strip(), path, material, runs)


#: steps of a run per P-wave transit and per mortar diameter of height (times
#: dt_safety), the reference `STEP_FACTORS` are measured against: first
#: measured on the default concrete of issue 7, whose runs go on past the peak
#: until the stress is half of it (the 30-60 mm study's D = 60 mm, H/D = 2.5
#: runs: 88,944-121,856 steps at 240 transits, 6.2-8.5); today's default takes
#: 0.72-1.37 of it by aspect ratio and friction (`step_factor`)
STEPS_PER_TRANSIT_PER_DIAMETER = 7.4


#: a confined run goes on longer (its peak strain grows with the pressure): about
#: this much more per MPa, after the confinement phase's P-wave transits
#: (`experiment.triaxial`: 20 to apply the pressure, 10 to hold it). Measured on
#: the default concrete's triaxial study (docs/results/triaxial, D 45 mm, H/D 2):
#: 1.80 / 2.40 / 3.16 times the unconfined run's steps at 2 / 4 / 8 MPa (means
#: of 3 packings), which 1 + 0.3 P plus the confinement phase (30 / 240 of the
#: unconfined run) gives within -4 / -3 / +12 % (the growth slows with P; measured
#: before `step_factor`, which `estimated_cost` now applies to the unconfined
#: run's steps too, unmeasured for a confined run)
CONFINED_STEPS_PER_MPA = 0.3
CONFINEMENT_TRANSITS = 30.0


#: a run's steps over `estimated_steps`, by aspect ratio (the rows, at
#: STEP_FACTOR_ASPECT) and end friction (the columns, at STEP_FACTOR_FRICTION):
#: a run ends at half its peak stress past it, and how far past the expected
#: peak strain that is depends on the test. Measured on the default concrete's
#: D 50 runs of studies/size_effect.yaml (the means of its 3 packings, 2026-12-21;
#: docs/results/size_effect/steps_against_plan.txt): the short cylinder under
#: steel platens peaks later and softens slowly (1.30-1.45 at H/D 1), and
#: steel takes more than lubricated ends at every H/D; the lubricated runs
#: from H/D 1.5 up take 0.69-0.80. The D 75 and D 100 runs, not used for it,
#: read 0.88-1.13 of these (steel 0.88-0.96). Interpolated linearly in both,
#: flat outside: fixed ends and any friction above 0.2 take the steel column.
#: Measured on unconfined compression only; tension and confined runs get it
#: too, unmeasured.
STEP_FACTOR_ASPECT = (1.0, 1.5, 2.0, 2.5)
STEP_FACTOR_FRICTION = (0.02, 0.2)
STEP_FACTORS = ((1.045, 1.373), (0.780, 1.064), (0.764, 0.923), (0.718, 0.841))


def _interpolated(x: float, xs: tuple[float, ...]) -> tuple[int, float]:
    """(i, w): x lies between xs[i] and xs[i + 1] at the weight w of xs[i + 1],
    clamped to the ends."""
    if x <= xs[0]:
        return 0, 0.0
    if x >= xs[-1]:
        return len(xs) - 2, 1.0
    i = max(k for k in range(len(xs) - 1) if xs[k] <= x)
    return i, (x - xs[i]) / (xs[i + 1] - xs[i])


def step_factor(aspect_ratio: float, end_friction: float | str) -> float:
    """A run's steps over `estimated_steps` for this aspect ratio and end friction
    (a number >= 0, math.inf for fixed ends as the core takes it, or 'fixed' as
    a study gives it; STEP_FACTORS, bilinear)."""
    if not math.isfinite(aspect_ratio):
        raise ValueError(f"the aspect ratio must be a finite number, got {aspect_ratio}")
    mu = end_friction if isinstance(end_friction, (int, float)) else parse_end_friction(
        end_friction)
    if not mu >= 0:
        raise ValueError(f"the end friction must be a number >= 0, got {end_friction}")
    i, u = _interpolated(aspect_ratio, STEP_FACTOR_ASPECT)
    j, v = _interpolated(mu, STEP_FACTOR_FRICTION)
    row = [(1 - u) * a + u * b for a, b in zip(STEP_FACTORS[i], STEP_FACTORS[i + 1])]
    return (1 - v) * row[j] + v * row[j + 1]


def estimated_steps(height: float, transits: float, material: Material) -> float:
    """The steps a run of height ``height`` [m] takes before its aspect ratio's
    and friction's `step_factor`, roughly: the loading rate (transits of H / c_p
    with c_p ~ d sqrt(k / m) for the mean mortar diameter d, and dt ~ dt_safety
    sqrt(m / k)) gives steps ~ transits H / d / dt_safety times
    STEPS_PER_TRANSIT_PER_DIAMETER."""
    d_bar = sum(material.grading().mortar_diameters) / 2.0
    dt_safety = material.data["numerics"]["dt_safety"]
    return STEPS_PER_TRANSIT_PER_DIAMETER * transits * (height / d_bar) / dt_safety


def estimated_cost(run: RunSpec, material: Material) -> tuple[int, int]:
    """(particles, steps) a run will take, roughly: the particles in closed form
    from the solid fraction and the grading (`expected_particles`), the steps
    from `estimated_steps` times its aspect ratio's and end friction's
    `step_factor`. A cored run's packing holds more (`packing_particles`)."""
    d = run.diameter_mm * 1e-3
    n = expected_particles(d, run.aspect_ratio * d, material.grading(), SOLID_FRACTION)
    steps = (estimated_steps(run.aspect_ratio * d, run.transits_to_peak, material)
             * step_factor(run.aspect_ratio, run.end_friction))
    if run.confinement_mpa > 0:
        steps = steps * (1.0 + CONFINED_STEPS_PER_MPA * run.confinement_mpa) + estimated_steps(
            run.aspect_ratio * d, CONFINEMENT_TRANSITS, material)
    return _whole(n), _whole(steps)


def packing_particles(run: RunSpec, material: Material) -> int:
    """The particles the packing DEM of a run moves, roughly: the specimen's for a
    cast run, the larger mould's (`coring_mould`) for a cored one."""
    d = run.diameter_mm * 1e-3
    size = (d, run.aspect_ratio * d)
    if run.preparation != CAST:
        size = coring_mould(*size, material.grading())[:2]
    return _whole(expected_particles(*size, material.grading(), SOLID_FRACTION))


def _whole(value: float) -> int:
    return int(round(value)) if math.isfinite(value) else 2 ** 63 - 1
