"""Calibration: fit a material's micro-parameters to a concrete's measured
compressive strength, modulus and peak strain with a few runs of one specimen.

The procedure uses three scalings of the bonded-particle model, so that each
target has one knob and the knobs interact little:

- **modulus**: every stiffness (both bond families' `modulus_gpa`, both
  phases' `contact_modulus_gpa`) times s_E stretches every force-displacement
  law along its displacement axis. In a quasi-static test that makes the curve
  sigma(eps s_E): the modulus scales with s_E, the peak stress stays and the
  peak strain scales with 1 / s_E. A run is loaded at a rate set for an
  expected peak strain, so a stiffer material reaches its peak in fewer wave
  transits and departs from this (measured on a 584-particle specimen at 20
  transits: s_E = 2 gave 1.65 times the modulus and 0.84 times the peak).
- **strength**: both families' `tensile_strength_mpa` and `cohesion_mpa` times
  s_S scale every bond's failure envelope; the peak stress scales with s_S
  (nearly: the frictional contacts do not scale; s_S = 2 gave 1.93 times the
  peak and 1.06 times the modulus).
- **ductility**: the dimensionless peak strain r = eps_c E_c / f_c (1 for a
  linear-brittle response, about 1.6 for concrete) does not change under the
  two scalings above. It is set by the bonds' `moment_factor` beta (both
  families): how much of the bending and twisting moments counts in the bond
  stresses. With beta = 1 the bonds of a particle chain that starts to buckle
  fail in bending at once and the response is brittle up to the peak; with
  beta = 0 only the forces count, the cracks spread gradually, and the
  response is ductile before and after the peak (measured on a 30 x 60 mm
  cylinder: r = 1.73 at beta = 0, 1.24 at beta = 1). The softening ratio of
  the tension law, the knob one would try first, barely moves r (1.20-1.26 for
  softening ratios from 0 to 10 on the same specimen) and is left as the
  material file has it. beta is fitted by a secant on r against beta, started
  with a slope of FIRST_DUCTILITY_SLOPE and kept in [0, 1]; a target beyond
  r(0) or r(1) is out of reach, and the report says so.

The modulus is the gauge's chord modulus (`modulus_gpa`), and the peak strain
is read on the same gauge length by default (``Targets.peak_strain_on``
"gauge", `peak_gauge_strain`), as a laboratory reads both; "platens" fits the
platens' approach over the height (`peak_strain`) instead, which under steel
platens reads about 0.92-0.94 of the gauge at H/D 2 (the confined ends strain
less). FIRST_DUCTILITY_SLOPE and the r figures above were measured on the
platens' peak strain; from the second run on the secant uses the runs' own.

Each step runs the specimen, then updates s_E by E_target / E, s_S by f_target
/ f and beta by the secant, until the three values are within their tolerances
or the run budget is spent. The same inputs give the same steps and the same
file: the packing is one (cached) packing, the runs are deterministic, and every
value is rounded to four significant figures before it is run, so that the file
written reproduces the last run exactly.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..config.material import ConfigError, Material, validate
from .compression import Loading, run_compression

MODULUS_KEYS = ("bonds.mm.modulus_gpa", "bonds.itz.modulus_gpa",
                "phases.mortar.contact_modulus_gpa", "phases.aggregate.contact_modulus_gpa")
STRENGTH_KEYS = ("bonds.mm.tensile_strength_mpa", "bonds.mm.cohesion_mpa",
                 "bonds.itz.tensile_strength_mpa", "bonds.itz.cohesion_mpa")
MOMENT_KEYS = ("bonds.mm.moment_factor", "bonds.itz.moment_factor")
FIRST_DUCTILITY_SLOPE = -0.5  # d r / d beta until a secant is known (measured: -0.49)


#: where the peak strain is read: the strain gauges' length in the middle of the
#: height (as a laboratory reads it, and the chord modulus), or the platens'
#: approach over the height
STRAIN_SOURCES = {"gauge": "peak_gauge_strain", "platens": "peak_strain"}


@dataclass(frozen=True)
class Targets:
    peak_stress_mpa: float
    modulus_gpa: float
    peak_strain: float | None = None
    peak_strain_on: str = "gauge"  # a key of STRAIN_SOURCES
    # relative tolerances
    peak_stress_tol: float = 0.02
    modulus_tol: float = 0.05
    peak_strain_tol: float = 0.05

    def __post_init__(self):
        if self.peak_strain_on not in STRAIN_SOURCES:
            raise ValueError(f"peak_strain_on must be one of {', '.join(STRAIN_SOURCES)}, "
                             f"got {self.peak_strain_on!r}")

    def errors(self, f: float, e: float, eps: float) -> dict[str, float]:
        out = {"peak_stress": f / self.peak_stress_mpa - 1.0, "modulus": e / self.modulus_gpa - 1.0}
        if self.peak_strain is not None:
            out["peak_strain"] = eps / self.peak_strain - 1.0
        return out

    def met(self, f: float, e: float, eps: float) -> bool:
        err = self.errors(f, e, eps)
        tol = {"peak_stress": self.peak_stress_tol, "modulus": self.modulus_tol,
               "peak_strain": self.peak_strain_tol}
        return all(abs(v) <= tol[k] for k, v in err.items())


@dataclass
class CalibrationRun:
    """One run of the calibration: the values it used and what it gave."""

    run: int
    values: dict[str, float]        # the calibrated keys as run
    peak_stress_mpa: float
    modulus_gpa: float
    peak_strain: float              # read where the targets' peak_strain_on says
    wall_s: float

    @property
    def ductility(self) -> float:
        return self.peak_strain * self.modulus_gpa * 1e3 / self.peak_stress_mpa


@dataclass
class Calibration:
    material: Material              # the material of the best run
    runs: list[CalibrationRun] = field(default_factory=list)
    converged: bool = False
    best: int = 0                   # index into runs
    notes: list[str] = field(default_factory=list)


def _get(data: dict, dotted: str):
    node = data
    for part in dotted.split("."):
        node = node[part]
    return node


def _set(data: dict, dotted: str, value) -> None:
    *path, last = dotted.split(".")
    node = data
    for part in path:
        node = node[part]
    node[last] = value


def round4(x: float) -> float:
    return float(f"{x:.4g}")


def scaled_material(base: Material, s_e: float, s_s: float, beta: float | None) -> Material:
    """The base material with its stiffnesses times s_e, strengths times s_s
    (each value to 4 figures) and the moment factor of both bond families set to
    beta (None: unchanged)."""
    data = copy.deepcopy(base.data)
    for keys, s in ((MODULUS_KEYS, s_e), (STRENGTH_KEYS, s_s)):
        for k in keys:
            _set(data, k, round4(_get(base.data, k) * s))
    if beta is not None:
        for k in MOMENT_KEYS:
            _set(data, k, round4(beta))
    source = f"{base.source} (calibrating)"
    return Material(validate(data, source), source)


def _distance(targets: Targets, run: CalibrationRun) -> float:
    return sum(abs(v) for v in targets.errors(run.peak_stress_mpa, run.modulus_gpa,
                                              run.peak_strain).values())


def calibrate(base: Material, targets: Targets, packing, diameter: float, end_friction: float,
              transits_to_peak: float = 240.0, max_runs: int = 8, threads: int | None = None,
              report=None, seed: int = 0) -> Calibration:
    """Fit ``base`` to ``targets`` on one specimen (``packing``, nominal
    ``diameter`` [m]; ``seed``, the packing's, draws the bond strength factors
    when the material scatters them); see the module's docstring. ``report(run)``
    is called after each run."""
    if max_runs < 1:
        raise ValueError("max_runs must be >= 1")
    if targets.peak_strain is not None and not (
            targets.peak_strain * targets.modulus_gpa * 1e3 / targets.peak_stress_mpa > 1.0):
        raise ConfigError("the target peak strain must exceed peak stress / modulus (the "
                          "strain of a linear response up to the peak)")
    s_e, s_s = 1.0, 1.0
    beta = None
    r_target = None
    if targets.peak_strain is not None:
        beta = _get(base.data, MOMENT_KEYS[0])
        r_target = targets.peak_strain * targets.modulus_gpa * 1e3 / targets.peak_stress_mpa
    strain_key = STRAIN_SOURCES[targets.peak_strain_on]
    history: list[tuple[float, float]] = []  # (beta, ductility r)
    result = Calibration(base)
    loading = Loading(end_friction=end_friction, transits_to_peak=transits_to_peak)
    for k in range(max_runs):
        material = scaled_material(base, s_e, s_s, beta)
        t0 = time.perf_counter()
        out = run_compression(packing, material.model_parameters(), loading, threads=threads,
                              diameter=diameter, seed=seed)
        a = out.attrs
        values = {key: _get(material.data, key)
                  for key in MODULUS_KEYS + STRENGTH_KEYS + MOMENT_KEYS}
        run = CalibrationRun(k + 1, values, a["peak_stress_mpa"], a["modulus_gpa"],
                             a[strain_key], time.perf_counter() - t0)
        result.runs.append(run)
        if report:
            report(run)
        if not all(math.isfinite(v) and v > 0 for v in (run.peak_stress_mpa, run.modulus_gpa,
                                                       run.peak_strain)):
            raise RuntimeError(f"calibration run {k + 1} gave no usable peak or modulus "
                               f"({run.peak_stress_mpa}, {run.modulus_gpa}, {run.peak_strain})")
        if _distance(targets, run) <= _distance(targets, result.runs[result.best]):
            result.best, result.material = k, material
        if targets.met(run.peak_stress_mpa, run.modulus_gpa, run.peak_strain):
            result.converged = True
            result.best, result.material = k, material
            break
        s_e *= targets.modulus_gpa / run.modulus_gpa
        s_s *= targets.peak_stress_mpa / run.peak_stress_mpa
        if beta is not None:
            beta = _next_beta(history, beta, run.ductility, r_target, result.notes, k + 1)
    return result


def _next_beta(history: list[tuple[float, float]], beta: float, r: float, r_target: float,
               notes: list[str], run: int) -> float:
    """The moment factor for the next run: a secant step on r(beta) towards
    r_target from the runs so far (``history``, extended here), kept in [0, 1]."""
    history.append((beta, r))
    slope = FIRST_DUCTILITY_SLOPE
    if len(history) >= 2 and history[-1][0] != history[-2][0]:
        slope = (history[-1][1] - history[-2][1]) / (history[-1][0] - history[-2][0])
    if not slope < 0.0:
        # r did not fall as beta grew: the runs' scatter hides the trend; go back to
        # the prior slope rather than stepping the wrong way
        slope = FIRST_DUCTILITY_SLOPE
    new = min(1.0, max(0.0, beta + (r_target - r) / slope))
    if new == beta and new in (0.0, 1.0):
        side = "above r(0)" if new == 0.0 else "below r(1)"
        if not any("out of the moment factor's reach" in n for n in notes):
            notes.append(f"after run {run}: the ductility target r = {r_target:.3f} is {side} "
                         f"(r = {r:.3f} at moment factor {beta:g}); out of the moment "
                         f"factor's reach")
    return new


def write_calibrated(path: Path, base: Material, calibration: Calibration, targets: Targets,
                     specimen: str) -> Path:
    """Write the calibrated material: the base file with its comments, its keys
    set to the calibrated values (ruamel.yaml keeps the layout), and a header
    that records the targets, what the best run achieved and the runs taken."""
    from ruamel.yaml import YAML

    yaml = YAML()
    yaml.preserve_quotes = True
    base_path = Path(base.source)
    if base_path.is_file():
        with open(base_path) as f:
            doc = yaml.load(f)
    else:
        doc = copy.deepcopy(base.data)
    # the resolved base (overrides included), then the calibrated values
    for group in calibration.material.data:
        for key, value in _leaves(calibration.material.data[group], group):
            _set_path(doc, key, value)
    best = calibration.runs[calibration.best]
    lines = [f"Calibrated by `dem-size calibrate` on {time.strftime('%Y-%m-%d')} against {specimen}:",
             f"targets peak stress {targets.peak_stress_mpa:g} MPa, modulus "
             f"{targets.modulus_gpa:g} GPa"
             + (f", peak strain {targets.peak_strain:g}" if targets.peak_strain else "")
             + f" (strains on the {targets.peak_strain_on});",
             f"achieved {best.peak_stress_mpa:.2f} MPa, {best.modulus_gpa:.2f} GPa, peak strain "
             f"{best.peak_strain:.5f} (run {best.run} of {len(calibration.runs)}"
             + ("" if calibration.converged else ", NOT within the tolerances") + ").",
             f"Calibrated from {base.source}.", *calibration.notes]
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write("".join(f"# {line}\n" for line in lines))
        yaml.dump(doc, f)
    tmp.replace(path)
    return path


def _leaves(node, prefix):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, f"{prefix}.{k}")
    else:
        yield prefix, node


def _set_path(doc, dotted: str, value) -> None:
    *path, last = dotted.split(".")
    node = doc
    for part in path:
        node = node[part]
    old = node.get(last)
    if isinstance(value, list) and old is not None:
        for i, v in enumerate(value):
            if old[i] != v:
                old[i] = v
    elif old != value:
        node[last] = value
