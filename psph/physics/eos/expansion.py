"""The thermally expanding law: p = c0^2 (rho - rho0 (1 - beta (T - T0))) + p_b; sound speed c0.

The Morris law (5) about a reference density that falls with temperature at the rate of a real
volumetric expansion coefficient beta (1/degC). Why this form:
  * at a given pressure the density is rho = rho0 (1 - beta (T - T0)) + (p - p_b)/c0^2, so
    (d rho/dT)_p = -rho0 beta exactly: fluid warmer than T0 by theta is lighter by rho0 beta theta
    per unit volume, and gravity acting on it gives precisely the Boussinesq buoyancy force
    -rho0 beta theta g. Buoyancy comes from the EOS; the only artificial constant left is c0,
    which is chosen from the flow (Mach number, hydrostatic compression), not tuned by eye;
  * it is linear in rho like (5): the sound speed is c0 at every temperature (the CFL limit does
    not depend on T), and it reduces to (5) at beta = 0;
  * T enters only as T - T0, so (unlike eq. 7, where p is proportional to T in degrees C) the
    origin of the temperature scale does not matter, and nothing requires T > 0.
Choosing another T0 shifts p by the constant c0^2 rho0 beta (T0' - T0) only, which no pressure
gradient sees (a closed box); p_b keeps p > 0 (no tensile instability).
"""

import math

from numba import njit

from psph.physics.eos.common import background
from psph.spec import REQUIRED, field, temperature

NAME = "expansion"
ID = 3
USES_TEMPERATURE = True
KEYS = {"c0": REQUIRED, "beta": REQUIRED, "T0": REQUIRED, "p_background": 0.0}
FIELDS = {
    "beta": field(
        "number",
        "volumetric thermal expansion coefficient of the expansion law "
        "p = c0^2 (rho - rho0 (1 - beta (T - T0))) + p_background",
        units="1/degC",
        ge=0.0,
    ),
    "T0": temperature("reference temperature of the expansion law (rho = rho0 at p = p_background)"),
}


def parameters(eos: dict) -> tuple:
    """par = (c0^2, 1, p_b, beta, T0)."""
    return float(eos["c0"]) ** 2, 1.0, background(eos), float(eos["beta"]), float(eos["T0"])


@njit(cache=True)
def state(par, rho, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    return c0_sq * (rho - rho0 * (1.0 - beta * (T - T0))) + p_b, math.sqrt(c0_sq)


@njit(cache=True)
def density(par, p, rho0, T):
    c0_sq, gamma, p_b, beta, T0 = par
    return rho0 * (1.0 - beta * (T - T0)) + (p - p_b) / c0_sq
