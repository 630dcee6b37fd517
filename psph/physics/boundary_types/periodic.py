"""Left and right together: x wraps around with period domain.size[0] (no wall particles)."""

NAME, ORDER = "periodic", 3
DOC = "left and right together, x wraps around with period domain.size[0]"
WHERE = ("walls",)
KEYS = {}
PARTICLES, SLIP, THERMAL = False, False, None


def fields(where):
    return {}
