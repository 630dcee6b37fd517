"""The two half kicks of the leapfrog (psph.physics.integrate): velocity (motion), internal energy
(heat) and, in the first kick with continuity density, number density (see continuity.py)."""

from psph.effects import Stage, effect
from psph.effects.density import continuity
from psph.physics import integrate
from psph.physics.fields import Fields, combine

VELOCITY = Fields(order=("kind", "vx", "vy", "ax", "ay"), writes=("vx", "vy"))
ENERGY = Fields(order=("kind", "U", "dUdt"), writes=("U",))
NUMBER_DENSITY = Fields(order=("kind", "n", "dndt"), writes=("n",))


class Kick(Stage):
    name = "kick"

    def __init__(self, motion: bool, heat: bool, number_density: bool = False):
        self.motion, self.heat, self.number_density = motion, heat, number_density
        kicked = (VELOCITY,) * motion + (ENERGY,) * heat + (NUMBER_DENSITY,) * number_density
        self.fields = combine(*kicked)

    @classmethod
    def build(cls, ctx):
        return cls(ctx.physics.motion, ctx.physics.heat)

    def run(self, s):
        P = s.P
        if self.motion:
            integrate.kick_velocity(s.i0, s.i1, P["kind"], 0.5 * s.dt, P.vector("v"), P.vector("a"))
        if self.heat:
            integrate.kick_energy(s.i0, s.i1, P["kind"], 0.5 * s.dt, P["U"], P["dUdt"])
        if self.number_density:
            integrate.kick_number_density(s.i0, s.i1, P["kind"], 0.5 * s.dt, P["n"], P["dndt"])


@effect("first_kick", "first_kick", loops=("step",))
class FirstKick(Kick):
    """With continuity density n gets its first half kick here, from the last step's rate."""

    @classmethod
    def build(cls, ctx):
        return cls(ctx.physics.motion, ctx.physics.heat, number_density=continuity(ctx))


@effect("second_kick", "second_kick", loops=("step",))
class SecondKick(Kick):
    """n's second half kick is in the density phase (continuity.py), at the new positions."""
