"""Momentum equation in the particle-number-density form (Hu & Adams 2006):

  m_i dv_i/dt = - sum_j (p_i/n_i^2 + p_j/n_j^2) grad_i W_ij
                + sum_j mu_ij (1/n_i^2 + 1/n_j^2) F_ij v_ij  + m_i g,
with mu_ij = 2 mu_i mu_j / (mu_i + mu_j) (Morris-type laminar viscosity) and
grad_i W_ij = r_ij F_ij. Boundary neighbours contribute their extrapolated pressure and
their no-slip velocity (wall_vx, wall_vy) instead of their own (zero) velocity.
"""
from numba import njit

from psph.sph.kernels import kernel_f
from psph.sph.neighbours import neighbour_segment


@njit(cache=True)
def momentum_rate(i0, i1, nb, kp, gravity, viscous, kind, x, y, vx, vy, wall_vx, wall_vy,
                  m, n, p, mu, ax, ay):
    """Acceleration of owned fluid particles (boundary particles get 0)."""
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    gx, gy = gravity
    for i in range(i0, i1):
        if kind[i] != 0:
            ax[i] = 0.0
            ay[i] = 0.0
            continue
        inv_ni2 = 1.0 / (n[i] * n[i])
        pi_term = p[i] * inv_ni2
        fx = 0.0
        fy = 0.0
        for s in range(3):
            a, b = neighbour_segment(nb, i, s)
            for j in range(a, b):
                if j == i:
                    continue
                dx = x[i] - x[j]
                dy = y[i] - y[j]
                r2 = dx * dx + dy * dy
                if r2 >= support2:
                    continue
                F = kernel_f(kernel, (r2 ** 0.5) * inv_h, sigma, h)
                inv_nj2 = 1.0 / (n[j] * n[j])
                pressure_term = -(pi_term + p[j] * inv_nj2) * F
                fx += pressure_term * dx
                fy += pressure_term * dy
                if viscous:
                    mu_sum = mu[i] + mu[j]
                    if mu_sum > 0.0:
                        if kind[j] == 0:
                            vjx = vx[j]
                            vjy = vy[j]
                        else:
                            vjx = wall_vx[j]
                            vjy = wall_vy[j]
                        visc = 2.0 * mu[i] * mu[j] / mu_sum * (inv_ni2 + inv_nj2) * F
                        fx += visc * (vx[i] - vjx)
                        fy += visc * (vy[i] - vjy)
        ax[i] = fx / m[i] + gx
        ay[i] = fy / m[i] + gy


@njit(cache=True)
def max_acceleration(i0, i1, kind, ax, ay):
    a2 = 0.0
    for i in range(i0, i1):
        if kind[i] == 0:
            v = ax[i] * ax[i] + ay[i] * ay[i]
            if v > a2:
                a2 = v
    return a2 ** 0.5
