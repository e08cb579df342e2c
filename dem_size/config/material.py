"""Material files: load, override, validate, and turn into model parameters.

A material file (`configs/concrete.yaml` is the default) is YAML whose keys carry
their units (`modulus_gpa`, `density_kg_m3`). Every key of the schema below must
be there; an unknown key, a wrong type or an impossible value is a `ConfigError`
whose message names the file and the dotted key. Overrides (`--set KEY=VALUE`, a
study's `overrides:`) may change any key before validation.
"""

from __future__ import annotations

import copy
import difflib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import yaml

from ..core.params import BondFamily, ModelParameters, Phase
from ..specimen.grading import Grading
from . import strict_yaml
from .strict_yaml import quote

DEFAULT_MATERIAL = Path(__file__).resolve().parents[2] / "configs" / "concrete.yaml"
# material and study files are a few kB; anything far larger is not one (and
# would take seconds to parse)
MAX_FILE_BYTES = 64 << 10


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the file and key."""


@dataclass(frozen=True)
class Field:
    """One leaf of a schema: its kind ('number', 'pair' of increasing positive
    numbers), the rule its value must obey, and that rule in words."""

    kind: str
    rule: Callable[[Any], bool]
    words: str


def number(rule=lambda v: True, words="a number") -> Field:
    return Field("number", rule, words)


POSITIVE = number(lambda v: v > 0, "a number > 0")
NON_NEGATIVE = number(lambda v: v >= 0, "a number >= 0")
FRACTION = number(lambda v: 0 < v < 1, "a number in (0, 1)")
DIAMETERS = Field("pair", lambda v: 0 < v[0] <= v[1],
                  "[smallest, largest] in mm, 0 < smallest <= largest")


def _phase_schema():
    return {"density_kg_m3": POSITIVE, "contact_modulus_gpa": POSITIVE, "friction": NON_NEGATIVE}


def _family_schema():
    return {
        "modulus_gpa": POSITIVE,
        "shear_ratio": POSITIVE,
        "tensile_strength_mpa": POSITIVE,
        "cohesion_mpa": POSITIVE,
        "friction_angle_deg": number(lambda v: 0 <= v < 90, "an angle in [0, 90) degrees"),
        "softening_ratio": NON_NEGATIVE,
        "moment_factor": number(lambda v: 0 <= v <= 1, "a number in [0, 1]"),
        "strength_weibull_modulus": number(lambda v: v == 0 or v > 1,
                                           "0 (uniform strength) or a number > 1"),
    }


SCHEMA: dict = {
    "grading": {
        "aggregate_diameters_mm": DIAMETERS,
        "fuller_exponent": POSITIVE,
        "aggregate_volume_fraction": FRACTION,
        "mortar_diameters_mm": DIAMETERS,
    },
    "phases": {"mortar": _phase_schema(), "aggregate": _phase_schema()},
    "bonds": {
        "gamma": POSITIVE,
        "rotational_stiffness_factor": NON_NEGATIVE,
        "strength_correlation_length_mm": NON_NEGATIVE,
        "surface_compensation": number(lambda v: v in (0, 1),
                                       "0 (off) or 1 (the mantle's spheres' bonds compensated)"),
        "mm": _family_schema(),
        "itz": _family_schema(),
    },
    "contacts": {"shear_ratio": NON_NEGATIVE, "rolling_friction": NON_NEGATIVE},
    "numerics": {
        "local_damping": number(lambda v: 0 <= v < 1, "a number in [0, 1)"),
        "dt_safety": POSITIVE,
        "verlet_skin_ratio": POSITIVE,
        "unbalanced_force_tolerance": number(lambda v: 0 < v < 1, "a number in (0, 1)"),
    },
}


def _leaf_keys(schema: dict, prefix: str = "") -> list[str]:
    keys = []
    for k, v in schema.items():
        dotted = f"{prefix}{k}"
        keys.extend(_leaf_keys(v, dotted + ".") if isinstance(v, dict) else [dotted])
    return keys


def all_keys(schema: dict, prefix: str = "") -> list[str]:
    """Every dotted key of a nested schema, sections included."""
    keys = []
    for k, v in schema.items():
        keys.append(f"{prefix}{k}")
        if isinstance(v, dict):
            keys.extend(all_keys(v, f"{prefix}{k}."))
    return keys


def unknown_key_message(source: str, dotted: str, valid: list[str]) -> str:
    close = difflib.get_close_matches(dotted, valid, n=1, cutoff=0.5)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"{source}: unknown key '{dotted}'{hint}"


def read_yaml(path: Path) -> Any:
    """Parse a material or study file (`strict_yaml`); a syntax error names the
    file and the line."""
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError(f"{path}: {path.stat().st_size} bytes is not a material or "
                              f"study file (they are a few kB; the limit is {MAX_FILE_BYTES})")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text (UTF-8) file: byte {exc.start} is "
                          f"{exc.object[exc.start:exc.start + 1]!r}") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        return strict_yaml.load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f", line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        kind = "YAML error" if isinstance(exc, yaml.constructor.ConstructorError) else (
            "YAML syntax error")
        raise ConfigError(f"{path}{where}: {kind}: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: YAML error: {quote(str(exc), 200)}") from None


def parse_set(item: str) -> tuple[str, Any]:
    """'bonds.mm.modulus_gpa=35' -> ('bonds.mm.modulus_gpa', 35); the value is
    read as YAML (`strict_yaml`: 1e9 is a number), so numbers, lists and strings
    all work."""
    if "=" not in item:
        raise ConfigError(f"--set {quote(item)}: expected KEY=VALUE, e.g. bonds.gamma=0.4")
    key, _, text = item.partition("=")
    try:
        value = strict_yaml.load(text)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or "not valid YAML"
        raise ConfigError(f"--set {quote(item)}: the value is refused: {problem}") from None
    return key.strip(), value


def parse_sets(items) -> dict[str, Any]:
    """The ``--set KEY=VALUE`` options as a mapping; a key set twice is refused
    (which one would count is not for the tool to guess)."""
    out: dict[str, Any] = {}
    for item in items:
        key, value = parse_set(item)
        if key in out:
            raise ConfigError(f"--set {quote(key)} is given twice; give each key once")
        out[key] = value
    return out


def apply_overrides(data: dict, overrides: dict[str, Any], source: str) -> dict:
    """A copy of ``data`` with each dotted key of ``overrides`` set; unknown keys
    are refused, naming ``source`` (e.g. '--set' or the study file)."""
    out = copy.deepcopy(data)
    valid = _leaf_keys(SCHEMA)
    for dotted, value in overrides.items():
        node_schema, node = SCHEMA, out
        parts = dotted.split(".")
        for depth, part in enumerate(parts):
            if not isinstance(node_schema, dict) or part not in node_schema:
                raise ConfigError(unknown_key_message(source, dotted, valid))
            node_schema = node_schema[part]
            if depth < len(parts) - 1:
                if not isinstance(node.get(part), dict):
                    node[part] = {}
                node = node[part]
        if isinstance(node_schema, dict):
            raise ConfigError(f"{source}: '{dotted}' is a section; set one of its keys, "
                              f"e.g. '{dotted}.{next(iter(node_schema))}'")
        node[parts[-1]] = value
    return out


def check_section(value: Any, tree: dict, dotted: str, source: str, valid: list[str]) -> None:
    """``value`` must be a mapping whose keys are all in ``tree``; an unknown key
    is named with the nearest of ``valid``."""
    if not isinstance(value, dict):
        what = f"'{dotted}' must be a section" if dotted else "the file must be a mapping"
        raise ConfigError(f"{source}: {what} with the keys {', '.join(tree)}")
    for k in value:
        if k not in tree:
            key = f"{dotted}.{k}" if dotted else str(k)
            raise ConfigError(unknown_key_message(source, key, valid))


def _check(value: Any, schema: Any, dotted: str, source: str, valid: list[str]) -> None:
    if isinstance(schema, dict):
        check_section(value, schema, dotted, source, valid)
        for k, sub in schema.items():
            key = f"{dotted}.{k}" if dotted else k
            if k not in value:
                raise ConfigError(f"{source}: missing key '{key}'")
            _check(value[k], sub, key, source, valid)
        return
    if schema.kind == "number":
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not math.isfinite(value):
            raise ConfigError(f"{source}: '{dotted}' must be {schema.words}, got {quote(value)}")
    elif schema.kind == "pair":
        ok = (isinstance(value, list) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                      and math.isfinite(v) for v in value))
        if not ok:
            raise ConfigError(f"{source}: '{dotted}' must be {schema.words}, got {quote(value)}")
    if not schema.rule(value):
        raise ConfigError(f"{source}: '{dotted}' must be {schema.words}, got {quote(value)}")


#: keys added after material files were first written, with the value that
#: keeps the behaviour those files had; a file that leaves one out gets it
LATER_KEYS = {("bonds", "mm", "strength_weibull_modulus"): 0,
              ("bonds", "itz", "strength_weibull_modulus"): 0,
              ("bonds", "strength_correlation_length_mm"): 0,
              ("bonds", "surface_compensation"): 0,
              ("numerics", "unbalanced_force_tolerance"): 0.01,
              ("contacts", "rolling_friction"): 0}


def fill_later_keys(data: Any) -> Any:
    """``data`` with every absent LATER_KEYS entry set to its default, where the
    section above it exists (so a material file written before the key still
    means what it meant, and resolves to the same run ids as one that says so)."""
    for path, default in LATER_KEYS.items():
        node = data
        for part in path[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and path[-1] not in node:
            node[path[-1]] = default
    return data


def validate(data: Any, source: str) -> dict:
    """Check a whole material against the schema (absent LATER_KEYS filled in
    first); returns it."""
    fill_later_keys(data)
    _check(data, SCHEMA, "", source, all_keys(SCHEMA))
    return data


@dataclass(frozen=True)
class Material:
    """A validated material: the resolved key tree (units in the keys, as a
    person reads and writes it) and where it came from."""

    data: dict
    source: str

    def model_parameters(self) -> ModelParameters:
        """The core's parameters, in SI units."""
        d = self.data
        phases = tuple(Phase(density=p["density_kg_m3"],
                             contact_modulus=p["contact_modulus_gpa"] * 1e9,
                             friction=p["friction"])
                       for p in (d["phases"]["mortar"], d["phases"]["aggregate"]))
        families = tuple(BondFamily(modulus=f["modulus_gpa"] * 1e9, shear_ratio=f["shear_ratio"],
                                    tensile_strength=f["tensile_strength_mpa"] * 1e6,
                                    cohesion=f["cohesion_mpa"] * 1e6,
                                    friction_angle_deg=f["friction_angle_deg"],
                                    softening_ratio=f["softening_ratio"],
                                    moment_factor=f["moment_factor"],
                                    strength_weibull_modulus=f["strength_weibull_modulus"])
                         for f in (d["bonds"]["mm"], d["bonds"]["itz"]))
        n = d["numerics"]
        return ModelParameters(phases=phases, families=families, gamma=d["bonds"]["gamma"],
                               contact_shear_ratio=d["contacts"]["shear_ratio"],
                               rolling_friction=float(d["contacts"]["rolling_friction"]),
                               local_damping=n["local_damping"], dt_safety=n["dt_safety"],
                               rotational_stiffness_factor=d["bonds"]["rotational_stiffness_factor"],
                               verlet_skin_ratio=n["verlet_skin_ratio"],
                               strength_correlation_length=(
                                   d["bonds"]["strength_correlation_length_mm"] * 1e-3),
                               surface_compensation=d["bonds"]["surface_compensation"] == 1,
                               unbalanced_force_tolerance=n["unbalanced_force_tolerance"])

    def grading(self) -> Grading:
        g = self.data["grading"]
        return Grading(tuple(v * 1e-3 for v in g["aggregate_diameters_mm"]),
                       g["fuller_exponent"], g["aggregate_volume_fraction"],
                       tuple(v * 1e-3 for v in g["mortar_diameters_mm"]))

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.data, sort_keys=False)


def load_material(path: str | Path | None = None, overrides: dict[str, Any] | None = None,
                  override_source: str = "--set") -> Material:
    """Read, override and validate a material file (default configs/concrete.yaml)."""
    path = Path(path) if path is not None else DEFAULT_MATERIAL
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a material file is a mapping of sections "
                          f"({', '.join(SCHEMA)}), got {type(data).__name__}")
    validate(data, str(path))
    if overrides:
        data = apply_overrides(data, overrides, override_source)
        validate(data, f"{path} with {override_source}")
    return Material(data, str(path))
