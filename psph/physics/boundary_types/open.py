"""No wall particles: the material simply ends (physics.motion = false only)."""

NAME, ORDER = "open", 2
DOC = "no wall particles (motion off only)"
WHERE = ("walls",)
KEYS = {}
PARTICLES, SLIP, THERMAL = False, False, None


def fields(where):
    return {}
