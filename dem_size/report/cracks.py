"""The crack pattern of a run read in one plane: the breaks near a diametral
plane, classed by when they broke, and the damage map of that plane.

The plane is the x-z plane through the cylinder's axis (y = 0: packings are made
on the z axis). The slice keeps the breaks within one r_max of it (|y| <= r_max,
r_max the largest particle radius of the run), at their contact points when they
broke. The damage map counts the bonds of that slab by their contact points at
bond creation, in cells of about r_max in x and z that tile the specimen
outline, and gives the fraction of each cell's bonds broken at the end
of the run. Cells of r_max, not 2 r_max: with 10 mm aggregate a 30 mm cylinder is
only three 2 r_max cells wide, too coarse to show a cone or a split, while an
r_max cell of the slab still holds about 80 bonds (D 30 mm, default concrete),
a sampling error of the fraction near 0.05.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml

BEFORE_PEAK, TO_80_POST_PEAK, AFTER_80_POST_PEAK = 0, 1, 2
TIME_CLASSES = ("before the peak", "peak to 80 % post-peak", "after 80 % post-peak")
POST_PEAK_FRACTION = 0.8
CELL_RADII = 1.0  # the damage map's cell side, in r_max
HEIGHT_BANDS = 5  # the failure zone's bands of the height
END_ZONE = 0.4  # the share of the height at each end that `FailureZone.end_share` counts
END_LAYER = 0.1  # the share of the height at each end whose particles `end_slip` compares


def largest_radius(run: dict) -> float | None:
    """r_max [m]: the largest particle radius of the run, from its particles or,
    in a file written before they were recorded, from the grading of its
    config (half the largest diameter); None when neither is there."""
    radius = (run.get("particles") or {}).get("radius_m")
    if radius is not None and len(radius):
        return float(np.max(radius))
    try:
        grading = yaml.safe_load(run["attrs"]["config"])["material"]["grading"]
        return 0.5e-3 * max(max(grading["aggregate_diameters_mm"]),
                            max(grading["mortar_diameters_mm"]))
    except (KeyError, TypeError, ValueError, yaml.YAMLError):
        return None


def time_bounds(step: np.ndarray, stress_mpa: np.ndarray) -> tuple[int, int | None]:
    """(peak step, 80 % step) of a curve: the step of its first largest sample,
    and that of the first sample after it whose stress is at most 0.8 times the
    peak (None when the run stopped before one)."""
    step, stress = np.asarray(step), np.asarray(stress_mpa, float)
    k = int(np.argmax(stress))
    after = np.flatnonzero(stress[k + 1:] <= POST_PEAK_FRACTION * stress[k])
    return int(step[k]), (int(step[k + 1 + after[0]]) if len(after) else None)


def time_classes(break_step: np.ndarray, peak_step: int, step_80: int | None) -> np.ndarray:
    """(K,) int8 the class of each break by its step s: BEFORE_PEAK for
    s <= peak step (it broke by the peak sample), TO_80_POST_PEAK for
    peak step < s <= 80 % step, AFTER_80_POST_PEAK for later ones."""
    s = np.asarray(break_step)
    out = np.full(s.shape, TO_80_POST_PEAK, dtype=np.int8)
    out[s <= peak_step] = BEFORE_PEAK
    if step_80 is not None:
        out[s > step_80] = AFTER_80_POST_PEAK
    return out


@dataclass(frozen=True)
class CrackSlice:
    """The breaks within ``half_width_m`` of the plane y = 0: x_m, z_m (K,)
    their in-plane coordinates [m], time_class (K,) int8 (`time_classes`),
    with the curve's peak step and 80 % step (None: not reached)."""

    x_m: np.ndarray
    z_m: np.ndarray
    time_class: np.ndarray
    half_width_m: float
    peak_step: int
    step_80: int | None
    n_breaks: int  # in the whole specimen


