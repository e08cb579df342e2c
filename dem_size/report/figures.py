"""The report's figures. Each function returns its Figure (drawn on an Agg canvas,
never a window), so that tests can count what is in it; `save` writes a PNG.

Styles are the same in every figure: colour by aspect ratio (or by end friction
where aspect ratio is on the x axis), line style by end friction, marker by
diameter.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from . import cracks
from .table import REFERENCE_ASPECT_RATIO, friction_order

LINESTYLES = ("-", "--", ":", "-.")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
MODE_COLOURS = {1: ("tension", "tab:blue"), 2: ("shear", "tab:red")}
TIME_COLOURS = ("0.72", "tab:orange", "tab:purple")  # by cracks.TIME_CLASSES
STRAIN_LABEL = "axial strain [‰]"   # strain is plotted in per mille (1e-3)
STRESS_LABEL = "axial stress [MPa]"
MEAN_POINTS = 200


def new_figure(width: float = 6.4, height: float = 4.4, ncols: int = 1):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols)
    return fig, axes


def save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    fig.savefig(path, dpi=dpi)
    return Path(path)


def friction_text(label: str) -> str:
    return "fixed ends" if label == "fixed" else f"μ = {label}"


class Styles:
    """Colours, line styles and markers of the values of a group table."""

    def __init__(self, groups: pd.DataFrame):
        self.ratios = sorted(groups["aspect_ratio"].dropna().unique())
        self.frictions = sorted(groups["end_friction"].unique(), key=friction_order)
        self.diameters = sorted(groups["diameter_mm"].dropna().unique())
        cycle = [f"C{i}" for i in range(10)]
        self.ratio_colour = {a: cycle[i % 10] for i, a in enumerate(self.ratios)}
        self.friction_colour = {f: cycle[i % 10] for i, f in enumerate(self.frictions)}
        self.linestyle = {f: LINESTYLES[i % 4] for i, f in enumerate(self.frictions)}
        self.marker = {d: MARKERS[i % len(MARKERS)] for i, d in enumerate(self.diameters)}
        self.friction_marker = {f: MARKERS[i % len(MARKERS)] for i, f in enumerate(self.frictions)}

    def ratio_handles(self, ratios=None):
        return [Line2D([], [], color=self.ratio_colour[a], label=f"H/D = {a:g}")
                for a in (self.ratios if ratios is None else ratios)]

    def friction_handles(self, frictions=None, coloured=False, marked=False):
        return [Line2D([], [], color=self.friction_colour[f] if coloured else "0.3",
                       linestyle=self.linestyle[f], label=friction_text(f),
                       marker=self.friction_marker[f] if marked else None)
                for f in (self.frictions if frictions is None else frictions)]

    def diameter_handles(self, diameters=None):
        return [Line2D([], [], color="0.3", marker=self.marker[d], linestyle="none",
                       label=f"D = {d:g} mm")
                for d in (self.diameters if diameters is None else diameters)]


def mean_curve(curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """The mean stress of replicate curves on a common strain grid, from 0 to the
    smallest final strain (where every replicate has a value)."""
    end = min(float(e[-1]) for e, _ in curves)
    grid = np.linspace(0.0, end, MEAN_POINTS)
    return grid, np.mean([np.interp(grid, e, s) for e, s in curves], axis=0)


def stress_strain_figure(rows: pd.DataFrame, curves: dict, diameter: float,
                         styles: Styles) -> Figure:
    """Stress-strain curves of the done runs of one diameter: colour by aspect
    ratio, line style by end friction, each replicate thin and the mean of a
    group bold (a group of one run is drawn bold only). ``curves`` maps run_id
    to (strain, stress_mpa)."""
    fig, ax = new_figure()
    done = rows[(rows["status"] == "done") & np.isclose(rows["diameter_mm"], diameter)]
    ratios, frictions = set(), set()
    for (a, f), g in done.groupby(["aspect_ratio", "end_friction"], sort=False):
        members = [curves[r] for r in g["run_id"] if r in curves]
        if not members:
            continue
        ratios.add(a)
        frictions.add(f)
        style = dict(color=styles.ratio_colour[a], linestyle=styles.linestyle[f])
        if len(members) > 1:
            for e, s in members:
                ax.plot(1e3 * e, s, linewidth=0.7, alpha=0.6, **style)
        e, s = mean_curve(members) if len(members) > 1 else members[0]
        ax.plot(1e3 * e, s, linewidth=2.2, **style)
    ax.set_xlabel(STRAIN_LABEL)
    ax.set_ylabel(STRESS_LABEL)
    ax.set_title(f"Stress-strain curves, D = {diameter:g} mm")
    handles = (styles.ratio_handles(sorted(ratios))
               + styles.friction_handles(sorted(frictions, key=friction_order))
               + [Line2D([], [], color="0.3", linewidth=0.7, label="replicate"),
                  Line2D([], [], color="0.3", linewidth=2.2, label="mean")])
    ax.legend(handles=handles, fontsize="small")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    return fig


def _errorbar_series(ax, groups: pd.DataFrame, x: str, y: str, series: tuple[str, str],
                     style, scale: float = 1.0) -> None:
    """One error-bar line per value pair of the two ``series`` columns, through
    the groups with a finite mean, in order of ``x``."""
    have = groups[np.isfinite(groups[f"{y}_mean"])]
    prep = (have["preparation"].fillna("cast") if "preparation" in have
            else pd.Series("cast", index=have.index))
    for key, g in have.assign(_prep=prep).groupby([*series, "_prep"], sort=False):
        g = g.sort_values(x)
        err = np.nan_to_num(g[f"{y}_std"].to_numpy(float)) * scale
        kwargs = style(*key[:-1])
        if key[-1] != "cast":  # another preparation (cored): its own line, hollow markers
            kwargs.update(markerfacecolor="white", alpha=0.8)
        ax.errorbar(g[x].to_numpy(float), g[f"{y}_mean"].to_numpy(float) * scale, yerr=err,
                    capsize=3, **kwargs)


def preparation_handles(groups: pd.DataFrame) -> list:
    """Legend entries for the preparations of a table that has more than one
    (cast: filled markers, any other: hollow), else none."""
    if "preparation" not in groups:
        return []
    preps = list(dict.fromkeys(groups["preparation"].fillna("cast")))
    if len(preps) < 2:
        return []
    return [Line2D([], [], color="0.3", marker="o", linestyle="none", label=p,
                   markerfacecolor="0.3" if p == "cast" else "white") for p in preps]


def _by_ratio(groups, ax, y, styles, scale=1.0):
    """Against aspect ratio: colour and line style by friction, marker by diameter."""
    _errorbar_series(ax, groups, "aspect_ratio", y, ("end_friction", "diameter_mm"),
                     lambda f, d: dict(color=styles.friction_colour[f],
                                       linestyle=styles.linestyle[f], marker=styles.marker[d]),
                     scale)
    ax.set_xlabel("aspect ratio H/D [-]")
    ax.legend(handles=styles.friction_handles(coloured=True) + styles.diameter_handles()
              + preparation_handles(groups), fontsize="small")


def _by_diameter(groups, ax, y, styles, scale=1.0):
    """Against diameter: colour by aspect ratio, line style and marker by friction."""
    _errorbar_series(ax, groups, "diameter_mm", y, ("aspect_ratio", "end_friction"),
                     lambda a, f: dict(color=styles.ratio_colour[a],
                                       linestyle=styles.linestyle[f],
                                       marker=styles.friction_marker[f]),
                     scale)
    ax.set_xlabel("diameter D [mm]")
    ax.legend(handles=styles.ratio_handles() + styles.friction_handles(marked=True)
              + preparation_handles(groups), fontsize="small")


def peak_vs_aspect_figure(groups: pd.DataFrame, styles: Styles) -> Figure:
    """Mean peak stress against aspect ratio, one line per end friction and
    diameter (marker by diameter), error bars one standard deviation."""
    fig, ax = new_figure()
    _by_ratio(groups, ax, "peak_stress_mpa", styles)
    ax.set_ylabel("peak stress [MPa]")
    ax.set_title("Peak stress against aspect ratio")
    return fig


def peak_vs_diameter_figure(groups: pd.DataFrame, styles: Styles, fits=()) -> Figure:
    """Mean peak stress against diameter (the size effect), one line per aspect
    ratio (and end friction, by line style and marker), error bars one standard
    deviation; with each meaningful `analyses.SizeLawFit` of ``fits`` drawn
    thin and black over the diameters it was fitted on (line style of its
    friction)."""
    fig, ax = new_figure()
    _by_diameter(groups, ax, "peak_stress_mpa", styles)
    drawn = []
    for fit in fits:
        if not fit.meaningful or fit.end_friction not in styles.linestyle:
            continue
        d = np.linspace(min(fit.diameters_mm), max(fit.diameters_mm), 100)
        colour = "0.1"  # black: the law, apart from the H/D 2 data it runs through
        ax.plot(d, fit.stress_mpa(d), color=colour, linewidth=1.0, alpha=0.8,
                linestyle=styles.linestyle[fit.end_friction])
        drawn.append(Line2D([], [], color=colour, linewidth=1.0,
                            linestyle=styles.linestyle[fit.end_friction],
                            label=f"Bažant fit, {friction_text(fit.end_friction)}"))
    if drawn:
        ax.legend(handles=styles.ratio_handles() + styles.friction_handles(marked=True)
                  + preparation_handles(groups) + drawn, fontsize="small")
    ax.set_ylabel("peak stress [MPa]")
    ax.set_title("Peak stress against diameter (size effect)")
    return fig


def peak_strain_figure(groups: pd.DataFrame, styles: Styles) -> Figure:
    """Mean strain at the peak against aspect ratio (left) and diameter (right)."""
    fig, (left, right) = new_figure(11.0, 4.4, ncols=2)
    _by_ratio(groups, left, "peak_strain", styles, scale=1e3)
    _by_diameter(groups, right, "peak_strain", styles, scale=1e3)
    for ax in (left, right):
        ax.set_ylabel("strain at peak stress [‰]")
    fig.suptitle("Strain at the peak")
    return fig


def post_peak_figure(groups: pd.DataFrame, styles: Styles) -> Figure:
    """Mean post-peak slope (the secant from the peak down to half of it) against
    aspect ratio (left) and diameter (right): the flatter, the more ductile."""
    fig, (left, right) = new_figure(11.0, 4.4, ncols=2)
    _by_ratio(groups, left, "post_peak_slope_gpa", styles)
    _by_diameter(groups, right, "post_peak_slope_gpa", styles)
    for ax in (left, right):
        ax.set_ylabel("post-peak slope, peak to 50 % [GPa]")
    fig.suptitle("Softening: the post-peak slope (closer to 0: more ductile)")
    return fig


def normalised_strength_figure(groups: pd.DataFrame, styles: Styles) -> Figure:
    """Mean peak stress over that of the aspect-ratio-2 group of the same
    diameter and friction, against aspect ratio: the correction factors."""
    fig, ax = new_figure()
    have = groups[np.isfinite(groups["strength_ratio_to_ar2"])]
    for (f, d), g in have.groupby(["end_friction", "diameter_mm"], sort=False):
        g = g.sort_values("aspect_ratio")
        ax.plot(g["aspect_ratio"], g["strength_ratio_to_ar2"], color=styles.friction_colour[f],
                linestyle=styles.linestyle[f], marker=styles.marker[d])
    ax.axhline(1.0, color="0.6", linewidth=0.8, zorder=0)
    ax.axvline(REFERENCE_ASPECT_RATIO, color="0.6", linewidth=0.8, zorder=0)
    ax.set_xlabel("aspect ratio H/D [-]")
    ax.set_ylabel("peak stress / peak stress at H/D = 2 [-]")
    ax.set_title("Strength relative to the H/D = 2 cylinder")
    frictions = sorted(have["end_friction"].unique(), key=friction_order)
    ax.legend(handles=styles.friction_handles(frictions, coloured=True)
              + styles.diameter_handles(sorted(have["diameter_mm"].unique())), fontsize="small")
    return fig


def post_peak_displacement_figure(rows: pd.DataFrame, curves: dict, heights: dict,
                                  diameter: float, styles: Styles) -> Figure:
    """Stress against the platen displacement beyond the peak
    (`analyses.post_peak_displacement`, in mm) of the done runs of one diameter,
    one panel per end friction, colour by aspect ratio: each replicate thin and
    the mean of a group on a common displacement grid bold (a group of one run
    bold only). ``curves`` maps run_id to (strain, stress_mpa), ``heights`` to
    the specimen height [m] its strain is over."""
    from .analyses import post_peak_displacement

    done = rows[(rows["status"] == "done") & np.isclose(rows["diameter_mm"], diameter)]
    frictions = sorted(set(done["end_friction"]), key=friction_order)
    fig, axes = new_figure(max(4.8 * len(frictions), 6.4), 4.4, ncols=max(len(frictions), 1))
    axes = np.atleast_1d(axes)
    for ax, mu in zip(axes, frictions):
        ratios = []
        of_mu = done[done["end_friction"] == mu]
        for a, g in sorted(of_mu.groupby("aspect_ratio"), key=lambda item: item[0]):
            members = [post_peak_displacement(*curves[r], heights[r]) for r in g["run_id"]
                       if r in curves and r in heights]
            if not members:
                continue
            ratios.append(a)
            members = [(1e3 * u, s) for u, s in members]
            if len(members) > 1:
                for u, s in members:
                    ax.plot(u, s, linewidth=0.7, alpha=0.6, color=styles.ratio_colour[a])
                end = min(float(u[-1]) for u, _ in members)
                u = np.linspace(0.0, end, MEAN_POINTS)
                s = np.mean([np.interp(u, x, y) for x, y in members], axis=0)
            else:
                u, s = members[0]
            ax.plot(u, s, linewidth=2.2, color=styles.ratio_colour[a])
        ax.set_xlabel("platen displacement beyond the peak [mm]")
        ax.set_ylabel(STRESS_LABEL)
        ax.set_title(f"D = {diameter:g} mm, {friction_text(mu)}")
        ax.legend(handles=styles.ratio_handles(ratios)
                  + [Line2D([], [], color="0.3", linewidth=0.7, label="replicate"),
                     Line2D([], [], color="0.3", linewidth=2.2, label="mean")],
                  fontsize="small")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
    fig.suptitle("Post-peak stress against post-peak displacement")
    return fig


def specimen_outline(run: dict) -> tuple[float, float, float, float]:
    """(x_min, x_max, z_min, z_max) [m] of the specimen in side view: the extent
    of the particles at bond creation, or the nominal cylinder on the z axis
    (ends at 0 and H, as packings are made) for a file without particles."""
    p = run.get("particles") or {}
    if len(p.get("x0_m", ())):
        x, r = p["x0_m"], p["radius_m"]
        return (float((x[:, 0] - r).min()), float((x[:, 0] + r).max()),
                float((x[:, 2] - r).min()), float((x[:, 2] + r).max()))
    d, h = 1e-3 * run["attrs"]["diameter_mm"], 1e-3 * run["attrs"]["height_mm"]
    return -d / 2, d / 2, 0.0, h


def crack_pattern_figure(run: dict, title: str = "") -> Figure:
    """The broken bonds of a run in side view (x-z, every break projected onto
    the plane through the axis), at their contact points, coloured by failure
    mode, inside the specimen outline. One point collection per mode."""
    fig, ax = _side_view_axes(specimen_outline(run), title or "Broken bonds, side view")
    pos, mode = run["breaks"]["position_m"].reshape(-1, 3), run["breaks"]["mode"]
    for code, (name, colour) in MODE_COLOURS.items():
        sel = mode == code
        if sel.any():
            ax.scatter(1e3 * pos[sel, 0], 1e3 * pos[sel, 2], s=6, color=colour, alpha=0.7,
                       linewidths=0, label=f"{name} ({int(sel.sum())})")
    if not len(mode):
        ax.text(0.5, 0.5, "no broken bonds", transform=ax.transAxes, ha="center")
    ax.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    return fig


def _side_view_axes(outline, title: str, extra_width: float = 0.0):
    """A figure sized to the specimen's side view (``extra_width`` inches more
    for a colour bar), its outline drawn."""
    x0, x1, z0, z1 = outline
    width = 4.0 * (x1 - x0) / (z1 - z0)
    fig, ax = new_figure(min(max(width + 1.8, 4.0), 9.0) + extra_width, 5.6)
    ax.add_patch(Rectangle((1e3 * x0, 1e3 * z0), 1e3 * (x1 - x0), 1e3 * (z1 - z0),
                           fill=False, edgecolor="0.2", linewidth=1.2, label="specimen"))
    pad = 0.05 * (z1 - z0)
    ax.set_xlim(1e3 * (x0 - pad), 1e3 * (x1 + pad))
    ax.set_ylim(1e3 * (z0 - pad), 1e3 * (z1 + pad))
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z (axis) [mm]")
    ax.set_title(title)
    return fig, ax


def crack_slice_figure(run: dict, title: str = "") -> Figure | None:
    """The breaks within one r_max of the plane y = 0 (`cracks.crack_slice`),
    drawn in that plane at their contact points, coloured by when they broke:
    one point collection per time class, later classes on top. None when the
    run's r_max is not known."""
    cut = cracks.crack_slice(run)
    if cut is None:
        return None
    fig, ax = _side_view_axes(specimen_outline(run), title or "Broken bonds, slice y = 0")
    for k, (name, colour) in enumerate(zip(cracks.TIME_CLASSES, TIME_COLOURS)):
        sel = cut.time_class == k
        if sel.any():
            ax.scatter(1e3 * cut.x_m[sel], 1e3 * cut.z_m[sel], s=10 if k else 4, color=colour,
                       alpha=0.8, linewidths=0, label=f"{name} ({int(sel.sum())})")
    if not len(cut.x_m):
        ax.text(0.5, 0.5, "no broken bonds in the slice", transform=ax.transAxes,
                ha="center")
    ax.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1,
              title=f"|y| <= r_max = {1e3 * cut.half_width_m:.2g} mm: {len(cut.x_m)} of "
                    f"{cut.n_breaks} breaks", title_fontsize="small")
    return fig


