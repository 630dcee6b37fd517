"""Thermal conditions of walls and bodies, heat sources, and the heat that crosses each boundary.

A boundary's particles take part in conduction, eq. (2), like material particles; what a boundary
type decides is their temperature (psph.physics.boundary_types):

  held (fixed)  T(t) of the scene: a number, a table or a sinusoid (held_temperature).
  the others    from the material next to them, in one gather over the boundary particles
                (wall_temperature), with the conduction weights w_j = k_wj r^2 F / ((r^2 + eta^2) n_w n_j)
                of the rates pass itself: the weighted mean T_bar of the neighbours, extrapolated
                back to the boundary particle along the surface with the neighbours' own tangential
                slope (a least-squares fit; this is what makes corners and curved surfaces right to
                second order) and across it with the normal gradient g = -q / kappa:
                    T_w = T_bar - slope t_bar - g (d_bar - d_w)
                (t_bar, d_bar: the neighbours' weighted mean tangential offset and distance from the
                surface, positive in the material; d_w < 0 the boundary particle's).
    adiabatic:  q = 0, T_w kept within the neighbours' range (no new extremum). The heat the material
                gets from a boundary particle is sum w_j (T_w - T_j) = (sum w_j)(T_w - T_bar); every
                mirror boundary's particles are shifted by one constant so that its sum over the whole
                boundary is zero (a correctly rounded global sum, the same bits on any number of ranks):
                no heat crosses, to round-off, and the material keeps its whole conduction stencil
                (the cut stencil of kappa = 0 walls was a first-order error: Nu 0.982 in the
                pure-conduction cavity).
    flux:       q given; a linear profile of slope g is extended into the boundary, so the stencil
                carries q across the surface.
    convective: q = h (T_inf - T_s) with T_s = T_e - g d_bar (T_e the tangentially extrapolated mean),
                solved together: T_s = (T_e + beta T_inf) / (1 + beta), beta = h d_bar / kappa_w.
The boundary's particles have the conductivity of the material they face (psph.scene.layout).

heat_crossing sums, per boundary, the same pair terms the rates pass gave the material
(conduction_pair is exactly antisymmetric), so stored heat change = heat in through the boundaries
+ heat generated, to round-off, when both are integrated with the kicks that integrate U.

Dimension: positions come as a tuple and surfaces as (code, normal..., point...); a plane and a
circle here, 3D needs the third component of the surface and distance (surface_distance).
"""

import numpy as np
from numba import njit

from psph.particles import FLUID
from psph.physics.boundary_types import CONVECTIVE, FLUX, MIRROR
from psph.physics.conduction import conduction_pair, pair_conductivity
from psph.physics.fields import Fields
from psph.sph.kernels import kernel_f
from psph.sph.pairs import pair_loop, pair_term

PLANE = 0  # surfaces as in psph.scene.layout: (PLANE, nx, ny, px, py), (CIRCLE, cx, cy, R, 0)


@pair_term
def boundary_of(pid, ranges):
    """Index of the boundary whose id range holds particle id `pid`, -1 for none."""
    for b in range(ranges.shape[0]):
        if ranges[b, 0] <= pid < ranges[b, 1]:
            return b
    return -1


@pair_term
def surface_distance(surface, x, y):
    """Signed distance of (x, y) from a surface, positive on the material's side."""
    if surface[0] == PLANE:
        return (x - surface[3]) * surface[1] + (y - surface[4]) * surface[2]
    dx = x - surface[1]
    dy = y - surface[2]
    return (dx * dx + dy * dy) ** 0.5 - surface[3]


# ------------------------------------------------------------------ boundary temperature gather
# data = (eta2, ranges, codes, parameters, surfaces, kind, ids, x, y, T, kappa, n, excess, weight)
@pair_term
def _derived(i, data):
    kind, ids, ranges, codes = data[5], data[6], data[1], data[2]
    if kind[i] == FLUID:
        return False
    b = boundary_of(ids[i], ranges)
    return b >= 0 and (codes[b] == MIRROR or codes[b] == FLUX or codes[b] == CONVECTIVE)


@pair_term
def _is_material(j, data):
    return data[5][j] == FLUID


@pair_term
def surface_tangent(surface, x, y):
    """The unit tangent (2D) of a surface at the point nearest (x, y)."""
    if surface[0] == PLANE:
        return -surface[2], surface[1]
    dx = x - surface[1]
    dy = y - surface[2]
    r = (dx * dx + dy * dy) ** 0.5
    if r == 0.0:
        return 1.0, 0.0
    return -dy / r, dx / r


