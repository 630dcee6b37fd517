"""A mirror plane of the flow: free slip (only the normal velocity is reversed) and adiabatic."""

from psph.physics.boundary_types import MIRROR

NAME, ORDER = "symmetry", 4
DOC = "a free-slip adiabatic wall, no penetration without no-slip, a mirror plane of the flow"
WHERE = ("walls",)
KEYS = {}
PARTICLES, SLIP, THERMAL = True, True, MIRROR


def fields(where):
    return {}


def thermal(spec):
    return 0.0, 0.0, 0.0


def kappa(spec):
    return None


def initial_T(spec, T0):
    return T0
