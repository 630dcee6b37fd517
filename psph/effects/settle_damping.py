"""Settling before t = 0 (initial.settle_time; psph.physics.relaxation): v *= exp(-dt / tau) after
each step's kicks. Only in the settling pipeline (psph.pipeline.build_settle_pipeline)."""

import math

from psph.effects import Stage, effect
from psph.physics import relaxation
from psph.physics.fields import Fields


@effect("settle_damping", "damping", wanted=lambda ctx: ctx.settling, loops=("step",))
class VelocityDamping(Stage):
    name = "settle_damping"
    fields = Fields(order=("kind", "vx", "vy"), writes=("vx", "vy"))

    def __init__(self, tau: float):
        self.tau = tau

    @classmethod
    def build(cls, ctx):
        return cls(float(ctx.scene["initial"]["settle_tau"]))

    def run(self, s):
        relaxation.damp_velocity(s.i0, s.i1, s.P["kind"], math.exp(-s.dt / self.tau), s.P.vector("v"))
