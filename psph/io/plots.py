"""PNG pictures of snapshots: fluid coloured by a field, walls and bodies in grey.

Uses matplotlib's object API with the Agg canvas only (no pyplot, no window), so it is safe
on clusters and inside tests.  Particles are drawn as squares one particle spacing wide, so
a field looks continuous at any particle count. A 3D run is drawn as a plane slice one particle
spacing thick (`slice`, e.g. "z=0.5": the lattice plane nearest to half the material's depth).
"""

from __future__ import annotations

import math
import os
import tomllib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize, to_rgba
from matplotlib.figure import Figure

from psph.io.snapshots import read_snapshot
from psph.particles import FLUID

# field name -> (colour-bar label, colour map)
FIELD_STYLE = {
    "T": ("T [°C]", "inferno"),
    "speed": ("speed |v| [m/s]", "viridis"),
    "p": ("p [Pa]", "coolwarm"),
    "rho": ("rho [kg/m³]", "cividis"),
}
WALL_GREY = "0.72"
BODY_GREY = "0.45"
DPI = 100


DEFAULT_SLICE = "z=0.5"
AXES = ("x", "y", "z")


def parse_slice(text: str) -> tuple[str, float]:
    """'z=0.5' -> ("z", 0.5): the axis normal to the plane and the plane's place as a fraction of the
    material region's extent along it."""
    from psph.errors import InputError

    axis, _, value = str(text).partition("=")
    try:
        fraction = float(value)
    except ValueError:
        fraction = math.nan
    if axis.strip() not in AXES or not 0.0 <= fraction <= 1.0:
        raise InputError(
            f"--slice: {text!r} is not AXIS=FRACTION with AXIS x, y or z and 0 <= FRACTION <= 1 (e.g. z=0.5)"
        )
    return axis.strip(), fraction


def _sliced(fields, slice_spec, spacing):
    """A 3D snapshot's particles in one lattice plane, with the two in-plane coordinates as x and y
    (and the plane as the title's text); a 2D snapshot as it is."""
    if "z" not in fields:
        return fields, ""
    axis, fraction = parse_slice(slice_spec or DEFAULT_SLICE)
    c = np.asarray(fields[axis])
    fluid = np.asarray(fields.get("kind", np.zeros(len(c)))) == FLUID
    depth = float(c[fluid].max() + 0.5 * spacing) if np.any(fluid) else 0.0  # the material's extent
    plane = (min(int(fraction * depth / spacing), max(int(round(depth / spacing)) - 1, 0)) + 0.5) * spacing
    keep = np.abs(c - plane) < 0.5 * spacing
    u, v = (a for a in AXES if a != axis)
    out = {k: np.asarray(val)[keep] for k, val in fields.items()}
    out["x"], out["y"] = np.asarray(fields[u])[keep], np.asarray(fields[v])[keep]
    out["plane_axes"] = (u, v)
    return out, f"{axis} = {plane:.4g} m"


def _field_values(fields, field: str, path) -> np.ndarray:
    if field == "speed":
        if "vz" in fields:
            return np.sqrt(fields["vx"] ** 2 + fields["vy"] ** 2 + fields["vz"] ** 2)
        return np.hypot(fields["vx"], fields["vy"])
    if field not in fields:
        from psph.errors import InputError

        choices = sorted(set(FIELD_STYLE) | set(fields))
        raise InputError(f"{path}: no field {field!r} to plot; choose one of {', '.join(choices)}")
    return np.asarray(fields[field], dtype=np.float64)


def _scene_info(attrs, fields, path) -> tuple[str, float]:
    """Scene name and particle spacing; spacing from the scene, else estimated from the data."""
    name = os.path.basename(os.path.dirname(os.path.abspath(path))) or os.path.basename(path)
    spacing = None
    try:
        scene = tomllib.loads(str(attrs.get("scene", "")))
        name = str(scene.get("name", name))
        spacing = float(scene["particles"]["dx"])
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError):
        pass
    if not spacing or spacing <= 0:
        x, y = fields["x"], fields["y"]
        area = max(np.ptp(x), 1e-300) * max(np.ptp(y), 1e-300) if len(x) > 1 else 1.0
        spacing = math.sqrt(area / max(len(x), 1))
    return name, spacing


def _load(path, field, index, slice_spec=None):
    fields, attrs = read_snapshot(path, index)
    name, spacing = _scene_info(attrs, fields, path)
    fields, plane = _sliced(fields, slice_spec, spacing)
    if plane:
        name = f"{name}, {plane}"
    values = _field_values(fields, field, path)
    kind = np.asarray(fields.get("kind", np.zeros(len(values), dtype=np.int32)))
    return fields, attrs, values, kind, name, spacing


def _draw(ax, fields, values, kind, spacing, norm, cmap):
    """Scatter the particles on ``ax``; returns the collections (sizes are set later)."""
    x, y = fields["x"], fields["y"]
    collections = []
    for k, colour in ((1, WALL_GREY), (2, BODY_GREY)):
        mask = kind == k
        if np.any(mask):
            # one colour per point: a single-colour collection is stamped at whole-pixel
            # offsets (renderer.draw_markers), which leaves seams between the squares
            colours = np.tile(to_rgba(colour), (int(mask.sum()), 1))
            collections.append(ax.scatter(x[mask], y[mask], s=1, marker="s", c=colours, linewidths=0))
    fluid = kind == FLUID
    mappable = ax.scatter(x[fluid], y[fluid], s=1, marker="s", c=values[fluid], cmap=cmap, norm=norm, linewidths=0)
    collections.append(mappable)
    pad = spacing
    if len(x):
        ax.set_xlim(x.min() - pad, x.max() + pad)
        ax.set_ylim(y.min() - pad, y.max() + pad)
    ax.set_aspect("equal", adjustable="box")
    u, v = fields.get("plane_axes", ("x", "y"))
    ax.set_xlabel(f"{u} [m]")
    ax.set_ylabel(f"{v} [m]")
    return mappable, collections


