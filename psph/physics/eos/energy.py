"""The energy EOS (paper eq. 7): p = c0_sq T (rho/rho0)^gamma, T = U / cp (8); c = sqrt(gamma p / rho)."""

import math

from numba import njit

from psph.spec import REQUIRED, field

NAME = "energy"
ID = 2
USES_TEMPERATURE = True
KEYS = {"c0_sq": REQUIRED, "gamma": REQUIRED}
COMPARE_DEFAULTS = {"c0_sq": 0.05, "gamma": 4.0}  # compare-eos from a scene under another law: the paper's Figs. 1, 2
FIELDS = {"c0_sq": field("number", "energy-EOS constant c0^2 in p = c0^2 T (rho/rho0)^gamma", units="Pa/degC", gt=0.0)}


def parameters(eos: dict) -> tuple:
    """par = (c0_sq, gamma, 0, 0, 0)."""
    return float(eos["c0_sq"]), float(eos["gamma"]), 0.0, 0.0, 0.0


@njit(cache=True)
def state(par, rho, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    ratio_pow = (rho / rho0) ** gamma
    p = c0_sq * T * ratio_pow
    return p, math.sqrt(gamma * abs(p) / rho)


@njit(cache=True)
def density(par, p, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    if p <= 0.0 or T <= 0.0:
        return rho0
    return rho0 * (p / (c0_sq * T)) ** (1.0 / gamma)
