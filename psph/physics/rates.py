"""The rates pass: one neighbour walk that applies the pair terms a scene calls for,
momentum (psph.physics.momentum) and/or conduction (psph.physics.conduction).

Fusing them means a scene with both effects computes each pair's distance and kernel
gradient once; a scene with one effect runs the same loop with the other switched off.
Each pair is visited once (psph.sph.pairs.each_pair_once): both pair terms are exactly
antisymmetric in floating point (r_ji = -r_ij, v_ji = -v_ij, T_j - T_i = -(T_i - T_j); every
other factor is a symmetric product or sum), so the term of j on i is added to i and
subtracted from j. Only material (fluid) particles receive rates; boundaries get 0.
"""

from numba import njit

from psph.particles import FLUID
from psph.physics.fields import Fields
from psph.physics.conduction import ETA2_OVER_H2, conduction_pair
from psph.physics.momentum import momentum_pair
from psph.sph.kernels import kernel_f
from psph.sph.pairs import pair_loop, pair_term


@njit(cache=True)
def pair_inputs(count, kind, n, vx, vy, wall_vx, wall_vy, inv_n2, seen_vx, seen_vy):
    """Per-particle factors of the pair terms, once per particle instead of once per pair:
    1/n^2 and the velocity a neighbour sees (a boundary particle's no-slip velocity)."""
    for i in range(count):
        inv_n2[i] = 1.0 / (n[i] * n[i]) if n[i] != 0.0 else 0.0
        if kind[i] == FLUID:
            seen_vx[i] = vx[i]
            seen_vy[i] = vy[i]
        else:
            seen_vx[i] = wall_vx[i]
            seen_vy[i] = wall_vy[i]


# data = (terms, arrays): terms = (do_momentum, do_conduction, viscous_scale, eta2),
# arrays = (kind, seen_vx, seen_vy, inv_n2, n, p, mu, T, kappa, ax, ay, dUdt)
@pair_term
def _material(i, data):
    return data[1][0][i] == FLUID


@pair_term
def _load(i, data):
    kind, seen_vx, seen_vy, inv_n2, n, p, mu, T, kappa, ax, ay, dUdt = data[1]
    return seen_vx[i], seen_vy[i], inv_n2[i], p[i] * inv_n2[i], mu[i], kappa[i], T[i], n[i]


@pair_term
def _start(i, owned, kp, data):
    return 0.0, 0.0, 0.0


@pair_term
def _pair(li, j, d, r2, kp, data):
    kernel, h, sigma, support2, inv_h = kp
    do_momentum, do_conduction, viscous_scale, eta2 = data[0]
    kind, seen_vx, seen_vy, inv_n2, n, p, mu, T, kappa, ax, ay, dUdt = data[1]
    vxi, vyi, inv_ni2, pi_term, mu_i, kappa_i, T_i, n_i = li
    F = kernel_f(kernel, (r2**0.5) * inv_h, sigma, h)
    px = 0.0
    py = 0.0
    q = 0.0
    if do_momentum:
        px, py = momentum_pair(
            F,
            d[0],
            d[1],
            pi_term,
            inv_ni2,
            p[j],
            inv_n2[j],
            viscous_scale,
            mu_i,
            mu[j],
            vxi - seen_vx[j],
            vyi - seen_vy[j],
        )
    if do_conduction:
        q = conduction_pair(F, r2, eta2, kappa_i, kappa[j], T_i, T[j], n_i, n[j])
    return px, py, q


@pair_term
def _add_i(acc, c):
    return acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]


@pair_term
def _add_j(j, c, data):
    do_momentum, do_conduction, viscous_scale, eta2 = data[0]
    kind, seen_vx, seen_vy, inv_n2, n, p, mu, T, kappa, ax, ay, dUdt = data[1]
    if do_momentum:
        ax[j] -= c[0]
        ay[j] -= c[1]
    if do_conduction:
        dUdt[j] -= c[2]


@pair_term
def _finish(i, acc, data):
    do_momentum, do_conduction, viscous_scale, eta2 = data[0]
    kind, seen_vx, seen_vy, inv_n2, n, p, mu, T, kappa, ax, ay, dUdt = data[1]
    if do_momentum:
        ax[i] += acc[0]
        ay[i] += acc[1]
    if do_conduction:
        dUdt[i] += acc[2]


_pairs = pair_loop(
    "each_pair_once",
    "interaction_rates",
    __file__,
    ACTIVE=_material,
    LOAD=_load,
    START=_start,
    PAIR=_pair,
    ADD_I=_add_i,
    ADD_J=_add_j,
    FINISH=_finish,
)


RATES = Fields(
    order=("kind", "x", "y", "vx", "vy", "wall_vx", "wall_vy", "m", "n", "p", "mu", "T", "kappa", "ax", "ay", "dUdt"),
    writes=("ax", "ay", "dUdt"),
)
MOMENTUM_HALO = ("p", "n", "vx", "vy", "wall_vx", "wall_vy")  # what each term reads of its neighbours
CONDUCTION_HALO = ("T", "n")


@njit(cache=True)
def interaction_rates(i0, i1, nb, kp, switches, fields, scratch):
    """Acceleration (ax, ay) and/or dU/dt of owned material particles; boundaries get 0.
    switches = (do_momentum, do_conduction, conduction_scale, gravity, viscous_scale): conduction_scale
    and viscous_scale (0: inviscid) are the lattice calibrations of psph.sph.kernels.lattice_laplacian_ratio.
    fields: the arrays of RATES. scratch = (inv_n2, seen_vx, seen_vy): one entry per local particle
    (halos included)."""
    do_momentum, do_conduction, conduction_scale, gravity, viscous_scale = switches
    kind, x, y, vx, vy, wall_vx, wall_vy, m, n, p, mu, T, kappa, ax, ay, dUdt = fields
    inv_n2, seen_vx, seen_vy = scratch
    h = kp[1]
    gx, gy = gravity
    if do_momentum:
        pair_inputs(kind.shape[0], kind, n, vx, vy, wall_vx, wall_vy, inv_n2, seen_vx, seen_vy)
    for i in range(i0, i1):
        if do_momentum:
            ax[i] = 0.0
            ay[i] = 0.0
        if do_conduction:
            dUdt[i] = 0.0
    terms = (do_momentum, do_conduction, viscous_scale, ETA2_OVER_H2 * h * h)
    _pairs(i0, i1, nb, kp, (x, y), (terms, (kind, seen_vx, seen_vy, inv_n2, n, p, mu, T, kappa, ax, ay, dUdt)))
    for i in range(i0, i1):
        material = kind[i] == FLUID
        if do_momentum:
            ax[i] = ax[i] / m[i] + gx if material else 0.0
            ay[i] = ay[i] / m[i] + gy if material else 0.0
        if do_conduction:
            dUdt[i] = conduction_scale * dUdt[i] / m[i] if material else 0.0