def damage_map_figure(run: dict, title: str = "") -> Figure | None:
    """The fraction of the bonds broken in each cell of the slab |y| <= r_max
    (`cracks.damage_map`), on a scale from the smallest to the largest cell's
    fraction (pervasive damage would leave a 0-1 scale one dark shade); cells
    without bonds blank. None for a file without the bonds' points."""
    outline = specimen_outline(run)
    damage = cracks.damage_map(run, outline)
    if damage is None:
        return None
    fig, ax = _side_view_axes(outline, title or "Damage map, slab |y| <= r_max", 1.4)
    have = damage.fraction[np.isfinite(damage.fraction)]
    low, top = (float(have.min()), float(have.max())) if len(have) else (0.0, 1.0)
    mesh = ax.pcolormesh(1e3 * damage.x_edges_m, 1e3 * damage.z_edges_m, damage.fraction.T,
                         cmap="magma_r", vmin=low, vmax=max(top, low + 1e-3))
    ax.patches[0].set_zorder(3)  # the outline over the cells
    fig.colorbar(mesh, ax=ax, label="fraction of the cell's bonds broken [-]", shrink=0.8)
    dx, dz = np.diff(damage.x_edges_m)[0], np.diff(damage.z_edges_m)[0]
    ax.set_xlabel(f"x [mm]\ncells {1e3 * dx:.3g} x {1e3 * dz:.3g} mm, slab |y| <= "
                  f"{1e3 * damage.half_width_m:.3g} mm:\n{int(damage.broken.sum())} of "
                  f"{int(damage.bonds.sum())} bonds broken", fontsize="small")
    return fig


