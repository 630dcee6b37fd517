"""Particle number density n_i = sum_j W_ij (Hu & Adams; Tartakovsky & Meakin), rho_i = m_i n_i."""
from numba import njit

from psph.physics.stabilisers import density_diffusion_pair
from psph.sph.kernels import kernel_f, kernel_w
from psph.sph.neighbours import neighbour_segment, upper_segments


@njit(cache=True)
def number_density(i0, i1, nb, kp, x, y, n):
    """n_i = sum over all neighbours j (self included) of W(r_ij), on owned particles.

    Each pair is evaluated once (psph.sph.neighbours.upper_segments) and W_ij added to both
    particles; the left halo [0, i0) takes part as the lower particle of its pairs with owned
    ones, so only owned entries are written.
    """
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    w_self = kernel_w(kernel, 0.0, sigma)
    for i in range(i0, i1):
        n[i] = 0.0
    for i in range(0, i1):
        b1, a2, b2 = upper_segments(nb, i)
        owned = i >= i0
        xi = x[i]
        yi = y[i]
        total = n[i] + w_self if owned else 0.0
        for s in range(2):
            if s == 0:
                if not owned:       # a halo pair: nothing to add to an owned particle
                    continue
                a, b = i + 1, b1
            else:
                a, b = a2, b2
            for j in range(a, b):
                dx = xi - x[j]
                dy = yi - y[j]
                r2 = dx * dx + dy * dy
                if r2 < support2:
                    w = kernel_w(kernel, (r2 ** 0.5) * inv_h, sigma)
                    total += w
                    if j < i1:
                        n[j] += w
        if owned:
            n[i] = total


@njit(cache=True)
def mass_density(i0, i1, m, n, rho):
    for i in range(i0, i1):
        rho[i] = m[i] * n[i]


@njit(cache=True)
def number_density_rate(i0, i1, nb, kp, diffusion, kind, x, y, vx, vy, n, dndt):
    """particles.density = "continuity": dn_i/dt = sum_j (v_i - v_j) . grad_i W_ij on owned fluid
    particles, the time derivative of the summation n_i = sum_j W_ij (boundary particles move
    with their own velocity, 0 for walls); plus, with diffusion = 2 delta h c0 > 0, the delta-SPH
    term of psph.physics.stabilisers. Boundary particles get 0: their n comes from the wall condition."""
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    for i in range(i0, i1):
        if kind[i] != 0:
            dndt[i] = 0.0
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
                F = kernel_f(kernel, (r2 ** 0.5) * inv_h, sigma, h)
                total += ((vx[i] - vx[j]) * dx + (vy[i] - vy[j]) * dy) * F
                if diffusion > 0.0:
                    total += density_diffusion_pair(diffusion, F, n[i], n[j])
        dndt[i] = total
