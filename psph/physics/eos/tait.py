"""Monaghan/Tait (paper eq. 6): p = B ((rho/rho0)^gamma - 1) + p_b, B = rho0 c0^2 / gamma."""

import math

from numba import njit

from psph.physics.eos.common import background
from psph.spec import REQUIRED

NAME = "tait"
ID = 1
USES_TEMPERATURE = False
KEYS = {"c0": REQUIRED, "gamma": 7.0, "p_background": 0.0}
FIELDS = {}


def parameters(eos: dict) -> tuple:
    """par = (c0^2, gamma, p_b, 0, 0)."""
    return float(eos["c0"]) ** 2, float(eos.get("gamma", 1.0) or 1.0), background(eos), 0.0, 0.0


@njit(cache=True)
def state(par, rho, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    ratio_pow = (rho / rho0) ** gamma
    return rho0 * c0_sq / gamma * (ratio_pow - 1.0) + p_b, math.sqrt(c0_sq * ratio_pow * rho0 / rho)


@njit(cache=True)
def density(par, p, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    base = (p - p_b) * gamma / (rho0 * c0_sq) + 1.0
    return rho0 * base ** (1.0 / gamma) if base > 0.0 else rho0 * 1e-3
