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
The neighbour loop that applies this pair term lives in psph.physics.rates.
"""

from numba import njit

from psph.particles import FLUID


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
