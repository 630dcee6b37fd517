"""Particle layout of a validated scene: material lattice, wall layers, bodies, initial state.

Every rank builds the same global layout (it is cheap and deterministic) and keeps its strip.
Particles lie on a square lattice of spacing dx with the material region [0, nx dx] x [0, ny dx]
(nx = round(Lx/dx)); walls are `layers` rows of the same lattice outside each closed side,
the vertical walls owning the corners. Ids are 0..N-1: material, then walls, then bodies.
"""
import math
from dataclasses import dataclass

import numpy as np

from psph.particles import BODY, FLUID, WALL, Particles
from psph.sph.kernels import KERNELS, SUPPORT, lattice_number_density


@dataclass
class Layout:
    particles: Particles
    dx: float
    h: float
    layers: int
    extent: tuple          # (Lx, Ly) of the material region actually filled
    box: tuple             # (x0, y0, x1, y1) including walls: leaving it is a blow-up
    n0: float              # lattice number density, mass = rho0 / n0

    def count(self, kind):
        return int(np.count_nonzero(self.particles["kind"] == kind))


def wall_layers(scene) -> int:
    p = scene["particles"]
    layers = int(scene["walls"].get("layers", 0) or 0)
    return layers if layers > 0 else int(math.ceil(SUPPORT * p["h_over_dx"] - 1e-9))


def region_mask(region, x, y):
    shape = region["shape"]
    if shape == "box":
        (ax, ay), (bx, by) = region["lower"], region["upper"]
        return (x >= ax) & (x <= bx) & (y >= ay) & (y <= by)
    if shape == "circle":
        cx, cy = region["center"]
        return (x - cx) ** 2 + (y - cy) ** 2 <= region["radius"] ** 2
    if shape == "half-plane":
        (px, py), (nx, ny) = region["point"], region["normal"]
        return (x - px) * nx + (y - py) * ny > 0.0
    if shape == "sinusoid":
        surface = region["a"] + region["b"] * np.sin(region["k"] * x + region.get("phase", 0.0))
        return y < surface if region.get("side", "below") == "below" else y > surface
    raise ValueError(f"unknown region shape {shape!r}")


def _lattice(i0, i1, j0, j1, dx):
    i, j = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
    return ((i.ravel() + 0.5) * dx, (j.ravel() + 0.5) * dx)


def build_layout(scene) -> Layout:
    p = scene["particles"]
    dx = float(p["dx"])
    h = p["h_over_dx"] * dx
    Lx, Ly = scene["domain"]["size"]
    nx, ny = max(1, int(round(Lx / dx))), max(1, int(round(Ly / dx)))
    layers = wall_layers(scene)
    mat = scene["material"]
    T0 = float(scene["initial"]["T"])

    xs, ys = _lattice(0, nx, 0, ny, dx)
    keep = np.ones(xs.shape, bool)
    bodies = []
    for body in scene.get("bodies", []):
        (cx, cy), R = body["center"], body["radius"]
        r = np.hypot(xs - cx, ys - cy)
        shell = keep & (r < R) & (r >= R - layers * dx)
        bodies.append((xs[shell], ys[shell], body))
        keep &= r >= R
    xs, ys = xs[keep], ys[keep]

    # material particles with per-particle properties from regions (later regions win)
    props = {k: np.full(xs.shape, float(mat[k])) for k in ("rho0", "mu", "cp", "kappa")}
    T = np.full(xs.shape, T0)
    for region in scene["initial"].get("regions", []):
        mask = region_mask(region, xs, ys)
        T[mask] = region["T"]
        for k in props:
            if region.get(k) is not None:
                props[k][mask] = region[k]
    groups = [(FLUID, xs, ys, T, props)]

    walls = scene["walls"]
    sides = {  # lattice index ranges (i0, i1, j0, j1) of each wall's layers
        "left": (-layers, 0, -layers, ny + layers),
        "right": (nx, nx + layers, -layers, ny + layers),
        "bottom": (0, nx, -layers, 0),
        "top": (0, nx, ny, ny + layers),
    }
    for side, (i0, i1, j0, j1) in sides.items():
        spec = walls[side]
        if spec["type"] == "open":
            continue
        wx, wy = _lattice(i0, i1, j0, j1, dx)
        if side in ("left", "right"):
            # corners only where the neighbouring horizontal wall exists
            ok = np.ones(wx.shape, bool)
            if walls["bottom"]["type"] == "open":
                ok &= wy > 0
            if walls["top"]["type"] == "open":
                ok &= wy < ny * dx
            wx, wy = wx[ok], wy[ok]
        fixed = spec["type"] == "fixed"
        kappa = _boundary_kappa(spec.get("kappa")) if fixed else 0.0
        groups.append((WALL, wx, wy, np.full(wx.shape, spec["T"] if fixed else T0),
                       _uniform_props(wx.shape, mat, kappa)))
    for bx, by, body in bodies:
        kappa = _boundary_kappa(body.get("kappa"))
        groups.append((BODY, bx, by, np.full(bx.shape, float(body["T"])), _uniform_props(bx.shape, mat, kappa)))

    kernel = KERNELS[p["kernel"]]
    n0 = lattice_number_density(kernel, p["h_over_dx"]) / dx**2
    total = sum(len(g[1]) for g in groups)
    P = Particles.empty(total)
    start = 0
    for kind, gx, gy, gT, gprops in groups:
        sl = slice(start, start + len(gx))
        P["kind"][sl] = kind
        P["x"][sl], P["y"][sl], P["T"][sl] = gx, gy, gT
        for k, v in gprops.items():
            P[k][sl] = v
        start = sl.stop
    P["id"][:] = np.arange(total)
    P["m"][:] = P["rho0"] / n0
    P["rho"][:] = P["rho0"]
    P["n"][:] = n0
    P["U"][:] = P["cp"] * P["T"]
    pad = layers * dx
    box = (-pad, -pad, nx * dx + pad, ny * dx + pad)
    return Layout(P, dx, h, layers, (nx * dx, ny * dx), box, n0)


def _boundary_kappa(kappa):
    """A fixed-temperature boundary without a conductivity is a perfect reservoir (kappa = inf)."""
    return float(kappa) if kappa is not None else math.inf


def _uniform_props(shape, mat, kappa):
    props = {k: np.full(shape, float(mat[k])) for k in ("rho0", "mu", "cp")}
    props["kappa"] = np.full(shape, kappa)
    return props
