"""T = U / cp on material particles (paper eq. 8; psph.physics.eos.temperature_from_energy).

Wanted where heat flows or the EOS reads T. With motion and no heat flow T never changes after
the setup; without motion the step keeps it wherever the scene has it.
"""

from psph.effects import Stage, effect
from psph.physics import eos


def wanted(ctx) -> bool:
    ph = ctx.physics
    return ph.temperature and (ctx.loop == "setup" or ph.heat or not ph.motion)


@effect("temperature", "temperature", wanted=wanted)
class Temperature(Stage):
    name = "temperature"
    fields = eos.TEMPERATURE

    def run(self, s):
        eos.temperature_from_energy(s.i0, s.i1, *eos.TEMPERATURE.arrays(s.P))
