"""The rates pass: one neighbour walk that applies the pair terms a scene calls for,
momentum (psph.physics.momentum) and/or conduction (psph.physics.conduction).

Fusing them means a scene with both effects computes each pair's distance and kernel
gradient once; a scene with one effect runs the same loop with the other switched off.
Each pair is visited once (psph.sph.neighbours.upper_segments): both pair terms are exactly
antisymmetric in floating point (r_ji = -r_ij, v_ji = -v_ij, T_j - T_i = -(T_i - T_j); every
other factor is a symmetric product or sum), so the term of j on i is added to i and
subtracted from j. The left halo takes part as the lower particle of its pairs with owned
particles; only owned entries are written.
"""
from numba import njit

from psph.physics.conduction import ETA2_OVER_H2, conduction_pair
from psph.physics.momentum import momentum_pair
from psph.sph.kernels import kernel_f
from psph.sph.neighbours import upper_segments


@njit(cache=True)
def pair_inputs(count, kind, n, vx, vy, wall_vx, wall_vy, inv_n2, seen_vx, seen_vy):
    """Per-particle factors of the pair terms, once per particle instead of once per pair:
    1/n^2 and the velocity a neighbour sees (a boundary particle's no-slip velocity)."""
    for i in range(count):
        inv_n2[i] = 1.0 / (n[i] * n[i]) if n[i] != 0.0 else 0.0
        if kind[i] == 0:
            seen_vx[i] = vx[i]
            seen_vy[i] = vy[i]
        else:
            seen_vx[i] = wall_vx[i]
            seen_vy[i] = wall_vy[i]


@njit(cache=True)
def interaction_rates(i0, i1, nb, kp, do_momentum, do_conduction, conduction_scale, gravity, viscous_scale, kind,
                      x, y, vx, vy, wall_vx, wall_vy, m, n, p, mu, T, kappa, ax, ay, dUdt,
                      inv_n2, seen_vx, seen_vy):
    """Acceleration (ax, ay) and/or dU/dt of owned material particles; boundaries get 0.
    conduction_scale and viscous_scale (0: inviscid) are the lattice calibrations of
    psph.sph.kernels.lattice_laplacian_ratio.
    inv_n2, seen_vx, seen_vy: scratch arrays, one entry per local particle (halos included)."""
    kernel, h, sigma, support2 = kp
    inv_h = 1.0 / h
    eta2 = ETA2_OVER_H2 * h * h
    gx, gy = gravity
    count = kind.shape[0]
    if do_momentum:
        pair_inputs(count, kind, n, vx, vy, wall_vx, wall_vy, inv_n2, seen_vx, seen_vy)
    for i in range(i0, i1):
        if do_momentum:
            ax[i] = 0.0
            ay[i] = 0.0
        if do_conduction:
            dUdt[i] = 0.0
    for i in range(0, i1):
        b1, a2, b2 = upper_segments(nb, i)
        owned = i >= i0
        material_i = owned and kind[i] == 0
        xi = x[i]
        yi = y[i]
        vxi = seen_vx[i]
        vyi = seen_vy[i]
        inv_ni2 = inv_n2[i]
        pi_term = p[i] * inv_ni2
        mu_i = mu[i]
        kappa_i = kappa[i]
        T_i = T[i]
        n_i = n[i]
        fx = 0.0
        fy = 0.0
        heat = 0.0
        for s in range(2):
            if s == 0:
                if not owned:       # a pair of two halo particles
                    continue
                a, b = i + 1, b1
            else:
                a, b = a2, b2
            for j in range(a, b):
                material_j = kind[j] == 0 and j < i1
                if not (material_i or material_j):
                    continue
                dx = xi - x[j]
                dy = yi - y[j]
                r2 = dx * dx + dy * dy
                if r2 >= support2:
                    continue
                F = kernel_f(kernel, (r2 ** 0.5) * inv_h, sigma, h)
                px = 0.0
                py = 0.0
                q = 0.0
                if do_momentum:
                    px, py = momentum_pair(F, dx, dy, pi_term, inv_ni2, p[j], inv_n2[j], viscous_scale, mu_i, mu[j],
                                           vxi - seen_vx[j], vyi - seen_vy[j])
                if do_conduction:
                    q = conduction_pair(F, r2, eta2, kappa_i, kappa[j], T_i, T[j], n_i, n[j])
                if material_i:
                    fx += px
                    fy += py
                    heat += q
                if material_j:
                    if do_momentum:
                        ax[j] -= px
                        ay[j] -= py
                    if do_conduction:
                        dUdt[j] -= q
        if owned:
            if do_momentum:
                ax[i] += fx
                ay[i] += fy
            if do_conduction:
                dUdt[i] += heat
    for i in range(i0, i1):
        material = kind[i] == 0
        if do_momentum:
            ax[i] = ax[i] / m[i] + gx if material else 0.0
            ay[i] = ay[i] / m[i] + gy if material else 0.0
        if do_conduction:
            dUdt[i] = conduction_scale * dUdt[i] / m[i] if material else 0.0
