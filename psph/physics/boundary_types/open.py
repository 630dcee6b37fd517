"""No wall particles: the material simply ends; with motion it is a free surface at zero pressure that fluid
may leave through (psph.physics.free_surface)."""

NAME, ORDER = "open", 2
DOC = "no wall particles; with motion a free surface at zero pressure that fluid may leave through"
WHERE = ("walls",)
KEYS = {}
PARTICLES, SLIP, THERMAL = False, False, None


def fields(where):
    return {}
