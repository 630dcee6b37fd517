"""The rates pass: one neighbour walk that applies the pair terms a scene calls for,
momentum (psph.physics.momentum) and/or conduction (psph.physics.conduction).

Fusing them means a scene with both effects computes each pair's distance and kernel
gradient once; a scene with one effect runs the same loop with the other switched off.
"""
from numba import njit

from psph.physics.conduction import ETA2_OVER_H2, conduction_pair
from psph.physics.momentum import momentum_pair
from psph.sph.kernels import kernel_f
from psph.sph.neighbours import neighbour_segment


@njit(cache=True)
def interaction_rates(i0, i1, nb, kp, do_momentum, do_conduction, conduction_scale, gravity, viscous, kind,
                      x, y, vx, vy, wall_vx, wall_vy, m, n, p, mu, T, kappa, ax, ay, dUdt):
    """Acceleration (ax, ay) and/or dU/dt of owned material particles; boundaries get 0.
    conduction_scale is the lattice calibration of psph.sph.kernels.lattice_laplacian_ratio."""
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    eta2 = ETA2_OVER_H2 * h * h
    gx, gy = gravity
    for i in range(i0, i1):
        if kind[i] != 0:
            if do_momentum:
                ax[i] = 0.0
                ay[i] = 0.0
            if do_conduction:
                dUdt[i] = 0.0
            continue
        inv_ni2 = 1.0 / (n[i] * n[i])
        pi_term = p[i] * inv_ni2 if do_momentum else 0.0
        conducts = do_conduction and kappa[i] != 0.0
        fx = 0.0
        fy = 0.0
        heat = 0.0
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
                if do_momentum:
                    if kind[j] == 0:
                        dvx = vx[i] - vx[j]
                        dvy = vy[i] - vy[j]
                    else:
                        dvx = vx[i] - wall_vx[j]
                        dvy = vy[i] - wall_vy[j]
                    inv_nj2 = 1.0 / (n[j] * n[j])
                    px, py = momentum_pair(F, dx, dy, pi_term, inv_ni2, p[j], inv_nj2, viscous, mu[i], mu[j],
                                           dvx, dvy)
                    fx += px
                    fy += py
                if conducts:
                    heat += conduction_pair(F, r2, eta2, kappa[i], kappa[j], T[i], T[j], n[i], n[j])
        if do_momentum:
            ax[i] = fx / m[i] + gx
            ay[i] = fy / m[i] + gy
        if do_conduction:
            dUdt[i] = conduction_scale * heat / m[i]