def volumetric_figure(rows: pd.DataFrame, volumetric: dict, diameter: float,
                      styles: Styles) -> Figure:
    """Axial stress against volumetric strain of the done runs of one diameter
    that recorded it, one line per run (colour by aspect ratio, line style by
    end friction), a dot at each run's onset of dilation (its largest
    volumetric strain, `measure.dilation_onset`); the strain axis spans the
    curves up to their peaks. ``volumetric`` maps run_id to
    (volumetric_strain, stress_mpa)."""
    from ..experiment.measure import dilation_onset

    fig, ax = new_figure()
    done = rows[(rows["status"] == "done") & np.isclose(rows["diameter_mm"], diameter)]
    ratios, frictions = set(), set()
    span = [0.0, 0.0]  # the volumetric strains up to the peaks [‰]
    for rid, a, f in zip(done["run_id"], done["aspect_ratio"], done["end_friction"]):
        if rid not in volumetric:
            continue
        ev, s = volumetric[rid]
        rise = 1e3 * ev[:int(np.argmax(s)) + 1]
        span = [min(span[0], float(rise.min())), max(span[1], float(rise.max()))]
        ratios.add(a)
        frictions.add(f)
        style = dict(color=styles.ratio_colour[a], linestyle=styles.linestyle[f])
        ax.plot(1e3 * ev, s, linewidth=1.2, **style)
        onset, at = dilation_onset(ev, s)
        if np.isfinite(onset):
            ax.plot([1e3 * at], [onset], marker="o", linestyle="none",
                    color=styles.ratio_colour[a])
    ax.axvline(0.0, color="0.6", linewidth=0.8, zorder=0)
    # up to the peaks: the softening branch dilates far more and runs off the left
    width = max(span[1] - span[0], 1e-6)
    ax.set_xlim(span[0] - 0.3 * width, span[1] + 0.3 * width)
    ax.set_xlabel("volumetric strain [‰] (compression positive)")
    ax.set_ylabel(STRESS_LABEL)
    ax.set_title(f"Volumetric strain, D = {diameter:g} mm")
    handles = (styles.ratio_handles(sorted(ratios))
               + styles.friction_handles(sorted(frictions, key=friction_order))
               + [Line2D([], [], color="0.3", marker="o", linestyle="none",
                         label="onset of dilation")])
    ax.legend(handles=handles, fontsize="small")
    ax.set_ylim(bottom=0)
    return fig


