"""Convection to surroundings (Robin): the heat flux into the material is h (T_inf - T_surface),
T_surface extrapolated from the material next to the surface (psph.physics.thermal)."""

from psph.physics.boundary_types import CONVECTIVE
from psph.spec import REQUIRED, field, temperature

NAME, ORDER = "convective", 6
DOC = "heat flux h (T_inf - T_surface) into the material"
WHERE = ("walls", "bodies")
KEYS = {"h": REQUIRED, "T_inf": REQUIRED}
PARTICLES, SLIP, THERMAL = True, False, CONVECTIVE


def fields(where):
    return {
        "h": field("number", "heat-transfer coefficient to the surroundings", units="W/(m^2 degC)", ge=0.0),
        "T_inf": temperature("temperature of the surroundings"),
    }


def thermal(spec):
    return 0.0, float(spec["h"]), float(spec["T_inf"])


def kappa(spec):
    return None


def initial_T(spec, T0):
    return T0