def crack_slice(run: dict, half_width_m: float | None = None) -> CrackSlice | None:
    """The slice of a run (`CrackSlice`), half width r_max unless given; None
    when r_max is not known (`largest_radius`)."""
    half = largest_radius(run) if half_width_m is None else half_width_m
    if half is None:
        return None
    b = run["breaks"]
    pos = np.asarray(b["position_m"], float).reshape(-1, 3)
    keep = np.abs(pos[:, 1]) <= half
    peak_step, step_80 = time_bounds(run["step"], run["stress_mpa"])
    return CrackSlice(pos[keep, 0], pos[keep, 2],
                      time_classes(np.asarray(b["step"])[keep], peak_step, step_80),
                      float(half), peak_step, step_80, len(pos))


@dataclass(frozen=True)
class DamageMap:
    """The damage of the slab |y| <= half_width_m, in cells of about cell_m:
    bonds and broken (nx, nz)
    int64 the bonds whose contact point at creation lies in each cell, and how
    many of them broke; fraction (nx, nz) broken / bonds, NaN in a cell
    without bonds; x_edges_m (nx + 1,), z_edges_m (nz + 1,) the cell edges [m]."""

    x_edges_m: np.ndarray
    z_edges_m: np.ndarray
    bonds: np.ndarray
    broken: np.ndarray
    fraction: np.ndarray
    cell_m: float
    half_width_m: float


def damage_map(run: dict, outline: tuple[float, float, float, float],
               cell_m: float | None = None,
               half_width_m: float | None = None) -> DamageMap | None:
    """The damage map of a run over ``outline`` (x_min, x_max, z_min, z_max)
    [m] in cells of about ``cell_m`` (default r_max) that tile it, slab
    half width r_max unless given; None for a file without the bonds' points
    (``particles/bond_x0_m`` and ``breaks/bond``, recorded since the damage map)."""
    points = (run.get("particles") or {}).get("bond_x0_m")
    broken_bonds = run["breaks"].get("bond")
    r_max = largest_radius(run)
    if points is None or broken_bonds is None or r_max is None:
        return None
    half = r_max if half_width_m is None else half_width_m
    cell = CELL_RADII * r_max if cell_m is None else cell_m
    x_edges, z_edges = (_tiling_edges(a, b, cell) for a, b in
                        ((outline[0], outline[1]), (outline[2], outline[3])))
    p = np.asarray(points, float).reshape(-1, 3)
    broken = np.zeros(len(p), dtype=bool)
    broken[np.asarray(broken_bonds, dtype=np.int64)] = True
    keep = np.abs(p[:, 1]) <= half

    def count(sel):
        h, _, _ = np.histogram2d(p[sel, 0], p[sel, 2], bins=(x_edges, z_edges))
        return h.astype(np.int64)

    bonds, hit = count(keep), count(keep & broken)
    fraction = np.divide(hit, bonds, out=np.full(bonds.shape, np.nan), where=bonds > 0)
    return DamageMap(x_edges, z_edges, bonds, hit, fraction, float(cell), float(half))


def _tiling_edges(low: float, high: float, cell: float) -> np.ndarray:
    """The edges of the equal cells, nearest ``cell`` in size, that tile
    [low, high] (no cell half outside the specimen)."""
    return np.linspace(low, high, max(1, round((high - low) / cell)) + 1)



@dataclass(frozen=True)
class FailureZone:
    """Where along the height a run broke, and whether its ends slid.

    shares (3, HEIGHT_BANDS): the share of each time class's breaks (rows as
    TIME_CLASSES) in each band of the height, bottom first, NaN for a class
    without breaks; counts (3,) the breaks of each class; end_share the larger
    of the shares of the peak-to-80 % breaks in the lower and in the upper
    END_ZONE of the height (END_ZONE itself when they are spread evenly, 1.0
    when they all lie at one end; NaN without such breaks), end the end that
    holds it ('bottom' or 'top'; '' without such breaks or for a tie);
    end_slip_m the lateral slip of the specimen's ends at the end of the run
    (`end_slip`)."""

    shares: np.ndarray
    counts: np.ndarray
    end_share: float
    end: str
    end_slip_m: float