def confined_stress_strain_figure(rows: pd.DataFrame, curves: dict, key: tuple) -> Figure:
    """Axial stress against axial strain (from the confined state) of one
    group's runs at every confinement: colour by the confinement, each
    replicate thin and the mean bold. ``key`` is (diameter, aspect ratio,
    preparation, end friction)."""
    fig, ax = new_figure()
    d, a, prep, mu = key
    done = rows[(rows["status"] == "done") & np.isclose(rows["diameter_mm"], d)
                & np.isclose(rows["aspect_ratio"], a) & (rows["preparation"] == prep)
                & (rows["end_friction"] == mu)]
    levels = sorted(done["confinement_mpa"].unique())
    cmap = matplotlib.colormaps["viridis"]
    for n, p in enumerate(levels):
        members = [curves[r] for r in done[done["confinement_mpa"] == p]["run_id"] if r in curves]
        if not members:
            continue
        colour = cmap(n / max(1, len(levels) - 1) * 0.85)
        for e, s in members:
            ax.plot(1e3 * e, s, linewidth=0.7, alpha=0.6, color=colour)
        e, s = mean_curve(members) if len(members) > 1 else members[0]
        ax.plot(1e3 * e, s, linewidth=2.2, color=colour, label=f"P = {p:g} MPa")
    ax.set_xlabel("axial strain from the confined state [1e-3]")
    ax.set_ylabel("axial stress sigma_1 [MPa]")
    ax.set_title(f"Confined compression, D = {d:g} mm, H/D {a:g}, {prep}, "
                 f"{friction_text(mu)}")
    ax.legend(fontsize="small")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    return fig


