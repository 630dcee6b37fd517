"""The rates pass (psph.physics.rates): momentum and/or conduction in one neighbour walk.
Wanted with motion or heat; a scene with one of them runs only that one."""

from psph.effects import Stage, effect
from psph.particles import GrowingBuffers
from psph.physics import rates
from psph.physics.fields import Fields


@effect("rates", "pair_rates", wanted=lambda ctx: ctx.physics.motion or ctx.physics.heat)
class Rates(Stage):
    def __init__(self, motion: bool, heat: bool, viscous: bool):
        self.motion, self.heat, self.viscous = motion, heat, viscous
        self.name = "+".join(n for n, on in (("momentum", motion), ("conduction", heat)) if on)
        halo = (rates.MOMENTUM_HALO if motion else ()) + (rates.CONDUCTION_HALO if heat else ())
        writes = (("ax", "ay") if motion else ()) + (("dUdt",) if heat else ())
        self.fields = Fields(order=rates.RATES.order, writes=writes, halo=tuple(dict.fromkeys(halo)))
        self.scratch = GrowingBuffers(3)  # 1/n^2 and the velocity neighbours see, per local particle

    @classmethod
    def build(cls, ctx):
        ph = ctx.physics
        return cls(ph.motion, ph.heat, ph.viscous)

    def run(self, s):
        switches = (self.motion, self.heat, s.conduction_scale, s.gravity, s.viscous_scale if self.viscous else 0.0)
        rates.interaction_rates(
            s.i0, s.i1, s.nb, s.kp, switches, rates.RATES.arrays(s.P), tuple(self.scratch.views(len(s.P)))
        )