@pair_term
def _load(i, data):
    eta2, ranges, codes, parameters, surfaces, kind, ids, x, y, T, kappa, n, excess, weight = data
    b = boundary_of(ids[i], ranges)
    tx, ty = surface_tangent(surfaces[b], x[i], y[i])
    return b, kappa[i], n[i], surface_distance(surfaces[b], x[i], y[i]), tx, ty


@pair_term
def _start(i, owned, kp, data):
    # sums of w, w T, w t, w t^2, w t T, w d (t: tangential offset of the neighbour), lowest and highest T
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e300, -1e300


@pair_term
def _gather(acc, li, j, d, r2, kp, data):
    kernel, h, sigma, support2, inv_h = kp
    eta2, ranges, codes, parameters, surfaces, kind, ids, x, y, T, kappa, n, excess, weight = data
    b, kappa_i, n_i, depth_i, tx, ty = li
    sw, swT, swt, swtt, swtT, swd, T_lo, T_hi = acc
    F = kernel_f(kernel, (r2**0.5) * inv_h, sigma, h)
    w = pair_conductivity(kappa_i, kappa[j]) * (r2 * F) / ((r2 + eta2) * (n_i * n[j]))
    t = -(d[0] * tx + d[1] * ty)  # d = r_i - r_j
    Tj = T[j]
    return (
        sw + w,
        swT + w * Tj,
        swt + w * t,
        swtt + w * t * t,
        swtT + w * t * Tj,
        swd + w * surface_distance(surfaces[b], x[j], y[j]),
        min(T_lo, Tj),
        max(T_hi, Tj),
    )


@pair_term
def _set_temperature(i, acc, data):
    eta2, ranges, codes, parameters, surfaces, kind, ids, x, y, T, kappa, n, excess, weight = data
    sw, swT, swt, swtt, swtT, swd, T_lo, T_hi = acc
    excess[i] = 0.0
    weight[i] = 0.0
    if sw == 0.0:  # no conducting material within reach: keep the temperature
        return 0.0
    b = boundary_of(ids[i], ranges)
    T_bar = swT / sw
    t_bar = swt / sw
    spread = swtt / sw - t_bar * t_bar
    slope = (swtT / sw - t_bar * T_bar) / spread if spread > 1e-4 * eta2 else 0.0
    # along the surface: the material's own slope, from the neighbours' centroid back to t = 0
    T_w = T_bar - slope * t_bar
    if codes[b] == MIRROR or kappa[i] == 0.0:
        T_w = min(max(T_w, T_lo), T_hi)  # no new extremum: the maximum principle survives at corners
    else:
        d_bar = swd / sw
        q = parameters[b, 0]
        if codes[b] == CONVECTIVE:
            h_c, T_inf = parameters[b, 1], parameters[b, 2]
            beta = h_c * d_bar / kappa[i]
            T_surface = (T_w + beta * T_inf) / (1.0 + beta)
            q = h_c * (T_inf - T_surface)
        T_w += (q / kappa[i]) * (d_bar - surface_distance(surfaces[b], x[i], y[i]))
    excess[i] = sw * (T_w - T_bar)  # minus the heat the material gets from it (before the calibration)
    weight[i] = sw
    T[i] = T_w
    return 0.0


_wall_temperature = pair_loop(
    "gather",
    "wall_temperature",
    __file__,
    ACTIVE=_derived,
    ACCEPTS=_is_material,
    LOAD=_load,
    START=_start,
    PAIR=_gather,
    FINISH=_set_temperature,
)

WALL_TEMPERATURE = Fields(order=("kind", "id", "x", "y", "T", "kappa", "n"), writes=("T",), halo=("T", "n"))


@njit(cache=True)
def wall_temperature(i0, i1, nb, kp, eta2, table, fields, scratch):
    """T of the owned boundary particles of every mirror, flux and convective boundary.
    table = (ranges (k, 2) ids, codes (k,), parameters (k, 3) q h T_inf, surfaces (k, 5));
    fields: the arrays of WALL_TEMPERATURE; scratch = (excess, weight), one entry per local particle:
    sum w (T_w - T_bar) and sum w of each boundary particle, for the shift that imposes a boundary's
    total heat (psph.effects.boundary_temperature)."""
    kind, ids, x, y, T, kappa, n = fields
    ranges, codes, parameters, surfaces = table
    excess, weight = scratch
    data = (eta2, ranges, codes, parameters, surfaces, kind, ids, x, y, T, kappa, n, excess, weight)
    _wall_temperature(i0, i1, nb, kp, (x, y), data)