def failure_zone(run: dict) -> FailureZone | None:
    """The failure zone of a run (`FailureZone`): breaks by their contact points
    over the specimen's height, its ends those of the particles at bonding
    (the lowest and highest sphere surface, as the test puts its platens);
    None for a file without the particles' positions."""
    parts = run.get("particles") or {}
    if any(parts.get(k) is None for k in ("x0_m", "x_m", "radius_m")):
        return None
    x0 = np.asarray(parts["x0_m"], float).reshape(-1, 3)
    radius = np.asarray(parts["radius_m"], float)
    bottom, top = specimen_ends(x0, radius)
    z = (np.asarray(run["breaks"]["position_m"], float).reshape(-1, 3)[:, 2] - bottom) / (
        top - bottom)
    peak_step, step_80 = time_bounds(run["step"], run["stress_mpa"])
    cls = time_classes(np.asarray(run["breaks"]["step"]), peak_step, step_80)
    edges = np.arange(HEIGHT_BANDS + 1) / HEIGHT_BANDS  # i / n exactly rounded
    band = np.clip(np.searchsorted(edges, z, side="right") - 1, 0, HEIGHT_BANDS - 1)
    hits = np.zeros((len(TIME_CLASSES), HEIGHT_BANDS), dtype=np.int64)
    np.add.at(hits, (cls.astype(np.int64), band), 1)
    counts = hits.sum(axis=1)
    shares = np.divide(hits, counts[:, None], out=np.full(hits.shape, np.nan),
                       where=counts[:, None] > 0)
    post = z[cls == TO_80_POST_PEAK]
    if len(post):
        low, high = float(np.mean(post < END_ZONE)), float(np.mean(post > 1.0 - END_ZONE))
        share, end = max(low, high), ("top" if high > low else "bottom" if low > high else "")
    else:
        share, end = float("nan"), ""
    return FailureZone(shares, counts, share, end,
                       end_slip(x0, np.asarray(parts["x_m"], float).reshape(-1, 3), radius))


@dataclass(frozen=True)
class RadialDamage:
    """How the damage of a run is spread over the distance from its mantle.

    depth_edges_m (n + 1,) the bands' edges in depth below the mantle [m], the
    last one the axis; bonds (n,) int64 the bonds whose contact point at
    creation lies in each band (within the height range that `radial_damage`
    counts); broken (3, n) int64 how many of them broke in each time class
    (rows as TIME_CLASSES); fraction (3, n) the share of each band's bonds
    broken by the end of each class (cumulative: by the peak, by 80 %
    post-peak, by the end of the run), NaN in a band without bonds."""

    depth_edges_m: np.ndarray
    bonds: np.ndarray
    broken: np.ndarray
    fraction: np.ndarray