def richart_figure(rows: pd.DataFrame, fits: list) -> Figure:
    """Peak axial stress against the confining pressure: every replicate, and
    each group's fitted line f_cc = f_c + k P (`analyses.RichartFit`) with k."""
    fig, ax = new_figure()
    done = rows[rows["status"] == "done"]
    for n, fit in enumerate(fits):
        g = done[np.isclose(done["diameter_mm"], fit.diameter_mm)
                 & np.isclose(done["aspect_ratio"], fit.aspect_ratio)
                 & (done["preparation"] == fit.preparation)
                 & (done["end_friction"] == fit.end_friction)]
        colour = f"C{n % 10}"
        ax.plot(g["confinement_mpa"], g["peak_stress_mpa"], "o", color=colour, alpha=0.7)
        p = np.linspace(0.0, max(fit.confinements_mpa), 50)
        ax.plot(p, fit.stress_mpa(p), color=colour,
                label=f"D {fit.diameter_mm:g} mm, H/D {fit.aspect_ratio:g}, "
                      f"{friction_text(fit.end_friction)}: k = {fit.k:.2f}")
    ax.set_xlabel("confining pressure P [MPa]")
    ax.set_ylabel("peak axial stress f_cc [MPa]")
    ax.set_title("Confined strength: f_cc = f_c + k P (Richart)")
    ax.legend(fontsize="small")
    ax.set_xlim(left=0)
    return fig
