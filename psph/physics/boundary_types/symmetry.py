"""A mirror plane of the flow: free slip (only the normal velocity is reversed) and adiabatic, with
the thermal condition of an adiabatic wall."""

from psph.physics.boundary_types import MIRROR
from psph.physics.boundary_types.adiabatic import fields, initial_T, kappa, thermal  # noqa: F401 (its own)

NAME, ORDER = "symmetry", 4
DOC = "a free-slip adiabatic wall, no penetration without no-slip, a mirror plane of the flow"
WHERE = ("walls",)
KEYS = {}
PARTICLES, SLIP, THERMAL = True, True, MIRROR
