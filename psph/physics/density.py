"""Particle number density n_i = sum_j W_ij (Hu & Adams; Tartakovsky & Meakin), rho_i = m_i n_i."""
from numba import njit

from psph.sph.kernels import kernel_w
from psph.sph.neighbours import neighbour_segment


@njit(cache=True)
def number_density(i0, i1, nb, kp, x, y, n):
    """n_i = sum over all neighbours j (self included) of W(r_ij)."""
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    for i in range(i0, i1):
        total = 0.0
        for s in range(3):
            a, b = neighbour_segment(nb, i, s)
            for j in range(a, b):
                dx = x[i] - x[j]
                dy = y[i] - y[j]
                r2 = dx * dx + dy * dy
                if r2 < support2:
                    total += kernel_w(kernel, (r2 ** 0.5) * inv_h, sigma)
        n[i] = total


@njit(cache=True)
def mass_density(i0, i1, m, n, rho):
    for i in range(i0, i1):
        rho[i] = m[i] * n[i]
