"""Particle layout of a validated scene: material lattice, wall layers, bodies, initial state.

Particles lie on a square lattice of spacing dx with the material region [0, nx dx] x [0, ny dx]
(nx = round(Lx/dx)); walls are `layers` rows of the same lattice outside each closed side,
the vertical walls owning the corners. With periodic left and right sides (walls.left.type =
walls.right.type = "periodic") x has the period nx dx and there are no side walls. Ids are 0..N-1:
material, then walls, then bodies.

Every rank builds the same layout (it is cheap and deterministic), but only the particles it
selects are built in full: the positions of all particles decide the strips (`select`), the
scene-wide facts the pipeline needs (counts, temperature range, largest conductivity and
viscosity) are reduced group by group, and only the selected rows get their initial fields. No
rank ever holds the whole scene at full size.
"""

import math
from dataclasses import dataclass

import numpy as np

from psph.particles import ALL_FIELDS, BODY, FLUID, SLIP_X, SLIP_Y, SYMMETRY_WALLS, WALL, Particles, dtype_of
from psph.sph.kernels import KERNELS, SUPPORT, lattice_number_density

# What the layout keeps of each selected particle; the rest of a particle follows from these.
INITIAL_FIELDS = ("id", "kind", "x", "y", "T", "rho0", "mu", "cp", "kappa")
PROPERTIES = ("rho0", "mu", "cp", "kappa")


@dataclass
class Geometry:
    """Where the particles go, known before any particle exists (a rank needs it for its grid)."""

    dx: float
    h: float
    layers: int
    nx: int  # lattice columns and rows of the material region
    ny: int
    n0: float  # lattice number density, mass = rho0 / n0
    periodic_x: bool = False  # x is periodic with period nx dx (no left and right walls)

    @property
    def extent(self) -> tuple:
        """(Lx, Ly) of the material region actually filled."""
        return (self.nx * self.dx, self.ny * self.dx)

    @property
    def box(self) -> tuple:
        """(x0, y0, x1, y1) including walls: the cell grid's box; along a periodic x, one period."""
        pad = self.layers * self.dx
        xpad = 0.0 if self.periodic_x else pad
        return (-xpad, -pad, self.nx * self.dx + xpad, self.ny * self.dx + pad)

    @property
    def bounds(self) -> tuple:
        """(x0, y0, x1, y1) a particle must stay in (leaving it is a blow-up): the box, open along a
        periodic x (a particle crossing the seam is wrapped, not lost)."""
        x0, y0, x1, y1 = self.box
        return (-math.inf, y0, math.inf, y1) if self.periodic_x else (x0, y0, x1, y1)


@dataclass
class Layout(Geometry):
    initial: Particles | None = None  # INITIAL_FIELDS of the selected particles, id order; None after release()
    # scene-wide facts over every particle, selected or not (the same on every rank)
    counts: dict = None  # kind -> number of particles
    T_range: tuple = (0.0, 0.0)  # (min, max) initial temperature
    fluid_kappa_max: float = 0.0
    mu_max: float = 0.0
    fluid_nu_max: float = 0.0  # largest mu / rho0 over the fluid
    fluid_rho0: tuple = ()  # the distinct rest densities of the fluid

    @property
    def n_total(self) -> int:
        return sum(self.counts.values())

    def count(self, kind) -> int:
        return self.counts.get(kind, 0)

    def materialise(self, out: Particles | None = None) -> Particles:
        """Full particles (every field) of the selected particles, in id order: the initial fields,
        m = rho0 / n0, U = cp T, n = n0, rho = rho0, the rest zero. Written into `out` (e.g. a
        view of the rank's particle store, so the start needs no second copy) if given."""
        if self.initial is None:
            raise RuntimeError("layout was released: build_layout(scene) again for the initial state")
        src = self.initial
        P = Particles.empty(len(src)) if out is None else out
        for f in ALL_FIELDS:
            if f in src.arrays:
                P[f][:] = src[f]
            elif out is not None:
                P[f][:] = 0
        P["m"][:] = P["rho0"] / self.n0
        P["rho"][:] = P["rho0"]
        P["n"][:] = self.n0
        P["U"][:] = P["cp"] * P["T"]
        return P

    def release(self):
        """Drop the initial fields; the geometry and the scene-wide facts stay."""
        self.initial = None


# wall types that put no particles on their side
NO_WALL_PARTICLES = ("open", "periodic")


def periodic_x(scene) -> bool:
    """Are the left and right sides periodic (the schema allows both or neither)?"""
    return scene["walls"]["left"]["type"] == "periodic"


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


def geometry(scene) -> Geometry:
    p = scene["particles"]
    dx = float(p["dx"])
    Lx, Ly = scene["domain"]["size"]
    kernel = KERNELS[p["kernel"]]
    return Geometry(
        dx,
        p["h_over_dx"] * dx,
        wall_layers(scene),
        max(1, int(round(Lx / dx))),
        max(1, int(round(Ly / dx))),
        lattice_number_density(kernel, p["h_over_dx"]) / dx**2,
        periodic_x(scene),
    )


@dataclass
class _Group:
    """Particles of one kind and origin: positions, and how their initial fields follow from them."""

    kind: int
    x: np.ndarray
    y: np.ndarray
    fields: object  # (x, y) -> (T, {property: values})


