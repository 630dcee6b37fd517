"""Momentum equation in the particle-number-density form (Hu & Adams 2006):

  m_i dv_i/dt = - sum_j (p_i/n_i^2 + p_j/n_j^2) grad_i W_ij
                + sum_j mu_ij (1/n_i^2 + 1/n_j^2) F_ij v_ij  + m_i g,
with mu_ij = 2 mu_i mu_j / (mu_i + mu_j) (Morris-type laminar viscosity) and
grad_i W_ij = r_ij F_ij. The viscous sum is the Brookshaw Laplacian of the velocity without eta, so
it carries the same lattice error as conduction (1.06 % too strong for the cubic spline at h/dx =
1.3, whatever dx): it is divided by lattice_laplacian_ratio(kernel, h/dx, 0) (`viscous_scale`), or
a Poiseuille flow would not converge as dx shrinks at fixed h/dx. Boundary neighbours contribute
their extrapolated pressure and their no-slip velocity (wall_vx, wall_vy) instead of their own
(zero) velocity.
This module supplies the momentum TERM of the rates pass (psph.physics.rates), which walks the pairs.
"""

from numba import njit

from psph.particles import FLUID
from psph.physics.fields import Fields
from psph.sph.pairs import PairTerm, pair_term


@njit(cache=True)
def momentum_pair(F, dx, dy, pi_term, inv_ni2, p_j, inv_nj2, viscous_scale, mu_i, mu_j, dvx, dvy):
    """Force (per unit of m_i a_i) of neighbour j on particle i; viscous_scale = 0: inviscid."""
    pressure_term = -(pi_term + p_j * inv_nj2) * F
    fx = pressure_term * dx
    fy = pressure_term * dy
    if viscous_scale > 0.0:
        mu_sum = mu_i + mu_j
        if mu_sum > 0.0:
            visc = viscous_scale * 2.0 * mu_i * mu_j / mu_sum * (inv_ni2 + inv_nj2) * F
            fx += visc * dvx
            fy += visc * dvy
    return fx, fy


@njit(cache=True)
def max_acceleration(i0, i1, kind, ax, ay):
    a2 = 0.0
    for i in range(i0, i1):
        if kind[i] == FLUID:
            v = ax[i] * ax[i] + ay[i] * ay[i]
            if v > a2:
                a2 = v
    return a2**0.5


# --------------------------------------------------------------------------- the term of the rates pass
MOMENTUM = Fields(
    order=("kind", "n", "vx", "vy", "wall_vx", "wall_vy", "m", "p", "mu", "ax", "ay"),
    writes=("ax", "ay"),
    halo=("p", "n", "vx", "vy", "wall_vx", "wall_vy"),
)


@njit(cache=True)
def pair_inputs(count, kind, n, vx, vy, wall_vx, wall_vy, inv_n2, seen_vx, seen_vy):
    """Per-particle factors of the pair term, once per particle instead of once per pair:
    1/n^2 and the velocity a neighbour sees (a boundary particle's no-slip velocity)."""
    for i in range(count):
        inv_n2[i] = 1.0 / (n[i] * n[i]) if n[i] != 0.0 else 0.0
        if kind[i] == FLUID:
            seen_vx[i] = vx[i]
            seen_vy[i] = vy[i]
        else:
            seen_vx[i] = wall_vx[i]
            seen_vy[i] = wall_vy[i]


# data = (arrays of MOMENTUM, (inv_n2, seen_vx, seen_vy), (viscous_scale, gravity))
@njit(cache=True)
def _prepare(i0, i1, data):
    kind, n, vx, vy, wall_vx, wall_vy, m, p, mu, ax, ay = data[0]
    inv_n2, seen_vx, seen_vy = data[1]
    pair_inputs(kind.shape[0], kind, n, vx, vy, wall_vx, wall_vy, inv_n2, seen_vx, seen_vy)
    for i in range(i0, i1):
        ax[i] = 0.0
        ay[i] = 0.0


@njit(cache=True)
def _complete(i0, i1, data):
    """a_i = (sum of pair forces) / m_i + g on material particles; boundaries get 0."""
    kind, n, vx, vy, wall_vx, wall_vy, m, p, mu, ax, ay = data[0]
    gx, gy = data[2][1]
    for i in range(i0, i1):
        material = kind[i] == FLUID
        ax[i] = ax[i] / m[i] + gx if material else 0.0
        ay[i] = ay[i] / m[i] + gy if material else 0.0


@pair_term
def _load(i, data):
    inv_n2, seen_vx, seen_vy = data[1]
    kind, n, vx, vy, wall_vx, wall_vy, m, p, mu, ax, ay = data[0]
    return seen_vx[i], seen_vy[i], inv_n2[i], p[i] * inv_n2[i], mu[i]


@pair_term
def _pair(F, d, r2, li, j, data):
    kind, n, vx, vy, wall_vx, wall_vy, m, p, mu, ax, ay = data[0]
    inv_n2, seen_vx, seen_vy = data[1]
    viscous_scale = data[2][0]
    vxi, vyi, inv_ni2, pi_term, mu_i = li
    return momentum_pair(
        F, d[0], d[1], pi_term, inv_ni2, p[j], inv_n2[j], viscous_scale, mu_i, mu[j], vxi - seen_vx[j], vyi - seen_vy[j]
    )


@pair_term
def _zero():
    return 0.0, 0.0


@pair_term
def _add(acc, c):
    return acc[0] + c[0], acc[1] + c[1]


@pair_term
def _subtract_j(j, c, data):
    kind, n, vx, vy, wall_vx, wall_vy, m, p, mu, ax, ay = data[0]
    ax[j] -= c[0]
    ay[j] -= c[1]


@pair_term
def _finish(i, acc, data):
    kind, n, vx, vy, wall_vx, wall_vy, m, p, mu, ax, ay = data[0]
    ax[i] += acc[0]
    ay[i] += acc[1]


def _constants(state, physics) -> tuple:
    """(viscous_scale, gravity): the lattice calibration of the viscous sum (0: inviscid)."""
    return (state.viscous_scale if physics.viscous else 0.0, state.gravity)


TERM = PairTerm.of_module("momentum", MOMENTUM, globals(), scratch=3)
