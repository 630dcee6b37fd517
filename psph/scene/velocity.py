"""Initial fluid velocity of a scene: initial.velocity (constant), plus initial.velocity_field, with
initial.regions[].velocity replacing both inside a region (later regions win).

Fields (never an evaluated expression), k = 2 pi / wavelength:
  taylor-green   vx = A sin(k x) cos(k y), vy = -A cos(k x) sin(k y): the Taylor-Green vortex, whose
                 amplitude decays as exp(-2 nu k^2 t) in a doubly periodic box of side wavelength
                 (default domain.size[0])
  shear-wave     vx = A sin(k y), vy = 0: decays as exp(-nu k^2 t) (default wavelength domain.size[1])
  file           the velocity of the nearest point of a file (psph.io.points: a CSV or the fluid of a
                 psph snapshot); nearest point, not an SPH or linear interpolation, so a field written
                 on the same lattice comes back exactly (ties go to the point listed first)
"""

import math

import numpy as np
from numba import njit


def velocity_field(scene, x, y):
    """(vx, vy) of fluid particles at (x, y): the constant initial.velocity plus the field."""
    ini = scene["initial"]
    spec = ini["velocity_field"]
    vx = np.full(x.shape, float(ini["velocity"][0]))
    vy = np.full(x.shape, float(ini["velocity"][1]))
    kind = spec["kind"]
    if kind in ("taylor-green", "shear-wave"):
        L = spec["wavelength"] or scene["domain"]["size"][0 if kind == "taylor-green" else 1]
        k, A = 2.0 * math.pi / L, spec["amplitude"]
        if kind == "taylor-green":
            vx += A * np.sin(k * x) * np.cos(k * y)
            vy -= A * np.cos(k * x) * np.sin(k * y)
        else:
            vx += A * np.sin(k * y)
    elif kind == "file":
        from psph.io.points import read_velocity_points

        px, py, pvx, pvy = read_velocity_points(spec["path"], spec["step"])
        nearest = nearest_points(px, py, x, y)
        vx += pvx[nearest]
        vy += pvy[nearest]
    return vx, vy


def nearest_points(px, py, qx, qy) -> np.ndarray:
    """Index of the nearest of the points (px, py) to each query (qx, qy), through a grid of bins
    holding about 2 points each (searched ring by ring until no nearer point can be outside)."""
    px, py, qx, qy = (np.ascontiguousarray(a, np.float64) for a in (px, py, qx, qy))
    x0, y0 = px.min(), py.min()
    span = max(px.max() - x0, py.max() - y0, 1e-300)
    nb = max(1, int(math.sqrt(len(px) / 2.0)))
    size = span / nb * (1.0 + 1e-12)
    bx = np.minimum(((px - x0) / size).astype(np.int64), nb - 1)
    by = np.minimum(((py - y0) / size).astype(np.int64), nb - 1)
    order = np.argsort(bx * nb + by, kind="stable")
    start = np.searchsorted((bx * nb + by)[order], np.arange(nb * nb + 1))
    out = np.empty(len(qx), np.int64)
    _nearest(px, py, order, start, nb, x0, y0, size, qx, qy, out)
    return out


@njit(cache=True)
def _nearest(px, py, order, start, nb, x0, y0, size, qx, qy, out):
    for q in range(qx.shape[0]):
        cx = min(max(int((qx[q] - x0) / size), 0), nb - 1)
        cy = min(max(int((qy[q] - y0) / size), 0), nb - 1)
        best, best_d2 = -1, np.inf
        for ring in range(nb + 1):
            for i in range(cx - ring, cx + ring + 1):
                if i < 0 or i >= nb:
                    continue
                for j in range(cy - ring, cy + ring + 1):
                    if j < 0 or j >= nb or (abs(i - cx) != ring and abs(j - cy) != ring):
                        continue
                    c = i * nb + j
                    for k in range(start[c], start[c + 1]):
                        p = order[k]
                        d2 = (px[p] - qx[q]) ** 2 + (py[p] - qy[q]) ** 2
                        if d2 < best_d2 or (d2 == best_d2 and p < best):
                            best, best_d2 = p, d2
            # every point outside the searched square is at least `ring * size` away
            if best >= 0 and best_d2 <= (ring * size) ** 2:
                break
        out[q] = best