def _groups(scene, geo) -> list:
    dx, layers, nx, ny = geo.dx, geo.layers, geo.nx, geo.ny
    mat = scene["material"]
    T0 = float(scene["initial"]["T"])

    xs, ys = _lattice(0, nx, 0, ny, dx)
    keep = np.ones(xs.shape, bool)
    filled = np.ones(xs.shape, bool)  # no fluid in empty regions; the last region holding a point decides
    for region in scene["initial"].get("regions", []):
        filled[region_mask(region, xs, ys)] = not region.get("empty")
    bodies = []
    for body in scene.get("bodies", []):
        (cx, cy), R = body["center"], body["radius"]
        r = np.hypot(xs - cx, ys - cy)
        shell = keep & (r < R) & (r >= R - layers * dx)
        bodies.append((xs[shell], ys[shell], body))
        keep &= r >= R

    def material(x, y):
        # per-particle properties from regions (later regions win)
        props = {k: np.full(x.shape, float(mat[k])) for k in PROPERTIES}
        T = np.full(x.shape, T0)
        for region in scene["initial"].get("regions", []):
            mask = region_mask(region, x, y)
            T[mask] = region["T"]
            for k in props:
                if region.get(k) is not None:
                    props[k][mask] = region[k]
        return T, props

    groups = [_Group(FLUID, xs[keep & filled], ys[keep & filled], material)]

    walls = scene["walls"]
    sides = {  # lattice index ranges (i0, i1, j0, j1) of each wall's layers
        "left": (-layers, 0, -layers, ny + layers),
        "right": (nx, nx + layers, -layers, ny + layers),
        "bottom": (0, nx, -layers, 0),
        "top": (0, nx, ny, ny + layers),
    }
    for side, (i0, i1, j0, j1) in sides.items():
        spec = walls[side]
        if spec["type"] in NO_WALL_PARTICLES:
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
        kind = WALL if spec["type"] != "symmetry" else SLIP_X if side in ("left", "right") else SLIP_Y
        groups.append(_Group(kind, wx, wy, _uniform(mat, spec["T"] if fixed else T0, kappa)))
    for bx, by, body in bodies:
        groups.append(_Group(BODY, bx, by, _uniform(mat, float(body["T"]), _boundary_kappa(body.get("kappa")))))
    return groups


def build_layout(scene, select=None) -> Layout:
    """The scene's layout. select(x, y) -> ascending indices of the particles to build in full
    (x, y: the positions of every particle in id order); default all."""
    geo = geometry(scene)
    groups = _groups(scene, geo)
    counts = {k: 0 for k in (FLUID, WALL, BODY)}
    T_lo, T_hi, kappa_fluid, mu_max, nu_fluid, rho0_fluid = math.inf, -math.inf, 0.0, 0.0, 0.0, set()
    for g in groups:  # the scene-wide facts, one group at a time
        if len(g.x) == 0:
            continue
        counts[WALL if g.kind in SYMMETRY_WALLS else g.kind] += len(g.x)
        T, props = g.fields(g.x, g.y)
        T_lo, T_hi = min(T_lo, float(T.min())), max(T_hi, float(T.max()))
        mu_max = max(mu_max, float(props["mu"].max()))
        if g.kind == FLUID:
            kappa_fluid = float(props["kappa"].max())
            nu_fluid = float((props["mu"] / props["rho0"]).max())
            rho0_fluid.update(float(r) for r in np.unique(props["rho0"]))
        del T, props
    total = sum(counts.values())
    if select is None:
        rows = np.arange(total)
    else:
        rows = np.asarray(select(np.concatenate([g.x for g in groups]), np.concatenate([g.y for g in groups])))
    initial = {f: np.empty(len(rows), dtype_of(f)) for f in INITIAL_FIELDS}
    initial["id"][:] = rows
    start = 0
    for g in groups:
        k0, k1 = np.searchsorted(rows, [start, start + len(g.x)])
        mine = rows[k0:k1] - start
        x, y = g.x[mine], g.y[mine]
        T, props = g.fields(x, y)
        sl = slice(k0, k1)
        initial["kind"][sl] = g.kind
        initial["x"][sl], initial["y"][sl], initial["T"][sl] = x, y, T
        for k, v in props.items():
            initial[k][sl] = v
        start += len(g.x)
    if total == 0:
        T_lo = T_hi = 0.0
    return Layout(
        geo.dx,
        geo.h,
        geo.layers,
        geo.nx,
        geo.ny,
        geo.n0,
        geo.periodic_x,
        Particles(initial),
        counts,
        (T_lo, T_hi),
        kappa_fluid,
        mu_max,
        nu_fluid,
        tuple(sorted(rho0_fluid)),
    )


def _boundary_kappa(kappa):
    """A fixed-temperature boundary without a conductivity is a perfect reservoir (kappa = inf)."""
    return float(kappa) if kappa is not None else math.inf


def _uniform(mat, T, kappa):
    """Initial fields of a wall or body: temperature T, the material's rho0, mu, cp, conductivity kappa."""

    def fields(x, y):
        props = {k: np.full(x.shape, float(mat[k])) for k in ("rho0", "mu", "cp")}
        props["kappa"] = np.full(x.shape, kappa)
        return np.full(x.shape, float(T)), props

    return fields
