"""Morris (paper eq. 5): p = c0^2 (rho - rho0) + p_b; sound speed c0."""

import math

from numba import njit

from psph.physics.eos.common import background
from psph.spec import REQUIRED

NAME = "morris"
ID = 0
USES_TEMPERATURE = False
KEYS = {"c0": REQUIRED, "p_background": 0.0}  # the scene keys of the law: required, or their default
FIELDS = {}  # schema entries of keys no other law has (see common)


def parameters(eos: dict) -> tuple:
    """par = (c0^2, 1, p_b, 0, 0)."""
    return float(eos["c0"]) ** 2, 1.0, background(eos), 0.0, 0.0


@njit(cache=True)
def state(par, rho, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    return c0_sq * (rho - rho0) + p_b, math.sqrt(c0_sq)


@njit(cache=True)
def density(par, p, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    return rho0 + (p - p_b) / c0_sq