@njit(cache=True)
def shift_temperature(i0, i1, kind, ids, ranges, shift, T):
    """T -= shift[b] on the owned particles of boundary b (the shift that imposes its total heat)."""
    for i in range(i0, i1):
        if kind[i] != FLUID:
            b = boundary_of(ids[i], ranges)
            if b >= 0 and shift[b] != 0.0:
                T[i] -= shift[b]


@njit(cache=True)
def held_temperature(i0, i1, kind, ids, ranges, held, T):
    """T of the owned particles of the boundaries whose held T changes in time (held[b]; nan: not one)."""
    for i in range(i0, i1):
        if kind[i] != FLUID:
            b = boundary_of(ids[i], ranges)
            if b >= 0 and held[b] == held[b]:
                T[i] = held[b]


# ------------------------------------------------------------------ heat crossing each boundary
# data = (eta2, ranges, rates, kind, ids, T, kappa, n)
@pair_term
def _boundary(i, data):
    return data[3][i] != FLUID


@pair_term
def _material_j(j, data):
    return data[3][j] == FLUID


@pair_term
def _zero_start(i, owned, kp, data):
    return 0.0


@pair_term
def _crossing(acc, li, j, d, r2, kp, data):
    kernel, h, sigma, support2, inv_h = kp
    eta2, ranges, rates, kind, ids, T, kappa, n = data
    i = li
    F = kernel_f(kernel, (r2**0.5) * inv_h, sigma, h)
    return acc + conduction_pair(F, r2, eta2, kappa[i], kappa[j], T[i], T[j], n[i], n[j])


@pair_term
def _index(i, data):
    return i


@pair_term
def _tally(i, acc, data):
    eta2, ranges, rates, kind, ids, T, kappa, n = data
    b = boundary_of(ids[i], ranges)
    if b >= 0:
        rates[b] -= acc  # what the boundary particle lost went into the material
    return 0.0


_heat_crossing = pair_loop(
    "gather",
    "heat_crossing",
    __file__,
    ACTIVE=_boundary,
    ACCEPTS=_material_j,
    LOAD=_index,
    START=_zero_start,
    PAIR=_crossing,
    FINISH=_tally,
)

HEAT_CROSSING = Fields(order=("kind", "id", "x", "y", "T", "kappa", "n"), halo=("T", "n"))


@njit(cache=True)
def heat_crossing(i0, i1, nb, kp, eta2, ranges, rates, fields):
    """rates[b] = the m dU/dt sum (before the lattice calibration) the material receives from the
    owned particles of boundary b, over the pair terms of the rates pass; fields: HEAT_CROSSING."""
    kind, ids, x, y, T, kappa, n = fields
    rates[:] = 0.0
    _heat_crossing(i0, i1, nb, kp, (x, y), (eta2, ranges, rates, kind, ids, T, kappa, n))


# ------------------------------------------------------------------ volumetric sources
HEAT_SOURCE = Fields(order=("kind", "m", "rho", "q_volume", "dUdt"), writes=("dUdt",))


@njit(cache=True)
def heat_source(i0, i1, fields):
    """dU/dt += q_volume / rho on owned material; returns the heat generated per second, sum m q / rho."""
    kind, m, rho, q_volume, dUdt = fields
    total = 0.0
    for i in range(i0, i1):
        if kind[i] == FLUID and q_volume[i] != 0.0:
            rate = q_volume[i] / rho[i]
            dUdt[i] += rate
            total += m[i] * rate
    return total


def boundary_table(boundaries) -> tuple:
    """(ranges, codes, parameters, surfaces) arrays of psph.scene.layout Boundary records."""
    k = len(boundaries)
    ranges = np.array([(b.id0, b.id1) for b in boundaries], dtype=np.int64).reshape(k, 2)
    codes = np.array([b.thermal for b in boundaries], dtype=np.int64)
    parameters = np.array([b.parameters for b in boundaries], dtype=np.float64).reshape(k, 3)
    surfaces = np.array([b.surface for b in boundaries], dtype=np.float64).reshape(k, 5)
    return ranges, codes, parameters, surfaces
