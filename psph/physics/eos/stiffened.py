"""Stiffened gas (Le Metayer & Saurel 2016, the Noble-Abel stiffened gas with b = q = 0), in its
thermal form: p = (gamma - 1) rho cv T_K - p_inf, with T_K = T + 273.15 the absolute temperature and
gamma = cp/cv its ratio of heat capacities (eos.heat_capacity_ratio: not the exponent eos.gamma of the
Tait and energy laws).

The p_inf term stiffens an ideal gas into a liquid-like law (it holds the fluid together under
tension up to -p_inf); the pressure reads temperature, so heating expands the fluid at constant
pressure: (d rho/dT)_p = -rho / T_K. The sound speed is the isentropic one,
c^2 = gamma (p + p_inf) / rho (along an isentrope p + p_inf is proportional to rho^gamma).
"""

import math

from numba import njit

from psph.spec import ABSOLUTE_ZERO_C, REQUIRED, field

NAME = "stiffened"
ID = 4
USES_TEMPERATURE = True
KEYS = {"heat_capacity_ratio": REQUIRED, "cv": REQUIRED, "p_inf": REQUIRED}
FIELDS = {
    "heat_capacity_ratio": field("number", "ratio of heat capacities gamma = cp/cv of the stiffened-gas law", gt=1.0),
    "cv": field(
        "number",
        "specific heat at constant volume of the stiffened-gas law p = (gamma - 1) rho cv (T + 273.15) - p_inf",
        units="J/(kg K)",
        gt=0.0,
    ),
    "p_inf": field("number", "stiffening pressure p_inf of the stiffened-gas law", units="Pa", ge=0.0),
}


def parameters(eos: dict) -> tuple:
    """par = ((gamma - 1) cv, gamma, p_inf, 0, 0)."""
    gamma = float(eos["heat_capacity_ratio"])
    return (gamma - 1.0) * float(eos["cv"]), gamma, float(eos["p_inf"]), 0.0, 0.0


@njit(cache=True)
def state(par, rho, rho0, T):
    a, gamma, p_inf, unused_beta, unused_T0 = par
    p = a * rho * (T - ABSOLUTE_ZERO_C) - p_inf
    return p, math.sqrt(gamma * abs(p + p_inf) / rho)


@njit(cache=True)
def density(par, p, rho0, T):
    a, gamma, p_inf, unused_beta, unused_T0 = par
    t = a * (T - ABSOLUTE_ZERO_C)
    if t <= 0.0 or p + p_inf <= 0.0:
        return rho0
    return (p + p_inf) / t
