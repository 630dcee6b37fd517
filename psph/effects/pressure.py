"""The equation of state (psph.physics.eos): p of the fluid, and the largest sound speed for the
CFL limit. Without motion nothing reads p."""

from psph.effects import Stage, effect
from psph.physics import eos


@effect("eos", "pressure", wanted=lambda ctx: ctx.physics.motion)
class EquationOfState(Stage):
    name = "eos"
    fields = eos.PRESSURE

    def run(self, s):
        s.c_max = eos.pressure(s.i0, s.i1, s.law, s.par, *eos.PRESSURE.arrays(s.P))
