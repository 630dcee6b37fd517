"""The wall condition (psph.physics.boundaries.wall_pressure): boundary particles' pressure,
velocity and n extrapolated from the fluid next to them. Wanted with motion and boundary particles."""

from psph.effects import Stage, effect
from psph.physics import boundaries


@effect("wall_pressure", "boundary_condition", wanted=lambda ctx: ctx.physics.motion and ctx.physics.boundaries)
class WallBoundary(Stage):
    name = "wall_pressure"
    fields = boundaries.WALL_CONDITION

    def run(self, s):
        boundaries.wall_pressure(s.i0, s.i1, s.nb, s.kp, s.law, s.par, s.gravity, boundaries.WALL_CONDITION.arrays(s.P))
