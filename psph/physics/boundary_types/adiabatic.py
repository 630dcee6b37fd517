"""No heat crosses (Neumann, zero flux), to second order: the particles take the conduction-weighted
mean of the material's temperatures next to them (psph.physics.thermal), so the material keeps its
whole conduction stencil and the net heat into each boundary particle is zero to round-off."""

from psph.physics.boundary_types import MIRROR

NAME, ORDER = "adiabatic", 0
DOC = "passes no heat (the material's mirrored temperature)"
WHERE = ("walls", "bodies")
KEYS = {}
PARTICLES, SLIP, THERMAL = True, False, MIRROR


def fields(where):
    return {}


def thermal(spec):
    return 0.0, 0.0, 0.0


def kappa(spec):
    return None


def initial_T(spec, T0):
    return T0