def _fit_marker_sizes(fig, panels) -> None:
    """Once the layout is final, make every square marker one particle spacing wide."""
    fig.canvas.draw()
    for ax, spacing, collections in panels:
        box = ax.get_window_extent()
        x0, x1 = ax.get_xlim()
        pixels_per_metre = box.width / (x1 - x0)
        side_points = spacing * pixels_per_metre * 72.0 / fig.dpi * 1.1  # overlap hides seams
        for collection in collections:
            collection.set_sizes([side_points**2])
            collection.set_snap(False)  # pixel-snapped squares leave white seams
            collection.set_antialiased(False)  # soft edges of touching squares show a mesh


def _norm(values_list, vmin, vmax) -> Normalize:
    data = [v for v in values_list if len(v)]
    lo = vmin if vmin is not None else (min(float(np.min(v)) for v in data) if data else 0.0)
    hi = vmax if vmax is not None else (max(float(np.max(v)) for v in data) if data else 1.0)
    if hi <= lo:  # a uniform field still needs a non-empty colour range
        lo, hi = lo - 0.5 * max(abs(lo), 1.0) * 1e-3, hi + 0.5 * max(abs(hi), 1.0) * 1e-3
    return Normalize(vmin=lo, vmax=hi)


def _aspect(fields, spacing) -> float:
    """Height/width of the plotted region, clamped so odd domains still get a usable figure."""
    x, y = fields["x"], fields["y"]
    if len(x) == 0:
        return 1.0
    width = np.ptp(x) + 2 * spacing
    height = np.ptp(y) + 2 * spacing
    return float(np.clip(height / width, 0.2, 3.0))


def _style(field):
    return FIELD_STYLE.get(field, (field, "viridis"))


def plot_snapshot(h5path, png_path, field="T", index=-1, title=None, vmin=None, vmax=None, slice_spec=None) -> str:
    """PNG of one step (last complete by default); returns png_path. slice_spec: the plane a 3D run
    is drawn in ("z=0.5" by default; see parse_slice)."""
    fields, attrs, values, kind, name, spacing = _load(h5path, field, index, slice_spec)
    label, cmap = _style(field)
    norm = _norm([values[kind == FLUID]], vmin, vmax)
    # figure shaped like the domain (about 6 in wide), so little of it is blank
    height = float(np.clip(4.6 * _aspect(fields, spacing) + 1.0, 2.4, 7.0))
    fig = Figure(figsize=(6, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    mappable, collections = _draw(ax, fields, values, kind, spacing, norm, cmap)
    # colour bar in an inset beside the axes: exactly as tall as the (equal-aspect) plot
    colour_axes = ax.inset_axes([1.03, 0.0, 0.035, 1.0])
    fig.colorbar(mappable, cax=colour_axes, label=label)
    ax.set_title(title if title is not None else f"{name}   t = {float(attrs['time']):.4g} s")
    _fit_marker_sizes(fig, [(ax, spacing, collections)])
    fig.savefig(os.fspath(png_path), dpi=DPI, bbox_inches="tight", pad_inches=0.08)
    return os.fspath(png_path)


def plot_grid(items, png_path, field="T", vmin=None, vmax=None, ncols=None) -> str:
    """Several snapshots side by side on one colour scale (parameter sweeps).

    items: list of (h5path, title) or (h5path, title, index); index defaults to -1.
    """
    items = list(items)
    if not items:
        raise ValueError("plot_grid needs at least one (h5path, title) item")
    loaded = []
    for item in items:
        path, panel_title = item[0], item[1]
        index = item[2] if len(item) > 2 else -1
        loaded.append((_load(path, field, index), panel_title))
    ncols = int(ncols) if ncols else min(len(items), 3)
    nrows = math.ceil(len(items) / ncols)
    label, cmap = _style(field)
    norm = _norm([v[kind == FLUID] for (_, _, v, kind, _, _), _ in loaded], vmin, vmax)

    first_fields, _, _, _, _, first_spacing = loaded[0][0]
    panel_height = 3.2 * _aspect(first_fields, first_spacing) + 0.75
    fig = Figure(figsize=(3.2 * ncols + 0.9, panel_height * nrows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    panels = []
    mappable = None
    for ax, ((fields, attrs, values, kind, _name, spacing), panel_title) in zip(axes.flat, loaded):
        mappable, collections = _draw(ax, fields, values, kind, spacing, norm, cmap)
        ax.set_title(f"{panel_title}   t = {float(attrs['time']):.3g} s", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(8)
        ax.yaxis.label.set_size(8)
        panels.append((ax, spacing, collections))
    for ax in list(axes.flat)[len(loaded) :]:
        ax.set_axis_off()
    fig.colorbar(mappable, ax=axes, label=label, shrink=0.9)
    _fit_marker_sizes(fig, panels)
    fig.savefig(os.fspath(png_path), dpi=DPI, bbox_inches="tight", pad_inches=0.08)
    return os.fspath(png_path)
