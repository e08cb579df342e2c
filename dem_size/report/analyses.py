"""The analyses a size-effect paper needs, from a study's rows and groups: the
aspect-ratio correction factors beside the standards', the size-effect law fitted
to the diameter effect at H/D 2, and the post-peak displacement of a curve.

Conventions. A *strength ratio* is f(H/D) / f(2): the mean peak stress of a
group over that of the H/D = 2 group of the same diameter and end friction
(above 1: stronger than the reference cylinder). The standards give
*correction factors* that multiply a measured strength to give the H/D = 2 one,
f(2) / f(H/D); their strength ratio is 1 / factor. The standards' figures, as
the project's reference notes quote them (EN 12390 / EN 12504 are not among
those notes and are not used):

- ASTM C39 (and C42): factors 1.75 -> 0.98, 1.50 -> 0.96, 1.25 -> 0.93,
  1.00 -> 0.87, interpolated linearly between (as C39 says); no correction above
  H/D 1.75 (factor 1); none given below H/D 1.
- BS 1881-120 (Concrete Society TR11): in-situ cube strength = core strength x
  2.5 / (1.5 + 1/lambda), lambda = H/D, so that f(lambda) / f(2) =
  (1.5 + 1/lambda) / 2 (1.25 at 1, 1.083 at 1.5, 0.95 at 2.5).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .figures import friction_text
from .table import REFERENCE_ASPECT_RATIO, friction_order, with_defaults

# ASTM C39 Table: (H/D, factor multiplying the strength), the reference H/D 2 last
ASTM_C39_FACTORS = ((1.00, 0.87), (1.25, 0.93), (1.50, 0.96), (1.75, 0.98))
ASTM_C39_CORRECTED_UP_TO = 1.75  # C39 corrects H/D <= 1.75 only
MIN_DIAMETERS = 3  # a two-parameter law through fewer diameters says nothing

SIZE_LAW_COLUMNS = ("end_friction", "preparation", "f_inf_mpa", "f_inf_std_mpa", "d_b_mm", "d_b_std_mm",
                    "rms_mpa", "n_points", "diameters_mm", "meaningful", "message")
CORRECTION_COLUMNS = ("aspect_ratio", "end_friction", "preparation", "diameter_mm", "n_done", "n_done_ar2",
                      "strength_ratio", "strength_ratio_std", "astm_c39_ratio",
                      "bs1881_ratio")


# ---------------------------------------------------------------- standards

def astm_c39_ratio(aspect_ratio: float) -> float:
    """f(H/D) / f(2) of ASTM C39: 1 / its correction factor, the factor
    interpolated linearly in H/D between the table's rows; 1 above H/D 1.75 (no
    correction), NaN below H/D 1 (no factor given)."""
    a = float(aspect_ratio)
    if not math.isfinite(a) or a < ASTM_C39_FACTORS[0][0] - 1e-9:
        return math.nan
    if a > ASTM_C39_CORRECTED_UP_TO + 1e-9:
        return 1.0
    ratios, factors = zip(*ASTM_C39_FACTORS)
    return 1.0 / float(np.interp(a, ratios, factors))


def bs1881_ratio(aspect_ratio: float) -> float:
    """f(H/D) / f(2) of BS 1881-120's core factor 2.5 / (1.5 + 1/lambda):
    (1.5 + 1/lambda) / 2; NaN for a non-positive H/D."""
    a = float(aspect_ratio)
    return (1.5 + 1.0 / a) / 2.0 if math.isfinite(a) and a > 0 else math.nan


# ---------------------------------------------------------------- correction factors

def correction_table(groups: pd.DataFrame) -> pd.DataFrame:
    """The aspect-ratio correction factors of a study (`CORRECTION_COLUMNS`),
    one row per (H/D, friction, preparation, diameter) group with done runs
    whose H/D = 2 group (same diameter, friction and preparation) has done runs
    too, in the order H/D, friction, preparation, diameter.

    ``strength_ratio`` is the ratio of the means m_a / m_2 of the groups'
    peak stresses; ``strength_ratio_std`` its standard deviation propagated to
    first order from the replicates' sample standard deviations s, the two
    groups independent: R sqrt((s_a / m_a)^2 + (s_2 / m_2)^2) (0 at H/D 2
    itself, NaN where a group has a single replicate). ``groups`` is
    `table.group_summary`'s table."""
    ref = {}

    def key(g):
        return g["diameter_mm"], g["end_friction"], g.get("preparation", "cast") or "cast"

    for _, g in groups.iterrows():
        if np.isclose(g["aspect_ratio"], REFERENCE_ASPECT_RATIO) and g["n_done"] > 0:
            ref[key(g)] = g
    out = []
    for _, g in groups.iterrows():
        r = ref.get(key(g))
        if r is None or g["n_done"] == 0 or not np.isfinite(g["peak_stress_mpa_mean"]):
            continue
        ratio = g["peak_stress_mpa_mean"] / r["peak_stress_mpa_mean"]
        if np.isclose(g["aspect_ratio"], REFERENCE_ASPECT_RATIO):
            spread = 0.0
        else:
            spread = ratio * math.hypot(g["peak_stress_mpa_std"] / g["peak_stress_mpa_mean"],
                                        r["peak_stress_mpa_std"] / r["peak_stress_mpa_mean"])
        out.append({"aspect_ratio": float(g["aspect_ratio"]),
                    "end_friction": g["end_friction"], "preparation": key(g)[2],
                    "diameter_mm": float(g["diameter_mm"]),
                    "n_done": int(g["n_done"]), "n_done_ar2": int(r["n_done"]),
                    "strength_ratio": float(ratio), "strength_ratio_std": float(spread),
                    "astm_c39_ratio": astm_c39_ratio(g["aspect_ratio"]),
                    "bs1881_ratio": bs1881_ratio(g["aspect_ratio"])})
    table = pd.DataFrame(out, columns=list(CORRECTION_COLUMNS))
    order = sorted(range(len(table)), key=lambda i: (
        table["aspect_ratio"].iat[i], friction_order(table["end_friction"].iat[i]),
        table["preparation"].iat[i], table["diameter_mm"].iat[i]))
    return table.iloc[order].reset_index(drop=True)


