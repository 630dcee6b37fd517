"""The Boussinesq body force -beta (T - T0) g (psph.physics.buoyancy), added after the rates pass.
Wanted when the scene sets physics.boussinesq.beta (with motion)."""

from psph.effects import Stage, effect
from psph.physics import buoyancy
from psph.physics.fields import Fields


@effect("boussinesq", "body_forces", wanted=lambda ctx: buoyancy.parameters(ctx.scene) is not None)
class Buoyancy(Stage):
    name = "boussinesq"
    fields = Fields(order=("kind", "T", "ax", "ay"), writes=("ax", "ay"))

    def __init__(self, beta: float, T0: float, gravity: tuple):
        self.beta, self.T0, self.gravity = beta, T0, gravity

    @classmethod
    def build(cls, ctx):
        return cls(*buoyancy.parameters(ctx.scene))

    def run(self, s):
        P = s.P
        buoyancy.boussinesq_acceleration(s.i0, s.i1, P["kind"], self.beta, self.T0, self.gravity, P["T"], P.vector("a"))
