"""Heat flux (Neumann): q W/m^2 into the material through the surface (negative: out of it).
The particles take the material's mirrored temperature plus the gradient -q / kappa along the
normal (psph.physics.thermal), so the material's conduction stencil carries q across the surface."""

from psph.physics.boundary_types import FLUX
from psph.spec import REQUIRED, field

NAME, ORDER = "flux", 5
DOC = "heat flux q into the material"
WHERE = ("walls", "bodies")
KEYS = {"q": REQUIRED}
PARTICLES, SLIP, THERMAL = True, False, FLUX


def fields(where):
    return {"q": field("number", "heat flux into the material (negative: out of it)", units="W/m^2")}


def thermal(spec):
    return float(spec["q"]), 0.0, 0.0


def kappa(spec):
    return None


def initial_T(spec, T0):
    return T0