def correction_markdown(table: pd.DataFrame) -> str:
    """The correction table in the form of ASTM C39's: one row per H/D, one
    column per (friction, diameter) with the study's f(H/D) / f(2) ± its
    propagated standard deviation, then the standards' f(H/D) / f(2)."""
    columns = sorted({(f, p, d) for f, p, d in zip(table["end_friction"], table["preparation"],
                                                   table["diameter_mm"])},
                     key=lambda k: (friction_order(k[0]), k[1], k[2]))
    several = len(set(table["preparation"])) > 1
    head = (["H/D"] + [f"{friction_text(f)}, D {d:g} mm" + (f", {p}" if several else "")
                       for f, p, d in columns]
            + ["ASTM C39 (1 / factor)", "BS 1881-120"])
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in head) + "|"]
    for a in sorted(table["aspect_ratio"].unique()):
        at = table[np.isclose(table["aspect_ratio"], a)]
        cells = [f"{a:g}"]
        for f, p, d in columns:
            hit = at[(at["end_friction"] == f) & (at["preparation"] == p)
                     & np.isclose(at["diameter_mm"], d)]
            if not len(hit):
                cells.append("-")
                continue
            r, s = hit["strength_ratio"].iat[0], hit["strength_ratio_std"].iat[0]
            cells.append(f"{r:.3f}" + (f" ± {s:.3f}" if math.isfinite(s) and s > 0 else ""))
        for name in ("astm_c39_ratio", "bs1881_ratio"):
            v = at[name].iat[0]
            cells.append(f"{v:.3f}" if math.isfinite(v) else "-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------- size-effect law

@dataclass(frozen=True)
class SizeLawFit:
    """Bažant's type-1 size-effect law f = f_inf (1 + D_b / D)^(1/2) fitted by
    least squares to the replicates' peak stresses at H/D 2 of one friction.

    f_inf_mpa, d_b_mm the parameters and f_inf_std_mpa, d_b_std_mm their
    standard deviations, from the covariance s^2 (J^T J)^-1 at the optimum
    (s^2 = residual sum of squares / (n - 2)); rms_mpa the residuals' root mean
    square; n_points, diameters_mm what was fitted. ``meaningful`` is False
    where the data rise with the diameter (D_b < 0, which the law does not
    allow), fall faster than it can (f_inf^2 <= 0) or the iteration does not
    converge; ``message`` says which."""

    end_friction: str
    f_inf_mpa: float
    d_b_mm: float
    f_inf_std_mpa: float
    d_b_std_mm: float
    rms_mpa: float
    n_points: int
    diameters_mm: tuple
    meaningful: bool
    message: str = ""
    preparation: str = "cast"

    def stress_mpa(self, diameter_mm) -> np.ndarray:
        d = np.asarray(diameter_mm, float)
        return self.f_inf_mpa * np.sqrt(1.0 + self.d_b_mm / d)


def fit_size_law(diameter_mm, stress_mpa, end_friction: str = "") -> SizeLawFit:
    """`SizeLawFit` of the points (D [mm], f [MPa]). Starts from the linear
    least squares of f^2 = A + B / D (A = f_inf^2, B = f_inf^2 D_b) and
    refines by Gauss-Newton on the residuals in f. Needs at least
    `MIN_DIAMETERS` distinct diameters (ValueError otherwise)."""
    d = np.asarray(diameter_mm, float)
    f = np.asarray(stress_mpa, float)
    keep = np.isfinite(d) & np.isfinite(f) & (d > 0)
    d, f = d[keep], f[keep]
    diameters = tuple(float(x) for x in np.unique(d))
    if len(diameters) < MIN_DIAMETERS:
        raise ValueError(f"the size-effect law needs {MIN_DIAMETERS} diameters, "
                         f"got {len(diameters)}")
    design = np.column_stack([np.ones_like(d), 1.0 / d])
    (a, b), *_ = np.linalg.lstsq(design, f * f, rcond=None)
    if a <= 0:
        return SizeLawFit(end_friction, math.nan, math.nan, math.nan, math.nan, math.nan,
                          len(d), diameters, False,
                          "the strength falls faster with the diameter than the law allows "
                          "(f_inf^2 <= 0 in f^2 = f_inf^2 (1 + D_b / D))")
    p, converged = np.array([math.sqrt(a), b / a]), False
    for _ in range(50):
        r, jac = _residuals(p, d, f)
        step, *_ = np.linalg.lstsq(jac, -r, rcond=None)
        p = p + step
        if np.all(np.abs(step) <= 1e-12 * (1.0 + np.abs(p))):
            converged = True
            break
    r, jac = _residuals(p, d, f)
    dof = len(d) - 2
    s2 = float(r @ r) / dof if dof > 0 else math.nan
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    f_inf, d_b = float(p[0]), float(p[1])
    meaningful, message = True, ""
    if not converged or not np.all(1.0 + d_b / d > 0):
        meaningful = False
        message = "the least squares did not converge to a law defined at every diameter"
    elif d_b < 0:
        meaningful = False
        message = (f"the mean strength rises with the diameter: D_b would be {d_b:.3g} mm < 0, "
                   "which the law (strength falling with size) does not allow; no fit drawn")
    return SizeLawFit(end_friction, f_inf, d_b, math.sqrt(max(cov[0, 0], 0.0)),
                      math.sqrt(max(cov[1, 1], 0.0)), float(math.sqrt(np.mean(r * r))),
                      len(d), diameters, meaningful, message)


def size_law_table(fits: list[SizeLawFit]) -> pd.DataFrame:
    """The fits as a table (`SIZE_LAW_COLUMNS`), the diameters joined by ';'."""
    return pd.DataFrame([{**{k: getattr(x, k) for k in SIZE_LAW_COLUMNS},
                          "diameters_mm": ";".join(f"{d:g}" for d in x.diameters_mm)}
                         for x in fits], columns=list(SIZE_LAW_COLUMNS))


def _residuals(p: np.ndarray, d: np.ndarray, f: np.ndarray):
    """Residuals model - data of the law at p = (f_inf, D_b), and their Jacobian."""
    root = np.sqrt(np.maximum(1.0 + p[1] / d, 1e-300))
    jac = np.column_stack([root, p[0] / (2.0 * root * d)])
    return p[0] * root - f, jac


def size_law_fits(rows: pd.DataFrame) -> tuple[list[SizeLawFit], list[str]]:
    """The size-effect law fitted per end friction to the done runs at H/D 2
    (every replicate a point), and a line per friction skipped for having fewer
    than `MIN_DIAMETERS` diameters there."""
    done = rows[(rows["status"] == "done")
                & np.isclose(pd.to_numeric(rows["aspect_ratio"], errors="coerce"),
                             REFERENCE_ASPECT_RATIO)]
    fits, skipped = [], []
    prep = with_defaults(done)["preparation"]
    several = len(set(prep)) > 1
    pairs = sorted({(mu, p) for mu, p in zip(done["end_friction"], prep)},
                   key=lambda k: (friction_order(k[0]), k[1]))
    for mu, p in pairs:
        g = done[(done["end_friction"] == mu) & (prep == p)]
        d = pd.to_numeric(g["diameter_mm"], errors="coerce").to_numpy(float)
        f = pd.to_numeric(g["peak_stress_mpa"], errors="coerce").to_numpy(float)
        n = len(np.unique(d[np.isfinite(d) & np.isfinite(f)]))
        if n < MIN_DIAMETERS:
            skipped.append(f"{friction_text(mu)}{f', {p}' if several else ''}: {n} "
                           f"diameter{'' if n == 1 else 's'} with done "
                           f"H/D {REFERENCE_ASPECT_RATIO:g} runs, fewer than the "
                           f"{MIN_DIAMETERS} a fit needs: no size-effect law fitted")
            continue
        fits.append(dataclasses.replace(fit_size_law(d, f, mu), preparation=p))
    return fits, skipped


# ---------------------------------------------------------------- post-peak

def post_peak_displacement(strain: np.ndarray, stress_mpa: np.ndarray,
                           height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(displacement [m], stress) of a curve from its peak on: the platen
    displacement beyond the peak, u = (strain - strain at the peak) x height
    (the strain is the platens' gap change over the specimen height), from the
    first largest sample to the end."""
    strain, stress = np.asarray(strain, float), np.asarray(stress_mpa, float)
    k = int(np.argmax(stress))
    return (strain[k:] - strain[k]) * float(height_m), stress[k:]


# ---------------------------------------------------------------- confined strength

RICHART_COLUMNS = ("diameter_mm", "aspect_ratio", "preparation", "end_friction", "f_c_mpa",
                   "f_c_std_mpa", "k", "k_std", "friction_angle_deg", "friction_angle_std_deg",
                   "max_confinement_over_f_c", "n_points", "confinements_mpa")


@dataclass(frozen=True)
class RichartFit:
    """Richart's f_cc = f_c + k P fitted to the peak axial stresses of a group's
    confined and unconfined runs: f_c and k with their standard deviations
    (from the covariance s^2 (X^T X)^-1, s^2 the residual sum of squares over
    n - 2; NaN with 2 points), and the Mohr-Coulomb friction angle phi of k =
    (1 + sin phi) / (1 - sin phi), its deviation d phi / d k = 1 / ((k + 1)
    sqrt(k)) times k's."""

    diameter_mm: float
    aspect_ratio: float
    preparation: str
    end_friction: str
    f_c_mpa: float
    f_c_std_mpa: float
    k: float
    k_std: float
    friction_angle_deg: float
    friction_angle_std_deg: float
    max_confinement_over_f_c: float
    n_points: int
    confinements_mpa: tuple

    def stress_mpa(self, confinement_mpa) -> np.ndarray:
        return self.f_c_mpa + self.k * np.asarray(confinement_mpa, float)


def fit_richart(p_mpa, f_mpa, key: tuple = (math.nan, math.nan, "", "")) -> RichartFit:
    """`RichartFit` of the points (P [MPa], f [MPa]); ``key`` the group's
    (diameter, aspect ratio, preparation, end friction)."""
    p, f = np.asarray(p_mpa, float), np.asarray(f_mpa, float)
    ok = np.isfinite(p) & np.isfinite(f)
    p, f = p[ok], f[ok]
    x = np.stack([np.ones_like(p), p], axis=1)
    (f_c, k), *_ = np.linalg.lstsq(x, f, rcond=None)
    n = len(p)
    if n > 2:
        s2 = float(np.sum((f - x @ np.array([f_c, k])) ** 2)) / (n - 2)
        cov = s2 * np.linalg.inv(x.T @ x)
        f_c_std, k_std = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
    else:
        f_c_std = k_std = math.nan
    if k > 1:
        phi = math.degrees(math.asin((k - 1) / (k + 1)))
        phi_std = math.degrees(k_std / ((k + 1) * math.sqrt(k)))
    else:
        phi = phi_std = math.nan
    return RichartFit(float(key[0]), float(key[1]), str(key[2]), str(key[3]), float(f_c),
                      f_c_std, float(k), k_std, phi, phi_std,
                      float(p.max() / f_c) if f_c > 0 else math.nan, n,
                      tuple(float(v) for v in np.unique(p)))


def richart_fits(rows: pd.DataFrame) -> list[RichartFit]:
    """A `RichartFit` per (diameter, aspect ratio, preparation, end friction)
    whose done runs hold at least two confinements (0, the uniaxial test,
    counts as one)."""
    done = with_defaults(rows[rows["status"] == "done"])
    fits = []
    keys = ["diameter_mm", "aspect_ratio", "preparation", "end_friction"]
    for key, g in done.groupby(keys, sort=True):
        p = g["confinement_mpa"].to_numpy(float)
        if len(np.unique(p)) < 2:
            continue
        fits.append(fit_richart(p, pd.to_numeric(g["peak_stress_mpa"], errors="coerce"), key))
    return fits


def richart_table(fits: list[RichartFit]) -> pd.DataFrame:
    return pd.DataFrame([{c: getattr(f, c) if c != "confinements_mpa" else
                          " ".join(f"{v:g}" for v in f.confinements_mpa)
                          for c in RICHART_COLUMNS} for f in fits], columns=list(RICHART_COLUMNS))
