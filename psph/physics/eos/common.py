"""Scene keys that several laws share (one schema entry each, whichever laws use them)."""

from psph.spec import field

C0 = {"c0": field("number", "speed of sound", units="m/s", gt=0.0)}
GAMMA = {"gamma": field("number", "exponent gamma", gt=0.0)}
P_BACKGROUND = {"p_background": field("number", "background pressure", units="Pa")}
SHARED = {**C0, **GAMMA, **P_BACKGROUND}  # their order in the schema and the README table


def background(eos: dict) -> float:
    return float(eos.get("p_background", 0.0) or 0.0)