def radial_damage(run: dict, depth_edges_mm=(0.0, 2.5, 5.0, 10.0),
                  height_range=(0.25, 0.75)) -> RadialDamage | None:
    """The share of the bonds broken by the peak, by 80 % post-peak and by the
    end, in bands of depth below the mantle (`RadialDamage`). The mantle is the
    largest distance from the axis of a sphere surface at bonding; a bond's
    depth is the mantle's radius less its contact point's distance from the
    axis at creation; the bands are ``depth_edges_mm`` and the last edge to the
    axis. Only the bonds whose contact points lie within ``height_range`` of
    the specimen's height (`height_fraction`'s scale) count, so that the end
    faces' layers, counted by `failure_zone`, stay out. None for a file without
    the bonds' points."""
    parts = run.get("particles") or {}
    points = parts.get("bond_x0_m")
    broken_bonds = run["breaks"].get("bond")
    if points is None or broken_bonds is None or parts.get("x0_m") is None:
        return None
    x0 = np.asarray(parts["x0_m"], float).reshape(-1, 3)
    radius = np.asarray(parts["radius_m"], float)
    mantle = specimen_mantle(x0, radius)
    bottom, top = specimen_ends(x0, radius)
    p = np.asarray(points, float).reshape(-1, 3)
    depth = mantle - np.hypot(p[:, 0], p[:, 1])
    rel = (p[:, 2] - bottom) / (top - bottom)
    keep = (rel >= height_range[0]) & (rel <= height_range[1])
    edges = np.append(np.asarray(depth_edges_mm, float) * 1e-3, mantle)
    band = np.clip(np.searchsorted(edges, depth, side="right") - 1, 0, len(edges) - 2)
    n = len(edges) - 1
    bonds = np.bincount(band[keep], minlength=n).astype(np.int64)
    peak_step, step_80 = time_bounds(run["step"], run["stress_mpa"])
    ids = np.asarray(broken_bonds, dtype=np.int64)
    cls = time_classes(np.asarray(run["breaks"]["step"]), peak_step, step_80)
    hit = keep[ids]
    broken = np.zeros((len(TIME_CLASSES), n), dtype=np.int64)
    np.add.at(broken, (cls[hit].astype(np.int64), band[ids[hit]]), 1)
    cum = np.cumsum(broken, axis=0)
    fraction = np.divide(cum, bonds[None, :], out=np.full(cum.shape, np.nan),
                         where=bonds[None, :] > 0)
    return RadialDamage(edges, bonds, broken, fraction)


def end_slip(x0: np.ndarray, x: np.ndarray, radius: np.ndarray) -> float:
    """The lateral slip [m] of a specimen's top against its bottom: |t_top -
    t_bottom|, the `layer_translation` of the particles whose centres at
    bonding lie in the upper and in the lower END_LAYER of its height (from
    the lowest to the highest sphere surface at bonding). NaN where a layer
    has fewer than three particles."""
    x0 = np.asarray(x0, float)
    rel = height_fraction(x0, radius)
    t_low = layer_translation(x0, x, rel < END_LAYER)
    t_high = layer_translation(x0, x, rel > 1.0 - END_LAYER)
    return float(np.linalg.norm(t_high - t_low))


def specimen_ends(x0: np.ndarray, radius: np.ndarray) -> tuple[float, float]:
    """(bottom, top) [m]: the lowest and the highest sphere surface at bonding,
    where the test puts its platens (`Packing.bounds_z`)."""
    z, r = np.asarray(x0, float)[:, 2], np.asarray(radius, float)
    return float(np.min(z - r)), float(np.max(z + r))


def specimen_mantle(x0: np.ndarray, radius: np.ndarray) -> float:
    """The mantle's radius at bonding [m]: the largest distance from the z axis
    of a sphere surface."""
    x0 = np.asarray(x0, float)
    return float(np.max(np.hypot(x0[:, 0], x0[:, 1]) + np.asarray(radius, float)))


def height_fraction(x0: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """(N,) each particle's centre height at bonding as a fraction of the
    specimen's height (`specimen_ends`)."""
    bottom, top = specimen_ends(x0, radius)
    return (np.asarray(x0, float)[:, 2] - bottom) / (top - bottom)


def layer_translation(x0: np.ndarray, x: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """(2,) [m] the lateral translation at the axis of the selected particles:
    their x-y displacements since bonding fitted by least squares with
    u_xy = t + B x0_xy (a translation and a linear map, which takes up their
    lateral expansion about the axis); NaN with fewer than three particles."""
    x0 = np.asarray(x0, float)
    n = int(np.count_nonzero(sel))
    if n < 3:
        return np.full(2, np.nan)
    u = np.asarray(x, float)[sel, :2] - x0[sel, :2]
    design = np.column_stack([np.ones(n), x0[sel, :2]])
    coef, *_ = np.linalg.lstsq(design, u, rcond=None)
    return coef[0]
