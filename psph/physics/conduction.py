"""Heat conduction, paper eq. (2), with the harmonic-mean conductivity of Cleary & Monaghan:

  dU_i/dt = 1/m_i sum_j 1/(n_i n_j) 4 k_i k_j/(k_i + k_j) (T_i - T_j) r_ij . grad_i W_ij / (r_ij^2 + eta^2)

The pair term is written so that it is exactly antisymmetric in floating point (every
product is symmetric in i, j except T_i - T_j), so the heat one particle gains is the heat
its neighbour loses, to the last bit: total energy changes only by summation round-off.
eta^2 = 0.01 h^2 keeps the term finite for coincident particles.
"""
from numba import njit

from psph.sph.kernels import kernel_f
from psph.sph.neighbours import neighbour_segment


@njit(cache=True)
def conduction_rate(i0, i1, nb, kp, kind, x, y, m, n, T, kappa, dUdt):
    """dU/dt on owned material particles; boundaries (fixed T or adiabatic) get 0."""
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    eta2 = 0.01 * h * h
    for i in range(i0, i1):
        if kind[i] != 0 or kappa[i] == 0.0:
            dUdt[i] = 0.0
            continue
        total = 0.0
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
                k_sum = kappa[i] + kappa[j]
                if k_sum == 0.0:
                    continue
                k_ij = 4.0 * (kappa[i] * kappa[j]) / k_sum
                F = kernel_f(kernel, (r2 ** 0.5) * inv_h, sigma, h)
                total += k_ij * (T[i] - T[j]) * (r2 * F) / ((r2 + eta2) * (n[i] * n[j]))
        dUdt[i] = total / m[i]
