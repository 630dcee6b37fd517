"""Heat conduction, paper eq. (2), with the harmonic-mean conductivity of Cleary & Monaghan:

  dU_i/dt = 1/m_i sum_j 1/(n_i n_j) 4 k_i k_j/(k_i + k_j) (T_i - T_j) r_ij . grad_i W_ij / (r_ij^2 + eta^2)

The pair term is written so that it is exactly antisymmetric in floating point (every
product is symmetric in i, j except T_i - T_j), so the heat one particle gains is the heat
its neighbour loses, to the last bit: total energy changes only by summation round-off.
eta^2 = 0.01 h^2 keeps the term finite for coincident particles. An adiabatic boundary has
kappa = 0, so every pair with it passes no heat. A fixed-temperature boundary with kappa = inf
is a perfect reservoir: the pair conductivity is the limit 4 kappa_i, which puts the held
temperature at the material's edge rather than on the first wall row half a spacing further
out (first-order error otherwise). The neighbour loop lives in psph.physics.rates.
"""

import math

from numba import njit

ETA2_OVER_H2 = 0.01


@njit(cache=True)
def conduction_pair(F, r2, eta2, kappa_i, kappa_j, T_i, T_j, n_i, n_j):
    """m_i dU_i/dt contribution of neighbour j (exactly minus that of i on j)."""
    k_sum = kappa_i + kappa_j
    if k_sum == 0.0 or k_sum == math.inf:
        if kappa_i == kappa_j:  # both adiabatic, or two reservoirs: nothing flows
            return 0.0
        k_ij = 4.0 * min(kappa_i, kappa_j)
    else:
        k_ij = 4.0 * (kappa_i * kappa_j) / k_sum
    return k_ij * (T_i - T_j) * (r2 * F) / ((r2 + eta2) * (n_i * n_j))
